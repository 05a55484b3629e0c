"""A run after a SIGKILLed one on the same domain: what the killed run left in /dev/shm is removed, the run is clean.

A run killed with SIGKILL (every process at once: no destructor runs) leaves its Fast DDS
participants' segments, their lock files and its port files in /dev/shm; README lists such
leftovers as a way to wedge Fast DDS. The next ``lss run`` finds them dead (nobody holds their
lock files), removes them before it starts, and runs clean on the same domain (the same port files).
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

PLAN = """
plan:
  name: c5long
  sequence: c5
  t_end: 120.0
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}
  controller: {enabled: true, law: pd_consensus}
"""


def _marked(marker: str) -> list[int]:
    needle = f"LSS_TEST_MARKER={marker}".encode()
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        with contextlib.suppress(OSError), open(f"/proc/{entry}/environ", "rb") as f:
            if needle in f.read().split(b"\0"):
                found.append(int(entry))
    return found


def _shm_files_of(pids) -> set[str]:
    """The Fast DDS files in /dev/shm the processes have mapped (their segments and the ports they use)."""
    files = set()
    for pid in pids:
        with contextlib.suppress(OSError), open(f"/proc/{pid}/maps") as f:
            for line in f:
                path = line.split()[-1]
                if path.startswith("/dev/shm/fastrtps_"):
                    files.add(Path(path).name)
    return files


def _wait_for(path: Path, text: str, proc, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if path.is_file() and text in path.read_text(errors="replace"):
            return
        assert proc.poll() is None, f"lss run ended ({proc.returncode}) before {text!r}"
        time.sleep(0.2)
    raise AssertionError(f"{text!r} not in {path} after {timeout} s")


def test_a_run_after_a_sigkilled_run_removes_its_leftovers_and_is_clean(tmp_path, isolated_db, domain):
    marker = uuid.uuid4().hex
    env = {
        **os.environ,
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "ROS_DOMAIN_ID": str(domain),
        "LSS_DATABASE": str(isolated_db),
        "LSS_TEST_MARKER": marker,
    }
    plan = tmp_path / "c5long.yaml"
    plan.write_text(PLAN)
    first = tmp_path / "first"
    proc = subprocess.Popen(
        [sys.executable, "-m", "lss_cli.main", "run", "--plan", str(plan), "--out", str(first), "--no-plots"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        _wait_for(first / "launch.log", "step 0: the run's readers read", proc, 120)
        time.sleep(2.0)  # stepping, every segment in use
        graph = _marked(marker)
        mapped = _shm_files_of(graph)
        segments = {n for n in mapped if len(n) == len("fastrtps_") + 16}
        assert len(segments) >= 8, f"fewer participants' segments than processes: {sorted(mapped)}"
        for pid in graph:  # the way a killed run ends: every process at once, no destructor
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        for pid in _marked(marker):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
    left = {n for n in segments if (Path("/dev/shm") / n).exists()}
    assert left == segments, "the SIGKILLed run's segments were not left behind: nothing to show"
    time.sleep(5.5)  # older than lss run's STALE_MIN_AGE
    second = tmp_path / "second"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "lss_cli.main",
            "run",
            "--plan",
            "c5",
            "--t-end",
            "2",
            "--out",
            str(second),
            "--no-plots",
        ],
        env={k: v for k, v in env.items() if k != "LSS_TEST_MARKER"},
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert "shared-memory files of processes that are gone" in run.stdout
    assert not {n for n in segments if (Path("/dev/shm") / n).exists()}, "the dead run's segments are still there"
    summary = json.loads((second / "summary.json").read_text())
    assert summary["clean"] and summary["timeouts"] == 0 and summary["bag_complete"]
