"""Helpers for tests that run the distributed system: processes, a collector node."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
PY = sys.executable


def ros_env(domain: int, **extra) -> dict:
    """Environment of every process a system test starts: loopback only, its own domain."""
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": str(domain)}
    env.update({k: str(v) for k, v in extra.items()})
    return env


_next_domain = [int(os.environ.get("ROS_DOMAIN_ID", "100"))]


@pytest.fixture()
def domain():
    """A ROS domain of its own for each test (offsets from the session's domain)."""
    _next_domain[0] = 1 + (_next_domain[0] % 200)
    return _next_domain[0]


def node_cmd(module: str, *ros_args: str) -> list:
    return [PY, "-c", f"import sys; from {module} import main; sys.exit(main())", "--ros-args", *ros_args]


def write_params(path: Path, params: dict) -> Path:
    path.write_text(yaml.safe_dump({node: {"ros__parameters": p} for node, p in params.items()}))
    return path


class Processes:
    """Started processes, all stopped (SIGINT, then SIGKILL) at teardown."""

    def __init__(self):
        self.procs = []

    def start(self, cmd, env, log: Path):
        proc = subprocess.Popen(cmd, env=env, stdout=open(log, "wb"), stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append(proc)
        return proc

    def stop_all(self):
        for p in self.procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        end = time.monotonic() + 5
        for p in self.procs:
            try:
                p.wait(max(0.1, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


@pytest.fixture()
def processes():
    procs = Processes()
    yield procs
    procs.stop_all()


def pids_alive(pids) -> list:
    alive = []
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as f:
                if f.read().split()[2] != "Z":
                    alive.append(pid)
        except FileNotFoundError:
            pass
    return alive
