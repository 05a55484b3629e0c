"""Assembly plans: which substructures, when, under which loads and control.

A plan is a YAML file with a root key ``plan`` (format in README.md,
"Assembly plans"); the reference cases of docs/model.md section 7 are plans in
``msgs_config/config/plans/``. Every error names the file, field and value.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lss_core.config_paths import plans_dir
from lss_core.errors import InputError
from lss_core.stage_rule import RULES, StageEndRule
from lss_core.yaml_io import read_yaml

DEFAULT_H = 0.01  # s, docs/model.md section 5
DEFAULT_RHO_INF = 0.9
LOAD_FRAMES = ("tip", "actuator")
LOAD_TARGETS = ("every", "newest")


@dataclass(frozen=True)
class StageSpec:
    """One stage: a substructure type appended at ``start`` (s)."""

    type_name: str
    start: float


@dataclass(frozen=True)
class LoadSpec:
    """A z force (N) on a frame, applied for start ≤ t_k ≤ end (s).

    ``target`` is "every" (each assembled substructure), "newest" (the most
    recently assembled one at t_k) or a 1-based substructure number. With
    ``each_stage`` the window is measured from the start of every stage
    (the assembly impact of Eq. 25 on each newly added substructure).
    """

    target: object
    frame: str
    force: float
    start: float = 0.0
    end: float = math.inf
    each_stage: bool = False


@dataclass(frozen=True)
class ControllerSpec:
    """The controllers of a run: ``law`` with flat ``params`` (e.g. ``last.kd``).

    A plan's nested ``gains: {position: {gain: value}}`` arrives flattened in ``params``.
    """

    enabled: bool = False
    law: str = "pd_consensus"
    params: dict | None = None
    respawn: bool = False  # the manager restarts a controller process that dies


@dataclass(frozen=True)
class SwapSpec:
    """Switch substructure ``substructure``'s law at the first step with t_k ≥ ``t`` (s)."""

    t: float
    substructure: int
    law: str
    params: dict | None = None

    def step(self, h: float) -> int:
        """The first step k with k h ≥ t."""
        k = math.ceil(self.t / h - 1e-9)
        return max(k, 0)


@dataclass(frozen=True)
class Plan:
    name: str
    stages: tuple[StageSpec, ...]
    loads: tuple[LoadSpec, ...]
    controller: ControllerSpec
    t_end: float
    h: float = DEFAULT_H
    rho_inf: float = DEFAULT_RHO_INF
    mass: str = "consistent"
    description: str = ""
    source: str = ""
    stage_end: StageEndRule | None = None  # None: stages start at their ``start`` times
    swaps: tuple[SwapSpec, ...] = ()

    @property
    def n_steps(self) -> int:
        return round(self.t_end / self.h)

    def with_overrides(self, **kw) -> Plan:
        values = {k: v for k, v in kw.items() if v is not None}
        plan = Plan(**{**self.__dict__, **values})
        _check_numbers(plan, "command line")
        return plan


_PLAN_FIELDS = {
    "name",
    "description",
    "sequence",
    "stages",
    "stage_interval",
    "stage_end",
    "loads",
    "controller",
    "swaps",
    "t_end",
    "h",
    "rho_inf",
    "mass",
}
_STAGE_END_FIELDS = {"rule", "duration", "threshold", "hold", "min_duration", "max_duration"}
_LOAD_FIELDS = {"target", "frame", "force", "start", "end", "each_stage"}
_CONTROLLER_FIELDS = {"enabled", "law", "gains", "params", "respawn"}
_SWAP_FIELDS = {"t", "substructure", "law", "params"}
_STAGE_FIELDS = {"type", "start"}


def _number(src, fld, value, positive=False, nonneg=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(src, fld, value, "must be a finite number")
    if positive and value <= 0:
        raise InputError(src, fld, value, "must be positive")
    if nonneg and value < 0:
        raise InputError(src, fld, value, "must not be negative")
    return float(value)


def _mapping(src, fld, value, allowed):
    if not isinstance(value, dict):
        raise InputError(src, fld, value, "must be a mapping")
    unknown = sorted(set(value) - allowed)
    if unknown:
        raise InputError(
            src, f"{fld}.{unknown[0]}", value[unknown[0]], f"unknown field (allowed: {', '.join(sorted(allowed))})"
        )
    return value


def _check_numbers(plan: Plan, src: str) -> None:
    _number(src, "plan.h", plan.h, positive=True)
    _number(src, "plan.t_end", plan.t_end, positive=True)
    rho = _number(src, "plan.rho_inf", plan.rho_inf)
    if not 0.0 <= rho <= 1.0:
        raise InputError(src, "plan.rho_inf", plan.rho_inf, "must be in [0, 1]")
    if plan.mass not in ("consistent", "lumped"):
        raise InputError(src, "plan.mass", plan.mass, "must be 'consistent' or 'lumped'")
    if plan.h > plan.t_end:
        raise InputError(src, "plan.h", plan.h, f"larger than t_end = {plan.t_end}")


def parse_plan(data, source: str, sequences=None) -> Plan:
    """Validate a plan mapping (the content of the YAML file).

    ``sequences`` is a callable name -> list of type names (the database's),
    used for ``sequence:``.
    """
    src = str(source)
    if not isinstance(data, dict) or "plan" not in data:
        raise InputError(src, "plan", None, "the file must have a root key 'plan'")
    if set(data) != {"plan"}:
        extra = sorted(set(data) - {"plan"})[0]
        raise InputError(src, extra, data[extra], "unknown root key (allowed: plan)")
    p = _mapping(src, "plan", data["plan"], _PLAN_FIELDS)
    name = str(p.get("name", Path(src).stem))
    t_end = p.get("t_end")
    if t_end is None:
        raise InputError(src, "plan.t_end", None, "required (s)")
    stages: list[StageSpec] = []
    if ("sequence" in p) == ("stages" in p):
        raise InputError(src, "plan.sequence", p.get("sequence"), "give exactly one of 'sequence' and 'stages'")
    if "sequence" in p:
        if sequences is None:
            raise InputError(src, "plan.sequence", p["sequence"], "no substructure database to look the sequence up in")
        try:
            types = sequences(p["sequence"])
        except InputError as exc:
            raise InputError(src, "plan.sequence", p["sequence"], exc.reason) from None
        interval = _number(src, "plan.stage_interval", p.get("stage_interval", 0.0), nonneg=True)
        stages = [StageSpec(t, i * interval) for i, t in enumerate(types)]
    else:
        if not isinstance(p["stages"], list) or not p["stages"]:
            raise InputError(src, "plan.stages", p["stages"], "must be a non-empty list")
        for i, st in enumerate(p["stages"]):
            fld = f"plan.stages[{i}]"
            st = _mapping(src, fld, st, _STAGE_FIELDS)
            if not isinstance(st.get("type"), str):
                raise InputError(src, f"{fld}.type", st.get("type"), "must be a substructure type name")
            stages.append(StageSpec(st["type"], _number(src, f"{fld}.start", st.get("start", 0.0), nonneg=True)))
    if stages[0].start != 0.0:
        raise InputError(
            src, "plan.stages[0].start", stages[0].start, "the first substructure must be present at t = 0"
        )
    for i in range(1, len(stages)):
        if stages[i].start < stages[i - 1].start:
            raise InputError(src, f"plan.stages[{i}].start", stages[i].start, "stage start times must not decrease")
    loads = []
    raw_loads = p.get("loads", [])
    if not isinstance(raw_loads, list):
        raise InputError(src, "plan.loads", raw_loads, "must be a list")
    for i, ld in enumerate(raw_loads):
        fld = f"plan.loads[{i}]"
        ld = _mapping(src, fld, ld, _LOAD_FIELDS)
        target = ld.get("target", "newest")
        if not (
            target in LOAD_TARGETS
            or (isinstance(target, int) and not isinstance(target, bool) and 1 <= target <= len(stages))
        ):
            raise InputError(
                src, f"{fld}.target", target, f"must be one of {LOAD_TARGETS} or a substructure number 1..{len(stages)}"
            )
        frame = ld.get("frame", "tip")
        if frame not in LOAD_FRAMES:
            raise InputError(src, f"{fld}.frame", frame, f"must be one of {LOAD_FRAMES}")
        if "force" not in ld:
            raise InputError(src, f"{fld}.force", None, "required (N)")
        start = _number(src, f"{fld}.start", ld.get("start", 0.0), nonneg=True)
        end = math.inf if ld.get("end") is None else _number(src, f"{fld}.end", ld["end"], nonneg=True)
        if end < start:
            raise InputError(src, f"{fld}.end", end, f"before start = {start}")
        each = ld.get("each_stage", False)
        if not isinstance(each, bool):
            raise InputError(src, f"{fld}.each_stage", each, "must be true or false")
        loads.append(LoadSpec(target, frame, _number(src, f"{fld}.force", ld["force"]), start, end, each))
    c = _mapping(src, "plan.controller", p.get("controller", {}), _CONTROLLER_FIELDS)
    enabled = c.get("enabled", False)
    if not isinstance(enabled, bool):
        raise InputError(src, "plan.controller.enabled", enabled, "must be true or false")
    params = {}
    gains = c.get("gains")
    if gains is not None:
        _mapping(src, "plan.controller.gains", gains, {"first", "middle", "last"})
        for pos, g in gains.items():
            _mapping(src, f"plan.controller.gains.{pos}", g, {"kp", "kd", "kc", "kcd"})
            for k, v in g.items():
                params[f"{pos}.{k}"] = _number(src, f"plan.controller.gains.{pos}.{k}", v)
    for k, v in _mapping(src, "plan.controller.params", c.get("params", {}), set(c.get("params", {}) or {})).items():
        params[str(k)] = _number(src, f"plan.controller.params.{k}", v)
    law = str(c.get("law", "pd_consensus"))
    _check_law(src, "plan.controller", law, params)
    respawn = c.get("respawn", False)
    if not isinstance(respawn, bool):
        raise InputError(src, "plan.controller.respawn", respawn, "must be true or false")
    controller = ControllerSpec(enabled, law, params or None, respawn)
    swaps = []
    raw_swaps = p.get("swaps", [])
    if not isinstance(raw_swaps, list):
        raise InputError(src, "plan.swaps", raw_swaps, "must be a list")
    for i, sw in enumerate(raw_swaps):
        fld = f"plan.swaps[{i}]"
        sw = _mapping(src, fld, sw, _SWAP_FIELDS)
        sub = sw.get("substructure")
        if isinstance(sub, bool) or not isinstance(sub, int) or not 1 <= sub <= len(stages):
            raise InputError(src, f"{fld}.substructure", sub, f"must be a substructure number 1..{len(stages)}")
        sparams = {
            str(k): _number(src, f"{fld}.params.{k}", v)
            for k, v in _mapping(src, f"{fld}.params", sw.get("params", {}), set(sw.get("params", {}) or {})).items()
        }
        law_name = sw.get("law")
        if not isinstance(law_name, str):
            raise InputError(src, f"{fld}.law", law_name, "must be a control-law name")
        _check_law(src, fld, law_name, sparams)
        swaps.append(SwapSpec(_number(src, f"{fld}.t", sw.get("t"), nonneg=True), sub, law_name, sparams or None))
    stage_end = None
    if p.get("stage_end") is not None:
        se = _mapping(src, "plan.stage_end", p["stage_end"], _STAGE_END_FIELDS)
        rule = se.get("rule")
        if rule not in RULES:
            raise InputError(src, "plan.stage_end.rule", rule, f"must be one of {RULES}")
        values = {
            k: _number(src, f"plan.stage_end.{k}", v, positive=k != "min_duration", nonneg=True)
            for k, v in se.items()
            if k != "rule"
        }
        stage_end = StageEndRule(rule=rule, **values)
        if any(st.start != 0.0 for st in stages):
            raise InputError(
                src,
                "plan.stage_end",
                se,
                "with a stage_end rule, stages start when the previous one ends: give no start times",
            )
    plan = Plan(
        name=name,
        stages=tuple(stages),
        loads=tuple(loads),
        controller=controller,
        t_end=t_end,
        h=p.get("h", DEFAULT_H),
        rho_inf=p.get("rho_inf", DEFAULT_RHO_INF),
        mass=p.get("mass", "consistent"),
        description=str(p.get("description", "")),
        source=src,
        stage_end=stage_end,
        swaps=tuple(swaps),
    )
    _check_numbers(plan, src)
    return plan


def _check_law(src: str, fld: str, law: str, params: dict) -> None:
    """The law must be registered and accept ``params`` (checked before anything runs)."""
    from lss_core.control.registry import create_law

    try:
        create_law(law, params)
    except ValueError as exc:
        raise InputError(src, f"{fld}.law", law, str(exc)) from None


def parse_swap(text: str, n_substructures: int, source: str = "--swap") -> SwapSpec:
    """``T:SUB:LAW[:k=v,...]`` -> SwapSpec (the command-line form of a plan's swap)."""
    parts = text.split(":", 3)
    if len(parts) < 3:
        raise InputError(source, "swap", text, "must be T:SUB:LAW[:k=v,...]")
    try:
        t, sub = float(parts[0]), int(parts[1])
    except ValueError:
        raise InputError(source, "swap", text, "T must be a time in s and SUB a substructure number") from None
    if not (math.isfinite(t) and t >= 0) or not 1 <= sub <= n_substructures:
        raise InputError(source, "swap", text, f"needs T >= 0 and 1 <= SUB <= {n_substructures}")
    params = {}
    if len(parts) == 4 and parts[3]:
        for item in parts[3].split(","):
            key, sep, value = item.partition("=")
            try:
                params[key.strip()] = float(value)
            except ValueError:
                raise InputError(source, "swap", text, f"parameter {item!r} must be name=number") from None
            if not sep:
                raise InputError(source, "swap", text, f"parameter {item!r} must be name=number")
    _check_law(source, "swap", parts[2], params)
    return SwapSpec(t, sub, parts[2], params or None)


def load_plan(name_or_path: str, sequences=None) -> Plan:
    """A built-in plan by name (``v6``, ``c5``, ...) or a plan YAML file."""
    path = Path(name_or_path)
    if not path.suffix:
        builtin = plans_dir() / f"{name_or_path}.yaml"
        if not builtin.is_file():
            known = sorted(p.stem for p in plans_dir().glob("*.yaml"))
            raise InputError(
                str(name_or_path), "plan", name_or_path, f"no such built-in plan (known: {', '.join(known)})"
            )
        path = builtin
    if not path.is_file():
        raise InputError(str(path), "plan", str(path), "no such file")
    return parse_plan(read_yaml(path), str(path), sequences)


def frame_forces(plan: Plan, t: float, stage_starts: Sequence[float], n_present: int) -> np.ndarray:
    """Total z forces (N) of ``plan``'s loads on each present substructure's frames at time t.

    Returns shape (n_present, 2), columns ordered as
    :data:`lss_core.dynamics.mdma_integrator.INPUT_FRAMES` (actuator, tip).
    ``stage_starts`` are the times the present substructures were attached.
    """
    return frame_forces_of_loads(plan.loads, t, stage_starts, n_present)


def frame_forces_of_loads(
    loads: Sequence[LoadSpec], t: float, stage_starts: Sequence[float], n_present: int
) -> np.ndarray:
    """As :func:`frame_forces`, for a list of loads."""
    out = np.zeros((n_present, 2))
    for ld in loads:
        col = 0 if ld.frame == "actuator" else 1
        if ld.each_stage:
            # The window of the newest stage only: each impact hits the then-newest tip.
            t0 = stage_starts[n_present - 1]
            active = ld.start <= t - t0 <= ld.end
        else:
            active = ld.start <= t <= ld.end
        if not active:
            continue
        if ld.target == "every":
            out[:, col] += ld.force
        elif ld.target == "newest":
            out[n_present - 1, col] += ld.force
        elif ld.target <= n_present:
            out[ld.target - 1, col] += ld.force
    return out
