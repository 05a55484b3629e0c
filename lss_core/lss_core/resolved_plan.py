"""The resolved plan of a run: one file every node reads, named by its hash.

``lss run`` validates the plan, applies its command line (``--t-end``,
``--swap``) and writes the result to ``DIR/plan.resolved.yaml``
(:data:`RESOLVED_PLAN_FILE`): a plan file in the format of
docs/formats.md with every stage written out (no ``sequence`` to look up),
the controller's gains as the law's complete flat parameters (every
parameter of the law, its defaults filled in) and every other default
filled in. Its bytes are canonical (``yaml.safe_dump``, keys sorted, floats
as ``repr`` writes them, so each reads back as the same float), and the
sha256 of those bytes is the plan's hash.

That file is the single source of the plan for every node of the run: the
plant (its h, rho_inf, mass, loads, u_max and whether controllers answer),
the assembly manager (stages, stage end rule, swaps) and each controller (its
law and the law's parameters, the number of substructures) read the part
they need from it, named by the node parameters ``plan_file`` and
``plan_hash``. A node refuses a file whose bytes do not have the expected
hash, and the manager carries the hash in every ``AssemblyState``, so a
node given another plan than the manager's refuses to run (an error that
names both hashes and the file).
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass
from pathlib import Path

import yaml

from lss_core.durable_files import fsync_directory
from lss_core.errors import InputError
from lss_core.plan import Plan, parse_plan
from lss_core.yaml_io import parse_yaml_text

#: The resolved plan's file name in a run's output directory.
RESOLVED_PLAN_FILE = "plan.resolved.yaml"
#: Characters of a hash that messages show (the full hash is 64 hex digits).
SHORT_HASH = 12


@dataclass(frozen=True)
class ResolvedPlan:
    """A resolved plan file: its ``path``, the sha256 (hex) of its bytes, the plan it holds and the bytes."""

    path: Path
    sha256: str
    plan: Plan
    data: bytes = b""


def _law_parameters(law: str, params) -> dict[str, float]:
    """Every parameter of ``law`` with ``params`` applied (aliases expanded, defaults filled), by name."""
    from lss_core.control.registry import create_law

    return {k: float(v) for k, v in create_law(law, params or {}).parameters.items()}


def plan_document(plan: Plan) -> dict:
    """``plan`` as a plan-file mapping (root key ``plan``) with nothing left to look up or default.

    :func:`lss_core.plan.parse_plan` of it gives ``plan`` back (the source aside; the law parameters
    of the controller and of each swap complete).
    """
    c = plan.controller
    body: dict = {
        "name": plan.name,
        "description": plan.description,
        "t_end": float(plan.t_end),
        "h": float(plan.h),
        "rho_inf": float(plan.rho_inf),
        "mass": plan.mass,
        "stages": [{"type": s.type_name, "start": float(s.start)} for s in plan.stages],
        "loads": [
            {
                "target": ld.target,
                "frame": ld.frame,
                "force": float(ld.force),
                "start": float(ld.start),
                "end": None if math.isinf(ld.end) else float(ld.end),
                "each_stage": bool(ld.each_stage),
            }
            for ld in plan.loads
        ],
        "controller": {
            "enabled": bool(c.enabled),
            "law": c.law,
            "params": _law_parameters(c.law, c.params),
            "respawn": bool(c.respawn),
            "u_max": float(c.u_max),
        },
        "swaps": [
            {
                "t": float(sw.t),
                "substructure": int(sw.substructure),
                "law": sw.law,
                "params": _law_parameters(sw.law, sw.params),
            }
            for sw in plan.swaps
        ],
    }
    rule = plan.stage_end
    if rule is not None:
        if rule.rule == "duration":
            body["stage_end"] = {"rule": "duration", "duration": float(rule.duration)}
        else:
            body["stage_end"] = {
                "rule": rule.rule,
                "threshold": float(rule.threshold),
                "hold": float(rule.hold),
                "min_duration": float(rule.min_duration),
                "max_duration": float(rule.max_duration),
            }
    return {"plan": body}


def canonical_bytes(plan: Plan) -> bytes:
    """The resolved plan file's bytes: :func:`plan_document` as block YAML, keys sorted, UTF-8."""
    text = yaml.safe_dump(plan_document(plan), sort_keys=True, default_flow_style=False, allow_unicode=True)
    return text.encode("utf-8")


def plan_hash(data: bytes) -> str:
    """The hash of a resolved plan file's bytes: sha256, 64 lowercase hex digits."""
    return hashlib.sha256(data).hexdigest()


def short(digest: str) -> str:
    """The first :data:`SHORT_HASH` hex digits of a hash ('' shown as ``none``), for log lines."""
    return digest[:SHORT_HASH] if digest else "none"


def write_resolved_plan(plan: Plan, directory) -> ResolvedPlan:
    """Write ``plan`` to ``directory``/:data:`RESOLVED_PLAN_FILE` (atomically: a reader never sees half
    a file) and return it with its hash; the plan returned is read back from the bytes written."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / RESOLVED_PLAN_FILE
    data = canonical_bytes(plan)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as out:
        out.write(data)
        out.flush()
        os.fsync(out.fileno())
    tmp.replace(path)
    fsync_directory(directory)
    return ResolvedPlan(path, plan_hash(data), _parse(data, path), data)


def _parse(data: bytes, path: Path) -> Plan:
    return parse_plan(parse_yaml_text(data.decode("utf-8"), str(path)), str(path))


#: Plans parsed in this process, by (sha256 of the bytes, path): a controller host creates up to N controller
#: nodes that each read the run's file, and parsing it costs O(N) (about 80 ms at N = 300, 260 ms at 1000), so
#: N reads would cost O(N^2); the bytes are still read and hashed each time. A Plan is immutable.
_PARSED: dict[tuple[str, str], Plan] = {}
#: Plans kept at most (a process reads one run's plan; tests read many).
_PARSED_MAX = 8


def _parse_once(data: bytes, path: Path, digest: str) -> Plan:
    key = (digest, str(path))
    plan = _PARSED.get(key)
    if plan is None:
        plan = _parse(data, path)
        while len(_PARSED) >= _PARSED_MAX:
            _PARSED.pop(next(iter(_PARSED)))
        _PARSED[key] = plan
    return plan


def read_resolved_plan(path, expected_hash: str = "", data: bytes | None = None) -> ResolvedPlan:
    """Read a resolved plan file, checking that its bytes have ``expected_hash`` ('' = any).

    ``data``: the file's bytes as another machine's run sent them (then ``path`` only names the
    file). The hash is computed from the bytes that are then parsed (no second read). InputError
    naming the file when it cannot be read, when its hash is another (both hashes named) or when it
    is no valid plan.
    """
    path = Path(path)
    if data is None:
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise InputError(str(path), "plan_file", str(path), f"cannot read the resolved plan: {exc}") from None
    digest = plan_hash(data)
    if expected_hash and digest != expected_hash.strip().lower():
        raise InputError(
            str(path),
            "plan_hash",
            expected_hash,
            f"the file's sha256 is {digest}: it is not the plan of this run (changed since lss run wrote it?)",
        )
    return ResolvedPlan(path, digest, _parse_once(data, path, digest), data)


def hash_mismatch(node: str, own: ResolvedPlan, manager_hash: str) -> str | None:
    """Why ``node``, which runs ``own``, must not take part in the run whose manager announces
    ``manager_hash`` (None when they are the same plan)."""
    if manager_hash == own.sha256:
        return None
    return (
        f"node {node}: the assembly manager runs the plan with sha256 {manager_hash or '(none announced)'}, "
        f"this node's plan file {own.path} has sha256 {own.sha256}: refusing to run another plan"
    )
