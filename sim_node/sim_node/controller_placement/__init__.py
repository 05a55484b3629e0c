"""How the assembly manager places a run's controllers: the ROS side of a deployment.

A deployment (:mod:`lss_core.deployments`) decides where the controllers go;
its ``placement`` names the class here that carries that out, from
:data:`PLACEMENTS`:

- ``process``: :class:`~.processes.ControllerProcesses`, a process per controller;
- ``host``: :class:`~.hosts.ControllerHosts`, each controller loaded into a
  controller host (the run's container, host processes this node starts, or
  hosts that announce themselves);
- ``none``: :class:`~.base.Placement`, no controller placed.

Every placement is driven the same way by the manager: :meth:`~.base.Placement.start`
a substructure's controller, :meth:`~.base.Placement.tick` from the manager's
timer (restart, load, look at hosts), :meth:`~.base.Placement.ready` before the
run starts, :meth:`~.base.Placement.stop` at the end and
:meth:`~.base.Placement.summary` for the run's summary.
"""

from __future__ import annotations

from sim_node.controller_placement.base import Placement
from sim_node.controller_placement.hosts import ControllerHosts
from sim_node.controller_placement.processes import ControllerProcesses

#: Placement name (a deployment's ``placement``) -> the class that carries it out.
PLACEMENTS = {"process": ControllerProcesses, "host": ControllerHosts, "none": Placement}


def make_placement(manager, deployment) -> Placement:
    """The placement of ``deployment`` (lss_core.deployments) for the assembly manager node ``manager``."""
    return PLACEMENTS[deployment.placement](manager, deployment)
