"""``process``: one process per controller, started by the assembly manager (the default)."""

from __future__ import annotations

from lss_core.deployments.base import Deployment


class ProcessDeployment(Deployment):
    name = "process"
    syntax = "process"
    order = 0
    description = "one process per controller (default)"
    placement = "process"
    plant_reads_control_topics = True
    process_roles = (("controller_nodes.controller", "controllers"), ("controller_nodes/controller", "controllers"))

    def controller_processes(self, n: int) -> int:
        return n
