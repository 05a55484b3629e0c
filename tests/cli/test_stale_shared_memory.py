"""lss run removes the Fast DDS shared-memory files of processes that are gone, and only those.

Fast DDS's convention: a process holds a ``flock`` on a segment's ``_el`` lock file (a port's
``_el``/``_sl``) while it has it open; the kernel drops it when the process dies, SIGKILL too.
Here a child process holds the locks of the "live" files as Fast DDS would, and the "dead" files
have nobody; the live ones, a port with one lock still held and files too young stay.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

from lss_cli.run_preflight import clean_stale_shared_memory

DEAD_SEGMENT = "fastrtps_00112233aabbccdd"
LIVE_SEGMENT = "fastrtps_ffeeddcc44556677"
DEAD_PORT = "fastrtps_port17411"
HALF_PORT = "fastrtps_port17413"  # its _el is free, its _sl is held: in use
LIVE_PORT = "fastrtps_port17415"
YOUNG_SEGMENT = "fastrtps_0123456789abcdef"

HOLDER = """
import fcntl, sys, time
fds = []
for path in sys.argv[1:]:
    f = open(path, "ab")
    fcntl.flock(f, fcntl.LOCK_SH if path.endswith("_sl") else fcntl.LOCK_EX)
    fds.append(f)
print("locked", flush=True)
time.sleep(60)
"""


def _make(d, names, age: float = 60.0) -> None:
    then = time.time() - age
    for name in names:
        (d / name).write_bytes(b"")
        os.utime(d / name, (then, then))


def test_only_the_files_of_gone_processes_are_removed(tmp_path):
    dead = [DEAD_SEGMENT, DEAD_SEGMENT + "_el", DEAD_PORT, DEAD_PORT + "_el", f"sem.{DEAD_PORT}_mutex"]
    live = [LIVE_SEGMENT, LIVE_SEGMENT + "_el", LIVE_PORT, LIVE_PORT + "_el", f"sem.{LIVE_PORT}_mutex"]
    half = [HALF_PORT, HALF_PORT + "_el", HALF_PORT + "_sl", f"sem.{HALF_PORT}_mutex"]
    other = ["lttng-ust-wait-6", "fastrtps_port17417", "sem.fastrtps_port17417_mutex"]  # no lock file: unknown
    _make(tmp_path, dead + live + half + other)
    _make(tmp_path, [YOUNG_SEGMENT, YOUNG_SEGMENT + "_el"], age=0.0)
    held = [str(tmp_path / n) for n in (LIVE_SEGMENT + "_el", LIVE_PORT + "_el", HALF_PORT + "_sl")]
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, *held], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        removed = clean_stale_shared_memory(tmp_path)
        assert sorted(removed) == sorted(dead)
        left = set(os.listdir(tmp_path))
        assert set(live + half + other + [YOUNG_SEGMENT, YOUNG_SEGMENT + "_el"]) == left
    finally:
        holder.kill()
        holder.wait()
    # The holder is gone (SIGKILL): its files are stale now, and go.
    removed = clean_stale_shared_memory(tmp_path)
    assert sorted(removed) == sorted(live + half)


def test_a_missing_directory_removes_nothing(tmp_path):
    assert clean_stale_shared_memory(tmp_path / "absent") == []
