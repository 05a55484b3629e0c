"""Helpers for the launch tests: a fake ROS prefix with fake node scripts (no ROS involved), /proc polling."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

#: A fake "node": behaviour from its first two arguments (MODE RECORD_DIR [EXIT_CODE]); it
#: ignores everything from --ros-args on, except that it takes its name from __node:=NAME.
FAKE_NODE = textwrap.dedent("""\
    #!{python}
    import os, signal, sys, time
    argv = sys.argv[1:]
    own = argv[:argv.index("--ros-args")] if "--ros-args" in argv else argv
    mode, rec = own[0], own[1]
    node = next((a.split(":=", 1)[1] for a in argv if a.startswith("__node:=")), "anon")

    def event(what):
        with open(os.path.join(rec, "events.log"), "a") as f:
            f.write(f"{{node}} {{what}} {{time.monotonic():.6f}}\\n")

    with open(os.path.join(rec, "pids"), "a") as f:
        f.write(f"{{node}} {{os.getpid()}}\\n")
    print(f"hello from {{node}}", flush=True)
    print(f"stderr line from {{node}}", file=sys.stderr, flush=True)
    print("argv=" + repr(argv), flush=True)
    print("ROS_AUTOMATIC_DISCOVERY_RANGE=" + os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "<unset>"), flush=True)

    def on_sigint(signum, frame):
        event("SIGINT")
        print(f"{{node}} shutting down", flush=True)
        sys.exit(0)

    if mode == "handle":
        signal.signal(signal.SIGINT, on_sigint)
    elif mode == "ignore":
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    elif mode == "ignore-all":
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
    elif mode == "exit":
        time.sleep(0.05)
        event("exit")
        sys.exit(int(own[2]))
    event("ready")
    while True:
        time.sleep(0.05)
    """)


def proc_alive(pid: int) -> bool:
    """True if ``pid`` exists and is not a zombie (read from /proc, no psutil)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read().decode("ascii", "replace")
    except OSError:
        return False
    return stat[stat.rfind(")") + 2 :].split()[0] not in ("Z", "X")


def wait_gone(pids, timeout=3.0) -> list:
    """Poll until no pid in ``pids`` is alive; returns those still alive after ``timeout``."""
    deadline = time.monotonic() + timeout
    while True:
        alive = [p for p in pids if proc_alive(p)]
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.02)


class FakeWorld:
    """A temporary prefix ``prefix/lib/fakepkg/<exe>`` (and ``prefix/share/fakepkg``) plus a record dir."""

    def __init__(self, tmp_path: Path):
        self.root = tmp_path
        self.prefix = tmp_path / "prefix"
        self.bin = self.prefix / "lib" / "fakepkg"
        self.bin.mkdir(parents=True)
        (self.prefix / "share" / "fakepkg" / "launch").mkdir(parents=True)
        self.rec = tmp_path / "rec"
        self.rec.mkdir()
        script = FAKE_NODE.format(python=sys.executable)
        for exe in ("fake_node", "other_node"):
            path = self.bin / exe
            path.write_text(script)
            path.chmod(0o755)
        self.launchers = []

    def env(self, **extra) -> dict:
        env = dict(os.environ)
        env["AMENT_PREFIX_PATH"] = str(self.prefix)
        env.update(extra)
        return {k: v for k, v in env.items() if v is not None}

    def write(self, name: str, text: str) -> Path:
        path = self.root / name
        path.write_text(textwrap.dedent(text))
        return path

    def pids(self) -> dict:
        """node name -> [pids] of every fake node started so far."""
        out = {}
        path = self.rec / "pids"
        if path.exists():
            for line in path.read_text().splitlines():
                name, pid = line.split()
                out.setdefault(name, []).append(int(pid))
        return out

    def events(self) -> list:
        path = self.rec / "events.log"
        if not path.exists():
            return []
        return [tuple(line.split()[:2]) for line in path.read_text().splitlines()]

    def wait_for(self, predicate, timeout=10.0, what="condition"):
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out waiting for {what}")
            time.sleep(0.02)

    def start(self, launch_file, *args, env=None) -> subprocess.Popen:
        """``lss launch FILE rec:=RECORD_DIR ARGS...`` in a child process."""
        cmd = [sys.executable, "-m", "lss_cli.main", "launch", str(launch_file), f"rec:={self.rec}", *args]
        p = subprocess.Popen(
            cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env if env is not None else self.env(),
            cwd=self.root,
        )
        self.launchers.append(p)
        return p

    def run(self, launch_file, *args, env=None, timeout=15.0):
        p = self.start(launch_file, *args, env=env)
        out, err = p.communicate(timeout=timeout)
        return p.returncode, out, err
