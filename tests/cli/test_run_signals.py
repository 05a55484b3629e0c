"""Every signal that ends ``lss run`` ends the whole graph; SIGKILL of ``lss run`` too (PR_SET_PDEATHSIG).

Each test starts a real run (c5, no bag) on a ROS domain of its own with a
marker in the environment that every process of the run inherits, so the
test sees the whole graph (lss run, launcher, plant, manager, controllers)
and kills what is left at the end even when it fails.
"""

from __future__ import annotations

import contextlib
import json
import os
import pty
import re
import select
import signal
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import pytest

PLAN = """
plan:
  name: c5long
  sequence: c5
  t_end: 120.0
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}
  controller: {enabled: true, law: pd_consensus}
"""

NO_BAG = ("--no-record", "--no-plots")
_domains = iter(range(121, 131))


def marked(marker: str) -> list:
    """Live processes whose environment has LSS_TEST_MARKER=marker."""
    found = []
    needle = f"LSS_TEST_MARKER={marker}".encode()
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            with open(f"/proc/{entry}/environ", "rb") as f:
                env = f.read().split(b"\0")
            with open(f"/proc/{entry}/stat") as f:
                state = f.read().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if needle in env and state != "Z":
            found.append(int(entry))
    return found


def wait_gone(pids, timeout: float) -> list:
    """Block on pidfds until every pid has ended (or ``timeout``); the pids still alive."""
    fds = {}
    for pid in pids:
        with contextlib.suppress(ProcessLookupError):
            fds[pid] = os.pidfd_open(pid)
    end = time.monotonic() + timeout
    try:
        poller = select.poll()
        for fd in fds.values():
            poller.register(fd, select.POLLIN)
        alive = set(fds)
        while alive and time.monotonic() < end:
            for fd, _ in poller.poll(max(1, int(1000 * (end - time.monotonic())))):
                poller.unregister(fd)
                alive -= {p for p, f in fds.items() if f == fd}
        return sorted(p for p in alive if p in marked_cache(p))
    finally:
        for fd in fds.values():
            os.close(fd)


def marked_cache(pid) -> set:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return set() if f.read().rsplit(")", 1)[1].split()[0] == "Z" else {pid}
    except OSError:
        return set()


def wait_for_line(path: Path, text: str, proc, timeout: float) -> None:
    """Wait until ``text`` is in the file (a log the run writes); fails if the run ended first."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if path.is_file() and text in path.read_text(errors="replace"):
            return
        if proc.poll() is not None:
            said = proc.stdout.read() if proc.stdout else ""  # lss run has ended: read() does not block
            raise AssertionError(f"lss run ended ({proc.returncode}) before {text!r}:\n{said}")
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(0.2)  # wakes at once if lss run ends
    raise AssertionError(f"{text!r} not in {path} after {timeout} s")


class Terminal:
    """A pseudo-terminal for lss run's output: a thread keeps reading it (a full terminal would block lss run)."""

    def __init__(self):
        self.master, self.slave = pty.openpty()
        self._chunks: list = []
        self._thread = threading.Thread(target=self._drain, daemon=True)

    def attach(self) -> None:
        """lss run has the slave end now: close ours (reads end with EIO when lss run is gone) and read on."""
        os.close(self.slave)
        self._thread.start()

    def _drain(self) -> None:
        with contextlib.suppress(OSError):
            while data := os.read(self.master, 65536):
                self._chunks.append(data)

    def text(self) -> str:
        return b"".join(self._chunks).decode(errors="replace")

    def wait_for_time(self, proc, timeout: float) -> float:
        """Wait until the live line shows a simulated time t > 0 (lss run has seen the plant stepping); returns t."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            shown = [float(t) for t in re.findall(r"\bt = +([0-9.]+)", self.text())]
            if shown and max(shown) > 0:
                return max(shown)
            assert proc.poll() is None, f"lss run ended ({proc.returncode}):\n{self.text()}"
            time.sleep(0.1)
        raise AssertionError(f"no live line with t > 0 after {timeout} s:\n{self.text()[-2000:]}")

    def close(self) -> None:
        self._thread.join(5)
        os.close(self.master)


@pytest.fixture()
def run_graph(tmp_path, isolated_db):
    """Start ``lss run`` of a 120 s c5 run; yields (proc, out, marker); kills every marked process at the end."""
    marker = uuid.uuid4().hex
    started = []

    def start(terminal: Terminal | None = None):
        """``terminal``: lss run writes to this pseudo-terminal (its live line) instead of a pipe."""
        plan = tmp_path / "c5long.yaml"
        plan.write_text(PLAN)
        out = tmp_path / "run"
        env = {
            **os.environ,
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
            "ROS_DOMAIN_ID": str(next(_domains)),
            "LSS_DATABASE": str(isolated_db),
            "LSS_TEST_MARKER": marker,
        }
        proc = subprocess.Popen(
            [sys.executable, "-m", "lss_cli.main", "run", "--plan", str(plan), "--out", str(out), *NO_BAG],
            env=env,
            stdout=subprocess.PIPE if terminal is None else terminal.slave,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        if terminal is not None:
            terminal.attach()
        started.append(proc)
        wait_for_line(out / "launch.log", "started controller 5", proc, 120)
        wait_for_line(out / "launch.log", "process started with pid", proc, 5)
        return proc, out, marker

    yield start
    for pid in marked(marker):
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
    for proc in started:
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(10)
    assert wait_gone(marked(marker), 10) == []


def test_sigkill_of_lss_run_ends_the_whole_graph(run_graph):
    proc, out, marker = run_graph()
    graph = marked(marker)
    assert len(graph) >= 1 + 1 + 2 + 5  # lss run, launcher, plant, manager, 5 controllers
    t0 = time.monotonic()
    proc.kill()
    proc.wait(5)
    left = wait_gone(marked(marker), 20)
    took = time.monotonic() - t0
    assert left == [], f"still running {took:.1f} s after SIGKILL of lss run: {left}"
    print(f"graph gone {took:.2f} s after SIGKILL of lss run")
    assert "shutting down" in (out / "launch.log").read_text()  # in order, not killed


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGHUP, 129), (signal.SIGINT, 130)])
def test_a_signal_ends_the_graph_in_order_with_a_partial_summary(run_graph, sig, code):
    proc, out, marker = run_graph()
    t0 = time.monotonic()
    proc.send_signal(sig)
    assert proc.wait(30) == code
    left = wait_gone(marked(marker), 15)
    took = time.monotonic() - t0
    assert left == [], f"still running {took:.1f} s after {sig.name}: {left}"
    print(f"graph gone {took:.2f} s after {sig.name}")
    text = proc.stdout.read()
    assert f"interrupted by {sig.name}" in text
    assert "partial" in text and "did not finish" not in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["exit_code"] == code and summary["interrupted"] == sig.name and not summary["clean"]
    assert summary["partial"] is True
    log = (out / "launch.log").read_text()
    assert "shutting down" in log and "escalating" not in log


def test_a_run_interrupted_after_it_stepped_reports_its_start_up(run_graph):
    """The partial summary's start-up comes from the plant's status (its step-1 time), not "- s"."""
    terminal = Terminal()
    proc, out, _marker = run_graph(terminal)
    terminal.wait_for_time(proc, 60)  # lss run has the plant's status (every 1 s) after its step 1
    proc.send_signal(signal.SIGINT)
    assert proc.wait(30) == 130
    terminal.close()
    text = terminal.text()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["partial"] is True and (summary["t_end_s"] or 0) > 0, summary
    assert summary["startup_s"] is not None and 0 < summary["startup_s"] < summary["wall_time_s"], summary
    assert f"start-up to step 0 {summary['startup_s']:.2f} s" in text, text


def _role(marker: str, needle: str) -> list:
    """Marked processes whose command line holds ``needle``."""
    found = []
    for pid in marked(marker):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmdline = f.read().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if needle in cmdline:
            found.append(pid)
    return found


def _ends_with_a_summary(proc, out, sig, code, within: float) -> float:
    t0 = time.monotonic()
    proc.send_signal(sig)
    try:
        assert proc.wait(within) == code
    except subprocess.TimeoutExpired:
        raise AssertionError(f"lss run still running {within} s after {sig.name}") from None
    took = time.monotonic() - t0
    text = proc.stdout.read()
    assert f"interrupted by {sig.name}" in text, text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["exit_code"] == code and summary["interrupted"] == sig.name
    return took


def test_a_monitor_that_never_ends_does_not_keep_lss_run_from_its_summary(run_graph):
    """Seen: the monitor's destroy_node blocked in Fast DDS holding the GIL, and lss run ignored SIGTERM.

    The monitor is a process of its own; here it is stopped (SIGSTOP: it reacts to nothing but SIGKILL),
    as one blocked for good would be. lss run still ends on SIGTERM with its summary, and the monitor goes.
    """
    proc, out, marker = run_graph()
    monitors = _role(marker, "lss_cli.run_monitor")
    assert len(monitors) == 1, f"lss run's monitor is not a process of its own: {monitors}"
    os.kill(monitors[0], signal.SIGSTOP)
    took = _ends_with_a_summary(proc, out, signal.SIGTERM, 143, 20)
    print(f"lss run ended {took:.2f} s after SIGTERM with its monitor stopped")
    assert wait_gone(monitors, 5) == []
    assert wait_gone(marked(marker), 15) == []


def test_a_graph_whose_processes_ignore_signals_ends_within_10_s(run_graph):
    """The plant and the manager stopped (blocked as in Fast DDS shared-memory locks, deaf to SIGINT and
    SIGTERM): the launcher escalates (SIGINT, 5 s, SIGTERM, 2 s, SIGKILL), the controllers end with their
    manager, and lss run prints its summary; the whole graph is gone within 10 s of the SIGTERM."""
    proc, out, marker = run_graph()
    stuck = _role(marker, "sim_node/plant") + _role(marker, "sim_node/assembly_manager")
    assert len(stuck) == 2, stuck
    for pid in stuck:
        os.kill(pid, signal.SIGSTOP)
    t0 = time.monotonic()
    took = _ends_with_a_summary(proc, out, signal.SIGTERM, 143, 10)
    left = wait_gone(marked(marker), max(0.1, 10 - (time.monotonic() - t0)))
    gone = time.monotonic() - t0
    assert left == [], f"still running {gone:.1f} s after SIGTERM: {left}"
    print(f"lss run ended {took:.2f} s, the graph {gone:.2f} s after SIGTERM with the plant and manager stopped")
    assert "escalating to 'SIGKILL'" in (out / "launch.log").read_text()
