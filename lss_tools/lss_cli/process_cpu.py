"""CPU time of a process tree by role (plant, manager, hosts, ...), sampled from /proc (Linux).

``lss bench`` uses it to show what bounds the distributed lockstep rate: the
CPU each process of a ``lss run`` spends per step, summed over the run's
processes and compared with the cores the machine has. When the sum per step
is close to (cores x wall time per step) the run is CPU-bound, and only less
work per step (fewer messages, less Python per message) makes it faster.

psutil would give the same numbers; it is not a dependency of this project
and the two fields read here (utime, stime of /proc/PID/stat) do not justify one.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field


def _roles() -> tuple[tuple[str, str], ...]:
    """(substring of the command line, role), first match wins: the processes every run has, those each
    deployment adds (lss_core.deployments; the longer substring first, so controller_nodes/controller_host
    is a host, not a controller), then the tools."""
    from lss_core.deployments.registry import deployment_class, registered_deployments

    added = {role for name in registered_deployments() for role in deployment_class(name).process_roles}
    return (
        ("sim_node/plant", "plant"),
        ("sim_node/assembly_manager", "manager"),
        ("sim_node/recorder", "recorder"),
        *sorted(added, key=lambda role: (-len(role[0]), role)),
        ("lss_cli.main launch", "launcher"),
        ("lss run", "lss run"),
    )


ROLES = _roles()


def role_of(cmdline: str) -> str:
    """The role of a process of a run from its command line ('other' if none fits)."""
    for needle, role in ROLES:
        if needle in cmdline:
            return role
    return "other"


def _children(pid: int) -> list[int]:
    out = []
    try:
        for task in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{task}/children") as handle:
                out.extend(int(x) for x in handle.read().split())
    except OSError:  # the process is gone
        pass
    return out


def descendants(pid: int) -> list[int]:
    """Every live descendant of ``pid`` (children first, from /proc/PID/task/*/children)."""
    out, stack = [], [pid]
    while stack:
        for child in _children(stack.pop()):
            out.append(child)
            stack.append(child)
    return out


def _cpu_seconds(pid: int) -> tuple[str, float] | None:
    """(command line, user + system CPU s) of ``pid``, or None if it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as handle:
            stat = handle.read()
        with open(f"/proc/{pid}/cmdline", "rb") as handle:
            cmdline = handle.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return None
    fields = stat.rsplit(")", 1)[1].split()  # after the (comm) field, which may hold spaces
    return cmdline, (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@dataclass
class TreeSampler:
    """Samples the CPU time of ``root`` and all its descendants; call :meth:`sample` periodically."""

    root: int
    #: (wall time s since the epoch, {pid: (role, CPU s)}) per sample
    samples: list = field(default_factory=list)

    def sample(self) -> None:
        now, seen, stack = time.time(), {}, [self.root]
        while stack:
            pid = stack.pop()
            stack.extend(_children(pid))
            got = _cpu_seconds(pid)
            if got is not None:
                seen[pid] = (role_of(got[0]), got[1])
        self.samples.append((now, seen))

    def cpu_by_role(self, t_from: float, t_to: float) -> tuple[float, dict[str, float]] | None:
        """(wall s, {role: CPU s}) between the samples nearest ``t_from`` and ``t_to`` (epoch s).

        Only processes present in both samples count (a process started or ended between them
        is left out: the window should lie inside the run's stepping).
        """
        if len(self.samples) < 2:
            return None
        a = min(self.samples, key=lambda s: abs(s[0] - t_from))
        b = min(self.samples, key=lambda s: abs(s[0] - t_to))
        if b[0] <= a[0]:
            return None
        roles: dict[str, float] = {}
        for pid, (role, cpu) in b[1].items():
            if pid in a[1]:
                roles[role] = roles.get(role, 0.0) + cpu - a[1][pid][1]
        return b[0] - a[0], roles


def stepping_cpu_per_step(
    sampler: TreeSampler, start: float | None, stop: float | None, steps: int | None
) -> dict | None:
    """CPU ms per step by role between two wall times of a run's stepping.

    ``start`` and ``stop``: the wall times (epoch s) of two steps; ``steps`` taken between them. Returns {"window_s", "cores_busy", "total_ms_per_step",
    "by_role": {role: ms per step}}, or None without the times.
    """
    if not (start and stop and steps) or stop <= start:
        return None
    got = sampler.cpu_by_role(start, stop)
    if got is None:
        return None
    wall, roles = got
    by_role = {role: 1e3 * cpu / steps for role, cpu in sorted(roles.items(), key=lambda x: -x[1]) if cpu > 0}
    return {
        "window_s": wall,
        "cores_busy": sum(roles.values()) / wall,
        "total_ms_per_step": sum(by_role.values()),
        "by_role": by_role,
    }
