"""A node's plan: the run's resolved plan file (:mod:`lss_core.resolved_plan`), named by two parameters.

Every node of a run (plant, assembly manager, controllers) declares
:data:`PLAN_PARAMETERS` and reads its plan with :func:`node_plan`: ``plan_file``
names ``DIR/plan.resolved.yaml`` and ``plan_hash`` the sha256 its bytes must
have. The manager announces the hash in every ``AssemblyState``;
:class:`PlanCheck` compares it with the node's own, so a node given
another plan than the manager's refuses to run, with an error that names
both hashes and the file.
"""

from __future__ import annotations

import re

from lss_core.errors import InputError
from lss_core.resolved_plan import RESOLVED_PLAN_FILE, ResolvedPlan, hash_mismatch, read_resolved_plan
from lss_ros.node_parameters import ParameterSpec

_HEX64 = re.compile(r"^[0-9a-fA-F]{64}$")

PLAN_PARAMETERS = (
    ParameterSpec(
        "plan_file",
        "",
        f"the run's resolved plan (DIR/{RESOLVED_PLAN_FILE}, written by lss run): this node's only source of the plan",
        check=lambda v: None if v else f"plan_file = {v!r}: name the run's {RESOLVED_PLAN_FILE}",
    ),
    ParameterSpec(
        "plan_hash",
        "",
        "sha256 (64 hex digits) the plan file's bytes must have; the assembly manager announces it in "
        "/lss/assembly_state and a node with another refuses to run ('' = the file as it is)",
        check=lambda v: None if v == "" or _HEX64.match(v) else f"plan_hash = {v!r}: must be 64 hex digits or ''",
    ),
)


#: A controller's: the plan file's text itself, for a controller host on a machine without the run directory.
PLAN_TEXT = ParameterSpec(
    "plan_text",
    "",
    "the resolved plan file's text, sent by the manager of a run whose hosts announce themselves (they may be on "
    "another machine); checked against plan_hash as the file would be ('' = read plan_file)",
)


def node_plan(node, values: dict) -> ResolvedPlan:
    """The plan of ``node`` from its declared ``plan_file`` and ``plan_hash`` (``values``; ``plan_text``, when
    declared and set, is the file's text).

    ValueError naming the node, the file and (for another file) both hashes.
    """
    text = values.get("plan_text") or None
    try:
        return read_resolved_plan(values["plan_file"], values["plan_hash"], None if text is None else text.encode())
    except InputError as exc:
        raise ValueError(f"node {node.get_fully_qualified_name()}: {exc}") from None


class PlanCheck:
    """Compares the plan hash the manager announces with the node's own (``plan``), once per new hash.

    :meth:`problem` returns the error to end the node with (the first time a different hash comes),
    else None. ``confirmed``: the manager's hash was seen and is this node's.
    """

    def __init__(self, node_name: str, plan: ResolvedPlan) -> None:
        self.node_name = node_name
        self.plan = plan
        self.seen: str | None = None  # the last hash judged
        self.refused = False
        self.confirmed = False

    def problem(self, manager_hash: str) -> str | None:
        if manager_hash == self.seen:
            return None
        self.seen = manager_hash
        reason = hash_mismatch(self.node_name, self.plan, manager_hash)
        if reason:
            self.refused = True
        else:
            self.confirmed = True
        return reason
