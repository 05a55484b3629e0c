"""A child process that dies with its parent (Linux).

Two ways, for two kinds of child:

* :func:`die_with_parent` makes a ``preexec_fn`` (it runs in the child between
  fork and exec): the kernel sends the child a signal when the parent ends,
  even by SIGKILL (``PR_SET_PDEATHSIG``), and a child whose parent died
  before that call exits at once. The kernel sends it when the *thread* that
  forked the child ends, so the fork must come from a thread that lives as
  long as the parent (the main thread).
* :data:`EXIT_WITH_PARENT_ENV`: a node whose shutdown must run in order (a
  controller still acknowledges its last command) is given its parent's pid in
  its environment (:func:`exit_with_parent_environment`), checks
  :func:`parent_gone` from a timer and then ends as it does on SIGINT.
"""

from __future__ import annotations

import ctypes
import os
import signal
from collections.abc import Callable, Mapping

#: prctl option: the signal this process gets when its parent (thread) ends (linux/prctl.h).
PR_SET_PDEATHSIG = 1
#: A process started with this variable set to a pid exits, in order, when that process is gone.
EXIT_WITH_PARENT_ENV = "LSS_EXIT_WITH_PARENT"

try:  # loaded here, not in the child: between fork and exec only async-signal-safe work is wise
    _LIBC = ctypes.CDLL(None, use_errno=True)
    _LIBC.prctl  # noqa: B018 (Linux only)
except (OSError, AttributeError):  # pragma: no cover - not Linux
    _LIBC = None


def die_with_parent(sig: int = signal.SIGTERM, *, new_group: bool = False) -> Callable[[], None]:
    """A ``preexec_fn`` that ties the child to this process: ``sig`` when this process ends.

    ``new_group``: the child leads a process group of its own (``setpgid(0, 0)``), so a
    terminal's Ctrl-C reaches the parent only and the parent decides what the child gets.
    Call it in the parent (it takes the parent's pid now); the child exits with status 1
    if the parent is gone before ``prctl`` took effect.
    """
    parent = os.getpid()

    def setup() -> None:
        if new_group:
            os.setpgid(0, 0)
        if _LIBC is not None:
            _LIBC.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
        if os.getppid() != parent:
            os._exit(1)

    return setup


def exit_with_parent_environment(pid: int | None = None) -> dict[str, str]:
    """The environment entry that makes a node exit when process ``pid`` (default: this one) is gone."""
    return {EXIT_WITH_PARENT_ENV: str(os.getpid() if pid is None else pid)}


def watched_parent(environ: Mapping[str, str] | None = None) -> int:
    """The pid this process must exit with (:data:`EXIT_WITH_PARENT_ENV`), 0 if none."""
    text = (os.environ if environ is None else environ).get(EXIT_WITH_PARENT_ENV, "0") or "0"
    return int(text)


def parent_gone(parent: int) -> bool:
    """Whether ``parent`` (a pid from :func:`watched_parent`, non-zero) is no longer this process's parent."""
    return bool(parent) and os.getppid() != parent
