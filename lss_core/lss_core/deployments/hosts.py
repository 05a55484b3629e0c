"""``hosts:K``: the controllers in K controller-host processes, contiguous ranges, started by the manager."""

from __future__ import annotations

from lss_core import defaults
from lss_core.deployments.base import ControllerHost, Deployment
from lss_core.lockstep.host_ranges import contiguous_ranges


class HostsDeployment(Deployment):
    name = "hosts"
    syntax = "hosts:K"
    order = 2
    description = f"the controllers in K controller-host processes, contiguous ranges (hosts = hosts:{defaults.HOSTS})"
    takes_hosts = True
    placement = "host"
    batches_commands = True
    process_roles = (("controller_nodes.host", "hosts"), ("controller_nodes/controller_host", "hosts"))

    @classmethod
    def from_text(cls, count: str | None) -> HostsDeployment:
        try:
            k = int(count) if count else defaults.HOSTS
        except ValueError:
            k = 0
        if k < 1:
            raise ValueError("hosts:K needs a whole number of hosts K >= 1")
        return cls(k)

    def text(self) -> str:
        return f"{self.name}:{self.hosts}"

    def controller_processes(self, n: int) -> int:
        return min(self.hosts, n)

    def controller_hosts(self, n: int) -> list[ControllerHost]:
        """Substructures 1..n over min(K, n) hosts in contiguous ranges: neighbour traffic stays in a host."""
        ranges = contiguous_ranges(n, min(self.hosts, n))
        return [ControllerHost(h, "started", tuple(range(lo, hi + 1))) for h, (lo, hi) in enumerate(ranges, start=1)]
