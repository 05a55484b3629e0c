"""The launcher's output writer survives write errors (a full disk): only the failed writes are lost (issue 12 item 14)."""

from __future__ import annotations

import errno
import io
import sys

from lss_launch.supervisor import ProcessDescription, Supervisor


class FlakyFile(io.StringIO):
    """A text file whose writes number ``failing`` raise ENOSPC (a disk full for a while)."""

    def __init__(self, failing=()):
        super().__init__()
        self.failing = set(failing)
        self.calls = 0

    def write(self, text):
        self.calls += 1
        if self.calls in self.failing:
            raise OSError(errno.ENOSPC, "No space left on device")
        return super().write(text)


def test_writes_after_a_failed_one_go_on_with_a_note():
    out = FlakyFile(failing={3, 4, 5})
    sup = Supervisor([], stdout=out, stderr=io.StringIO())
    for i in range(8):
        sup._write(out, f"line {i}\n")
    lines = out.getvalue().splitlines()
    assert lines[:2] == ["line 0", "line 1"]
    # writes 3 and 4 (lines 2, 3) fail; write 5 is the note, which fails too and counts line 4 lost
    assert "[WARNING] [launch]: 3 line(s) of output could not be written here (No space left on device)" in lines
    assert lines[-3:] == ["line 5", "line 6", "line 7"]
    assert [x for x in lines if x.startswith("line")] == ["line 0", "line 1", "line 5", "line 6", "line 7"]


def test_a_loss_at_the_end_is_reported_by_a_final_line():
    out = FlakyFile(failing={2})
    sup = Supervisor([], stdout=out, stderr=io.StringIO())
    sup._write(out, "first\n")
    sup._write(out, "last\n")
    sup._report_lost()
    assert out.getvalue().splitlines() == [
        "first",
        "[WARNING] [launch]: 1 line(s) of output could not be written here (No space left on device)",
    ]


def test_a_closed_stream_is_given_up():
    out = FlakyFile()
    sup = Supervisor([], stdout=out, stderr=io.StringIO())
    out.close()
    sup._write(out, "x\n")
    sup._write(out, "y\n")
    assert id(out) in sup._dead_streams


def test_a_run_keeps_its_child_output_after_a_full_disk():
    code = "import sys\nfor i in range(40):\n    print(f'n{i}', flush=True)\n"
    desc = ProcessDescription(label="counter", cmd=[sys.executable, "-c", code])
    out = FlakyFile(failing={4, 5, 6, 7})
    sup = Supervisor([desc], stdout=out, stderr=io.StringIO(), environ={"PATH": "/usr/bin:/bin"})
    assert sup.run() == 0
    text = out.getvalue()
    got = [line for line in text.splitlines() if line.startswith("[counter-1] n")]
    assert len(got) >= 40 - 4  # only the failed writes are lost
    assert got[-1] == "[counter-1] n39"
    assert "line(s) of output could not be written here (No space left on device)" in text
    assert "process has finished cleanly" in text
