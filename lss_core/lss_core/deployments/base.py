"""What every deployment states: the :class:`Deployment` base class and the hosts it places controllers in."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

#: The placements the node layer carries out (sim_node.controller_placement): each controller in a
#: process of its own, loaded into a controller host, or none placed.
PLACEMENTS = ("process", "host", "none")
#: The kinds of controller host: a process the assembly manager starts, the run's one-process container,
#: or a process someone else started (``lss host``) that announces what it serves.
HOST_KINDS = ("started", "container", "announced")


@dataclass(frozen=True)
class ControllerHost:
    """A controller host the run knows before it starts: its number (1-based; 0 for the container),
    its kind (:data:`HOST_KINDS`) and the substructures (1-based, sorted) whose controllers it holds."""

    number: int
    kind: str
    substructures: tuple[int, ...]


@dataclass(frozen=True)
class Deployment:
    """A deployment of a run's controllers; subclasses set the class attributes and override what differs.

    ``hosts``: the K of a deployment written ``name:K`` (0 when it takes no K).
    """

    hosts: int = 0

    #: The name ``lss run --deploy`` and the manager's ``deploy`` parameter take.
    name: ClassVar[str] = ""
    #: How ``--deploy`` writes it (``hosts:K``), for the option's help.
    syntax: ClassVar[str] = ""
    #: One line for ``lss run --help``.
    description: ClassVar[str] = ""
    #: Whether ``lss run --deploy`` offers it (a deployment for tests need not be), and where in its list.
    offered: ClassVar[bool] = True
    order: ClassVar[int] = 100
    #: It takes a count K (``name:K``, the manager's ``hosts`` parameter).
    takes_hosts: ClassVar[bool] = False
    #: The launch file (msgs_config/launch) lss run runs.
    launch_file: ClassVar[str] = "lss_run.launch.yaml"
    #: How the assembly manager places a controller (:data:`PLACEMENTS`).
    placement: ClassVar[str] = "process"
    #: The plant reads each controller's control topic (no host carries its commands in a batch).
    plant_reads_control_topics: ClassVar[bool] = False
    #: Hosts send their controllers' commands in one batch a step (/lss/controller_commands).
    batches_commands: ClassVar[bool] = False
    #: The controller hosts are not known before the run: they announce themselves, and the manager
    #: waits (``host_wait``) until every substructure has one.
    discovers_hosts: ClassVar[bool] = False
    #: (substring of a command line, role) of the processes it adds to a run, for ``lss bench``'s CPU table.
    process_roles: ClassVar[tuple[tuple[str, str], ...]] = ()

    @classmethod
    def from_text(cls, count: str | None) -> Deployment:
        """The deployment from what follows ``name`` in ``name:K`` (None: nothing follows); ValueError if wrong."""
        if count is not None:
            raise ValueError(f"{cls.name} takes no ':K'")
        return cls()

    def text(self) -> str:
        """As the user writes it (``process``, ``hosts:2``)."""
        return self.name

    def controller_processes(self, n: int) -> int:
        """Processes this machine runs for the controllers of n substructures (lss run's memory and DDS checks)."""
        return 0

    def controller_hosts(self, n: int) -> list[ControllerHost]:
        """The controller hosts known before the run, for n substructures ([] for none or announced ones)."""
        return []

    def startup_notice(self, n: int, key_file: str, domain: int, discovery: str, host_wait: float) -> str | None:
        """What lss run tells the user before the run starts (None: nothing)."""
        return None
