"""``external``: the controllers in controller hosts that ``lss host`` started, on this machine or others."""

from __future__ import annotations

from lss_core.deployments.base import Deployment


class ExternalDeployment(Deployment):
    name = "external"
    syntax = "external"
    order = 3
    description = "in controller hosts started with `lss host`, on this machine or others, found through discovery"
    placement = "host"
    batches_commands = True
    discovers_hosts = True

    def startup_notice(self, n: int, key_file: str, domain: int, discovery: str, host_wait: float) -> str:
        return (
            f"waiting up to {host_wait:g} s for controller hosts to serve substructures "
            f"1-{n}: on each machine, `lss host --substructures RANGES --key {key_file}` "
            f"(the key copied there), domain {domain}, discovery {discovery}"
        )
