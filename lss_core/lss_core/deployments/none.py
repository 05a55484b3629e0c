"""``none``: the manager places no controller (a test starts its own, or none at all); not offered by lss run."""

from __future__ import annotations

from lss_core.deployments.base import Deployment


class NoDeployment(Deployment):
    name = "none"
    syntax = "none"
    description = "no controllers placed by the manager"
    offered = False
    placement = "none"
