"""A process of the run that outlives its parent is still ended by lss run (its graph's child subreaper).

Seen possible at N = 1000: the launcher escalates the manager to SIGKILL, and a controller host,
tearing down 500 nodes, outlives it; reparented to init, nothing would end it. Here the "launcher"
starts a grandchild that ignores SIGTERM and exits at once: lss run's launcher runner must end the
grandchild (SIGTERM, then SIGKILL) and say so in the log. Run in a process of its own, so that the
test session does not become a subreaper.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

GRANDCHILD = (
    "import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); print('up', flush=True); time.sleep(60)"
)
LAUNCHER = f"""
import subprocess, sys
g = subprocess.Popen([sys.executable, "-c", {GRANDCHILD!r}], stdout=subprocess.PIPE, text=True)
g.stdout.readline()
print(g.pid, flush=True)
"""
RUNNER = """
import sys, time
from pathlib import Path
from lss_cli.run_launcher import run_launcher
t0 = time.monotonic()
code, received, _ = run_launcher([sys.executable, "-c", sys.argv[1]], {}, Path(sys.argv[2]))
print(f"returned {code} after {time.monotonic() - t0:.2f}", flush=True)
"""


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_a_process_left_by_the_launcher_is_ended_and_reaped(tmp_path):
    log = tmp_path / "launch.log"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    done = subprocess.run(
        [sys.executable, "-c", RUNNER, LAUNCHER, str(log)], capture_output=True, text=True, timeout=30, env=env
    )
    assert done.returncode == 0, done.stderr
    grandchild = int(log.read_text().splitlines()[0])
    assert "returned 0" in done.stdout, done.stdout
    took = float(done.stdout.split()[-1])
    assert took < 6.0, f"the runner took {took:.2f} s"
    time.sleep(0.1)
    assert not _alive(grandchild), "the process the launcher left behind is still running"
    text = log.read_text()
    assert "left after the launcher" in text and "SIGTERM" in text and "SIGKILL" in text, text
