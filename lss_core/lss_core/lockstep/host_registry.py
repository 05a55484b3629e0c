"""Which announced controller host serves which substructure (``lss run --deploy external``; ROS-free).

Controller hosts on other machines announce the substructures they serve
(lss_msgs/ControllerHostAnnouncement, latched). The assembly manager feeds
each authentic announcement to :meth:`HostRegistry.announce`, waits for
:meth:`HostRegistry.unserved` to be empty before step 0, and loads
substructure i's controller into :meth:`HostRegistry.host_of`.

The first host to announce a substructure keeps it; a later host that
announces it too is told so (it serves the rest). A host that announces
again with a new incarnation is a restarted process: its controllers are
gone, and :meth:`announce` returns them to be loaded again.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Announcement:
    """What :meth:`HostRegistry.announce` made of one announcement."""

    host: str
    #: Substructures (of 1..n) assigned to this host by this announcement, sorted.
    assigned: list[int] = field(default_factory=list)
    #: Substructures it announced that another host already serves: (substructure, that host).
    taken: list[tuple[int, str]] = field(default_factory=list)
    #: A known host with a new incarnation (restarted): its substructures must be loaded again.
    restarted: bool = False
    #: Nothing new (the same host and incarnation again).
    repeated: bool = False


class HostRegistry:
    """Substructures 1..n and the hosts that serve them."""

    def __init__(self, n: int) -> None:
        if n < 1:
            raise ValueError(f"a run has at least one substructure, not {n}")
        self.n = n
        self._host_of: dict[int, str] = {}
        self._incarnation: dict[str, int] = {}
        self._announced: dict[str, frozenset[int]] = {}

    def announce(self, host: str, served, incarnation: int) -> Announcement:
        """Host ``host`` serves ``served`` (1-based indices; empty: any substructure)."""
        served = frozenset(int(i) for i in served)
        out = Announcement(host)
        known = self._incarnation.get(host)
        if known is not None and known == incarnation and self._announced.get(host) == served:
            out.repeated = True
            return out
        out.restarted = known is not None and known != incarnation
        self._incarnation[host] = incarnation
        self._announced[host] = served
        wanted = sorted(served) if served else list(range(1, self.n + 1))
        for i in wanted:
            if not 1 <= i <= self.n:
                continue  # beyond this plan: nothing to serve
            owner = self._host_of.get(i)
            if owner is None:
                self._host_of[i] = host
                out.assigned.append(i)
            elif owner == host:
                if out.restarted:
                    out.assigned.append(i)
            elif served:  # a host that serves "any" takes only what nobody serves, silently
                out.taken.append((i, owner))
        return out

    def host_of(self, i: int) -> str | None:
        """The host that serves substructure ``i``, or None."""
        return self._host_of.get(i)

    def unserved(self) -> list[int]:
        """Substructures of 1..n that no announced host serves, sorted."""
        return [i for i in range(1, self.n + 1) if i not in self._host_of]

    def hosts(self) -> dict[str, list[int]]:
        """Each announced host -> the substructures assigned to it (sorted), in the order they announced."""
        out: dict[str, list[int]] = {h: [] for h in self._incarnation}
        for i, h in sorted(self._host_of.items()):
            out[h].append(i)
        return out
