"""Where a lockstep step's wall time goes: timestamps of the chain's links, off unless asked for.

With ``$LSS_STEP_TRACE`` naming a directory, every process of a run that marks events (the plant's
gate, the controller hosts) keeps ``(event, step, CLOCK_MONOTONIC ns)`` in memory and writes them to
``DIR/<event prefix>-<pid>.tsv`` when it exits. CLOCK_MONOTONIC is one clock for every process of a
machine, so the files of one run line up: ``tools/step_trace_report.py DIR`` shows, per link, the
median wall time of plant publishes step k -> host receives it -> host's batch out -> plant receives
the batch -> every command in -> step k + 1 out (``python -m lss_core.lockstep.step_trace DIR``,
:func:`report`). Unset (the default), :func:`mark` is never called: callers test :data:`ENABLED` first,
one global lookup a step.

Events: ``open`` (the plant's gate opens step k, just before the plant builds and publishes it),
``host_in`` / ``host_out`` (a host takes step k / has published its batch of it), ``batch`` and ``ack``
(the plant's gate takes a host's batch / the manager's ack of step k), ``commit`` (every command of step
k is in: the physics of k -> k + 1 starts).
"""

from __future__ import annotations

import atexit
import glob
import os
import statistics
import sys
import time

#: The directory the trace goes to ('' = no trace).
DIRECTORY = os.environ.get("LSS_STEP_TRACE", "")
ENABLED = bool(DIRECTORY)
#: Events kept in memory at most (about 50 B each); later ones are dropped.
MAX_EVENTS = 2_000_000

_events: list[tuple[str, int, int]] = []
_prefix = ["events"]


def mark(event: str, step: int) -> None:
    """Note that ``event`` happened now for lockstep step ``step``."""
    if len(_events) < MAX_EVENTS:
        _events.append((event, step, time.monotonic_ns()))


def name_process(prefix: str) -> None:
    """The file name's prefix for this process (``plant``, ``host``): the report tells processes apart by it."""
    _prefix[0] = prefix


def write(directory: str = "") -> str | None:
    """Write the events so far to ``directory`` (default :data:`DIRECTORY`); returns the file, None if none."""
    directory = directory or DIRECTORY
    if not directory or not _events:
        return None
    os.makedirs(directory, exist_ok=True)
    path = os.path.join(directory, f"{_prefix[0]}-{os.getpid()}.tsv")
    with open(path, "w", encoding="utf-8") as f:
        f.writelines(f"{event}\t{step}\t{ns}\n" for event, step, ns in _events)
    return path


if ENABLED:
    atexit.register(write)


def load(directory: str) -> dict[tuple[str, int], list[int]]:
    """Every ``(event, step) -> [ns, ...]`` of the trace files in ``directory``."""
    out: dict[tuple[str, int], list[int]] = {}
    for path in sorted(glob.glob(os.path.join(directory, "*.tsv"))):
        with open(path, encoding="utf-8") as f:
            for line in f:
                event, step, ns = line.split("\t")
                out.setdefault((event, int(step)), []).append(int(ns))
    return out


def report(directory: str, skip: int = 20) -> list[str]:
    """The median wall time (ms) of each link of the chain over the steps traced (the first ``skip`` left
    out), as lines of text. A link's time is from the end of the one before: a step is their sum."""
    ev = load(directory)
    steps = sorted(k for (e, k) in ev if e == "open")
    links: dict[str, list[float]] = {}
    last_in = {"ack": 0, "batch": 0}

    def add(name: str, a: int, b: int) -> None:
        links.setdefault(name, []).append((b - a) / 1e6)

    for k in steps[skip:]:
        need = [("open", k), ("host_in", k), ("host_out", k), ("batch", k), ("commit", k), ("open", k + 1)]
        if any(key not in ev for key in need):
            continue
        o, o1, c = min(ev[("open", k)]), min(ev[("open", k + 1)]), min(ev[("commit", k)])
        hin, hout, bat = sorted(ev[("host_in", k)]), sorted(ev[("host_out", k)]), sorted(ev[("batch", k)])
        ack = min(ev.get(("ack", k), [o]))
        add("plant opens step k -> first host takes it", o, hin[0])
        add("first host -> last host takes it", hin[0], hin[-1])
        add("last host takes it -> last host's batch out", hin[-1], hout[-1])
        add("last batch out -> plant takes the last batch", hout[-1], bat[-1])
        done = max(bat[-1], ack)
        last_in["ack" if ack > bat[-1] else "batch"] += 1
        add("last batch or ack in -> commit", done, c)
        add("commit (physics k -> k+1) -> plant opens step k+1", c, o1)
        add("step (open k -> open k+1)", o, o1)
        for a, b in zip(hin, hout):
            add("one host: takes step k -> its batch out", a, b)
        add("manager: plant opens step k -> ack in", o, ack)
    lines = [f"{len(links.get('step (open k -> open k+1)', []))} steps traced in {directory}"]
    for name, values in links.items():
        lines.append(f"  {statistics.median(values):7.3f} ms median ({statistics.mean(values):7.3f} mean)  {name}")
    lines.append(f"  the last to come in: the ack {last_in['ack']} times, a batch {last_in['batch']} times")
    return lines


if __name__ == "__main__":
    print("\n".join(report(sys.argv[1], *(int(a) for a in sys.argv[2:3]))))
