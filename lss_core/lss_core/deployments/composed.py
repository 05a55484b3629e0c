"""``composed``: the whole run in one process, the controllers in its container (the fastest)."""

from __future__ import annotations

from lss_core.deployments.base import ControllerHost, Deployment


class ComposedDeployment(Deployment):
    name = "composed"
    syntax = "composed"
    order = 1
    description = "the whole run in one process"
    launch_file = "lss_run_composed.launch.yaml"
    placement = "host"
    process_roles = (("sim_node/container", "composed"),)

    def controller_hosts(self, n: int) -> list[ControllerHost]:
        return [ControllerHost(0, "container", tuple(range(1, n + 1)))]
