"""Run launch processes as children and supervise them, like ``ros2 launch`` does.

* Each child runs in its own process group with stdin from /dev/null; its stdout and
  stderr are read line by line and each line is printed as ``[name-N] line`` (N counts the
  processes in start order) on the launcher's stdout / stderr.
* Environment: the launcher's, plus the process's own ``env`` entries, plus
  ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and ``PYTHONUNBUFFERED=1`` unless already set,
  and ``RCUTILS_COLORIZED_OUTPUT`` = 1 if the launcher's stdout is a terminal, else 0.
* Children get ``PR_SET_PDEATHSIG`` = SIGKILL (:func:`lss_core.processes.parent.die_with_parent`),
  so they die with the launcher even if it is killed with SIGKILL.
* Shutdown (on SIGINT, SIGTERM or SIGHUP to the launcher, or when a process with
  ``on_exit_shutdown`` exits): SIGINT to every running process group in reverse start
  order; a process still running ``sigterm_timeout`` s later gets SIGTERM, and
  ``sigkill_timeout`` s after that SIGKILL. A second signal escalates to SIGTERM at once.
* ``respawn``: a process that exits while the launch is not shutting down is started
  again after ``respawn_delay`` s (at most ``respawn_max_retries`` times; -1: no limit).
* Exit status of :meth:`Supervisor.run`: 0 if every process exited with status 0 or,
  during shutdown, on our SIGINT; 1 otherwise (a non-zero status, a process that had to
  be escalated to SIGTERM/SIGKILL, a process that could not be started).

Each child's state, its restarts and the escalation of its stop are a
:class:`lss_core.processes.supervision.ChildProcess` (the assembly manager supervises its
controller processes with the same class); this module adds the launch file's processes,
their output and the launcher's signals. Everything runs in the calling (main) thread: one ``select`` loop over the pipes and a
signal wake-up fd. That matters for ``PR_SET_PDEATHSIG``, which fires when the *thread*
that forked the child ends.
"""

from __future__ import annotations

import contextlib
import os
import selectors
import shlex
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field

from lss_core.processes.parent import die_with_parent
from lss_core.processes.supervision import ChildProcess, RestartPolicy, StopPolicy

DEFAULT_SIGTERM_TIMEOUT = 5.0
DEFAULT_SIGKILL_TIMEOUT = 5.0
_MAX_LINE = 65536
_POLL_INTERVAL = 0.5  # safety net; exits and output normally wake the loop at once


@dataclass
class ProcessDescription:
    """One process to run: a resolved ``node`` or ``executable`` action."""

    label: str  # printed as [label-N]
    cmd: list
    env: dict = field(default_factory=dict)  # added to the inherited environment
    cwd: str | None = None
    respawn: bool = False
    respawn_delay: float = 0.0
    respawn_max_retries: int = -1
    on_exit_shutdown: bool = False
    sigterm_timeout: float = DEFAULT_SIGTERM_TIMEOUT
    sigkill_timeout: float = DEFAULT_SIGKILL_TIMEOUT
    output: str = "screen"
    origin: str = ""  # where it was declared, e.g. "demo.launch.yaml: launch[2].node"
    kind: str = "executable"  # "node" or "executable"
    package: str | None = None
    executable: str | None = None
    node_name: str | None = None
    namespace: str | None = None

    def command_line(self) -> str:
        """A shell command line equivalent to running this process (for ``--print``)."""
        line = shlex.join(self.cmd)
        if self.env:
            line = "env " + " ".join(shlex.quote(f"{k}={v}") for k, v in self.env.items()) + " " + line
        if self.cwd:
            line = f"cd {shlex.quote(self.cwd)} && {line}"
        return line


class _Proc(ChildProcess):
    """A launch process: its description, its ``[label-N]`` name and the supervision state of one child."""

    def __init__(self, desc: ProcessDescription, number: int):
        super().__init__(
            desc.cmd,
            own_group=True,
            # Its own process group, and SIGKILL when the launcher dies (even by SIGKILL).
            preexec=die_with_parent(signal.SIGKILL, new_group=True),
            restart=RestartPolicy(desc.respawn, desc.respawn_delay, desc.respawn_max_retries),
            stop=StopPolicy(desc.sigterm_timeout, desc.sigkill_timeout),
        )
        self.desc = desc
        self.name = f"{desc.label}-{number}"


class Supervisor:
    """Start ``processes`` in order and supervise them until all have exited; see the module doc."""

    def __init__(self, processes, *, stdout=None, stderr=None, environ=None):
        self.descs = list(processes)
        self.out = stdout if stdout is not None else sys.stdout
        self.err = stderr if stderr is not None else sys.stderr
        base = dict(os.environ if environ is None else environ)
        base.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        base.setdefault("PYTHONUNBUFFERED", "1")
        try:
            tty = self.out.isatty()
        except (AttributeError, ValueError):
            tty = False
        base.setdefault("RCUTILS_COLORIZED_OUTPUT", "1" if tty else "0")
        self.base_env = base
        self.procs = [_Proc(d, i + 1) for i, d in enumerate(self.descs)]
        self.failures = []  # (name, description of the failure)
        self.shutting_down = False
        self._signals = []
        self._sel: selectors.BaseSelector | None = None
        self._pipes = {}  # fd -> [proc, stream, buffer]
        self._dead_streams = set()
        self._lost = {}  # id(stream) -> [lines not written, last error]
        self._my_sid = os.getsid(0)

    # ------------------------------------------------------------------ output
    def _write(self, stream, text: str) -> None:
        """Write and flush ``text``; a failed write loses only that text.

        A closed stream or a broken pipe ends the output to that stream. Any other
        ``OSError`` (a full disk: ENOSPC, EIO) is counted and the next writes are tried
        again; the first one that succeeds is preceded by a line saying how many were lost.
        """
        key = id(stream)
        if key in self._dead_streams:
            return
        try:
            lost = self._lost.get(key)
            if lost is not None:
                stream.write(self._lost_line(lost))
                stream.flush()
                del self._lost[key]
            stream.write(text)
            stream.flush()
        except (BrokenPipeError, ValueError):
            self._dead_streams.add(key)
        except OSError as exc:
            entry = self._lost.setdefault(key, [0, ""])
            entry[0] += 1
            entry[1] = exc.strerror or str(exc)

    @staticmethod
    def _lost_line(lost) -> str:
        return f"[WARNING] [launch]: {lost[0]} line(s) of output could not be written here ({lost[1]})\n"

    def _report_lost(self) -> None:
        """At the end: one last try to say that output was lost (on each stream that lost some)."""
        for stream in (self.out, self.err):
            lost = self._lost.get(id(stream))
            if lost is not None and id(stream) not in self._dead_streams:
                try:
                    stream.write(self._lost_line(lost))
                    stream.flush()
                    del self._lost[id(stream)]
                except (ValueError, OSError):
                    pass

    def log(self, level: str, who: str, message: str) -> None:
        self._write(self.out, f"[{level}] [{who}]: {message}\n")

    # ------------------------------------------------------------------ children
    def _start(self, p: _Proc) -> None:
        env = dict(self.base_env)
        env.update(p.desc.env)
        try:
            p.start(
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                env=env,
                cwd=p.desc.cwd,
                close_fds=True,
            )
        except OSError as exc:
            self.log("ERROR", p.name, f"failed to start {shlex.join(p.desc.cmd)!r}: {exc}")
            self.failures.append((p.name, f"could not be started: {exc.strerror or exc}"))
            p.popen, p.running, p.done = None, False, True
            if p.desc.on_exit_shutdown:
                self._shutdown(f"process[{p.name}] could not be started and has on_exit: shutdown")
            return
        self.log("INFO", p.name, f"process started with pid [{p.pid}]")
        for fileobj, stream in ((p.popen.stdout, self.out), (p.popen.stderr, self.err)):
            fd = fileobj.fileno()
            os.set_blocking(fd, False)
            self._pipes[fd] = [p, stream, bytearray(), fileobj]
            self._sel.register(fd, selectors.EVENT_READ)

    def _read(self, fd: int) -> bool:
        """Read once from a child's pipe; print complete lines. False when nothing more is there now."""
        entry = self._pipes.get(fd)
        if entry is None:
            return False
        p, stream, buf, _ = entry
        try:
            data = os.read(fd, 65536)
        except BlockingIOError:
            return False
        except OSError:
            data = b""
        if not data:
            self._close_pipe(fd)
            return False
        buf += data
        while True:
            nl = buf.find(b"\n")
            if nl < 0:
                if len(buf) >= _MAX_LINE:
                    self._emit(p, stream, bytes(buf))
                    buf.clear()
                break
            self._emit(p, stream, bytes(buf[:nl]))
            del buf[: nl + 1]
        return True

    def _emit(self, p: _Proc, stream, line: bytes) -> None:
        self._write(stream, f"[{p.name}] {line.decode('utf-8', errors='replace').rstrip(chr(13))}\n")

    def _close_pipe(self, fd: int) -> None:
        p, stream, buf, fileobj = self._pipes.pop(fd)
        if buf:
            self._emit(p, stream, bytes(buf))
        with contextlib.suppress(KeyError, ValueError):
            self._sel.unregister(fd)
        fileobj.close()

    def _drain_pipes_of(self, p: _Proc) -> None:
        """Print what a finished process left in its pipes (without waiting: a grandchild may hold them open)."""
        for fd in [fd for fd, e in self._pipes.items() if e[0] is p]:
            for _ in range(256):
                if not self._read(fd):
                    break

    # ------------------------------------------------------------------ events
    def _on_exit(self, p: _Proc, rc: int) -> None:
        now = time.monotonic()
        on_our_sigint = self.shutting_down and p.exit_was_our_stop(rc)
        if rc == 0:
            self.log("INFO", p.name, f"process has finished cleanly [pid {p.pid}]")
        elif on_our_sigint:
            self.log("INFO", p.name, f"process has finished on SIGINT [pid {p.pid}, exit code {rc}]")
        else:
            self.log(
                "ERROR", p.name, f"process has died [pid {p.pid}, exit code {rc}, cmd '{shlex.join(p.desc.cmd)}']."
            )
            why = f"exit code {rc}"
            if p.escalated:
                why += " after escalation to SIGTERM/SIGKILL"
            self.failures.append((p.name, why))
        if self.shutting_down:
            p.done = True
            return
        if p.desc.on_exit_shutdown:
            p.done = True
            self._shutdown(f"process[{p.name}] exited and has on_exit: shutdown")
            return
        if p.schedule_restart(now):
            max_retries = p.restart.max_retries
            self.log(
                "INFO",
                p.name,
                f"respawning in {p.desc.respawn_delay:g} s (respawn {p.retries}"
                + (f" of {max_retries})" if max_retries >= 0 else ")"),
            )

    def _shutdown(self, reason: str) -> None:
        if self.shutting_down:
            return
        self.shutting_down = True
        self.log("INFO", "launch", f"shutting down: {reason}")
        now = time.monotonic()
        for p in reversed(self.procs):
            if p.running:
                self.log("INFO", p.name, f"sending signal 'SIGINT' to process[{p.name}]")
            p.stop(now)  # SIGINT, or the end of a pending respawn

    def _escalate_all_now(self) -> None:
        now = time.monotonic()
        for p in reversed(self.procs):
            if p.running and p.kill_at is None:
                self._send_term(p, now, "second signal to the launcher, escalating to 'SIGTERM'")

    def _send_term(self, p: _Proc, now: float, message: str) -> None:
        self.log("ERROR", p.name, message)
        p.terminate(now)

    def _timers(self) -> None:
        now = time.monotonic()
        for p in self.procs:
            action = p.due(now)
            if action == "sigkill":
                self.log(
                    "ERROR",
                    p.name,
                    f"process[{p.name}] failed to terminate '{p.desc.sigkill_timeout:g}' seconds "
                    "after receiving 'SIGTERM', escalating to 'SIGKILL'",
                )
                p.kill()
            elif action == "sigterm":
                self._send_term(
                    p,
                    now,
                    f"process[{p.name}] failed to terminate '{p.desc.sigterm_timeout:g}' seconds "
                    "after receiving 'SIGINT', escalating to 'SIGTERM'",
                )
            elif action == "respawn" and not self.shutting_down:
                p.respawn_at = None
                self._start(p)

    def _next_timeout(self) -> float:
        now = time.monotonic()
        t = now + _POLL_INTERVAL
        for p in self.procs:
            d = p.deadline()
            if d is not None:
                t = min(t, d)
        return max(0.0, t - now)

    def _reap(self) -> None:
        for p in self.procs:
            rc = p.poll()
            if rc is not None:
                self._drain_pipes_of(p)
                self._on_exit(p, rc)

    def _handle_signals(self) -> None:
        while self._signals:
            sig = self._signals.pop(0)
            name = signal.Signals(sig).name
            if not self.shutting_down:
                if sig == signal.SIGINT:
                    self.log("WARNING", "launch", "user interrupted with ctrl-c (SIGINT)")
                else:
                    self.log("WARNING", "launch", f"received {name}")
                self._shutdown(f"{name} to the launcher")
            else:
                self.log("WARNING", "launch", f"received {name} again while shutting down")
                self._escalate_all_now()

    def _group_members(self, pgid: int) -> list:
        """Live processes of process group ``pgid`` in our session (grandchildren left behind)."""
        members = []
        for entry in os.listdir("/proc"):
            if not entry.isdigit():
                continue
            try:
                with open(f"/proc/{entry}/stat", "rb") as f:
                    stat = f.read().decode("ascii", "replace")
            except OSError:
                continue
            fields = stat[stat.rfind(")") + 2 :].split()
            if len(fields) > 3 and int(fields[2]) == pgid and int(fields[3]) == self._my_sid and fields[0] != "Z":
                members.append(int(entry))
        return members

    # ------------------------------------------------------------------ main loop
    def run(self) -> int:
        """Run all processes to the end; returns the launcher's exit status (0 or 1)."""
        if threading.current_thread() is not threading.main_thread():
            raise RuntimeError("Supervisor.run() must be called from the main thread (signals, PR_SET_PDEATHSIG)")
        if not self.procs:
            self.log("INFO", "launch", "nothing to launch")
            return 0
        handled = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
        old_handlers = {}
        wake_r, wake_w = os.pipe()
        os.set_blocking(wake_r, False)
        os.set_blocking(wake_w, False)
        old_wakeup = signal.set_wakeup_fd(wake_w, warn_on_full_buffer=False)
        self._sel = selectors.DefaultSelector()
        self._sel.register(wake_r, selectors.EVENT_READ)
        try:
            for sig in handled:
                old_handlers[sig] = signal.signal(sig, lambda s, _f: self._signals.append(s))
            old_handlers[signal.SIGCHLD] = signal.signal(signal.SIGCHLD, lambda _s, _f: None)
            for p in self.procs:
                if self.shutting_down:
                    break
                self._start(p)
                self._handle_signals()
            while True:
                self._handle_signals()
                self._reap()
                self._timers()
                if all(p.done for p in self.procs):
                    break
                for key, _ in self._sel.select(self._next_timeout()):
                    if key.fd == wake_r:
                        try:
                            while os.read(wake_r, 512):
                                pass
                        except BlockingIOError:
                            pass
                    else:
                        self._read(key.fd)
        finally:
            self._cleanup()
            signal.set_wakeup_fd(old_wakeup)
            for sig, h in old_handlers.items():
                signal.signal(sig, h)
            self._sel.close()
            os.close(wake_r)
            os.close(wake_w)
        if self.failures:
            self.log(
                "ERROR",
                "launch",
                f"{len(self.failures)} process(es) failed: " + ", ".join(f"{n} ({why})" for n, why in self.failures),
            )
            self._report_lost()
            return 1
        self._report_lost()
        return 0

    def _cleanup(self) -> None:
        """No orphans: kill what still runs (only after an exception) and leftover group members."""
        for p in self.procs:
            if p.running and p.popen is not None:
                p.send(signal.SIGKILL)
                try:
                    p.popen.wait(timeout=5)
                except subprocess.TimeoutExpired:  # pragma: no cover
                    pass
                p.running = False
        for p in self.procs:
            leftovers = [pid for pgid in p.pgids for pid in self._group_members(pgid)]
            if leftovers:
                self.log(
                    "WARNING",
                    p.name,
                    f"killing {len(leftovers)} leftover process(es) of its group: " + ", ".join(map(str, leftovers)),
                )
                for pid in leftovers:
                    with contextlib.suppress(ProcessLookupError, PermissionError):
                        os.kill(pid, signal.SIGKILL)
        for fd in list(self._pipes):
            for _ in range(256):
                if not self._read(fd):
                    break
            if fd in self._pipes:
                self._close_pipe(fd)
