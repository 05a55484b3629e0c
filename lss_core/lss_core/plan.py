"""Assembly plans: which substructures, when, under which loads and control.

A plan is a YAML file with a root key ``plan`` (format in docs/formats.md);
the reference cases of docs/model.md section 7 are plans in
``msgs_config/config/plans/``. Every error names the file, field and value.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, PrivateAttr, ValidationInfo, model_validator

from lss_core import defaults
from lss_core.config_paths import plans_dir
from lss_core.control.base import MAX_GAIN
from lss_core.errors import InputError
from lss_core.schema import Boolean, Integer, Real, Schema, field_error, validate
from lss_core.stage_rule import StageEndRule, StageEndSchema
from lss_core.yaml_io import read_yaml

DEFAULT_H = defaults.H  # s, docs/model.md section 5
DEFAULT_RHO_INF = defaults.RHO_INF
LOAD_FRAMES = ("tip", "actuator")
LOAD_TARGETS = ("every", "newest")


#: Tolerance of :func:`step_of_time`, in steps: a time within this of a step time is that step's.
STEP_TOLERANCE = 1e-9


def step_of_time(t: float, h: float) -> int:
    """The first step k >= 0 with k h >= t (s, s), a time within 1e-9 steps of k h counting as k h.

    The one rule that turns a plan's times (stage starts, swaps) into steps: with
    h = 0.03 s, t = 0.33 s is step 11 although 11 * 0.03 = 0.32999999999999996.
    """
    return max(math.ceil(t / h - STEP_TOLERANCE), 0)


@dataclass(frozen=True)
class StageSpec:
    """One stage: a substructure type appended at ``start`` (s)."""

    type_name: str
    start: float

    def step(self, h: float) -> int:
        """The step the substructure is present from (:func:`step_of_time` of ``start``)."""
        return step_of_time(self.start, h)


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
    law: str = defaults.CONTROL_LAW
    params: dict | None = None
    respawn: bool = False  # the manager restarts a controller process that dies
    u_max: float = defaults.U_MAX  # N, |U| is clipped to this


@dataclass(frozen=True)
class SwapSpec:
    """Switch substructure ``substructure``'s law at the first step with t_k ≥ ``t`` (s)."""

    t: float
    substructure: int
    law: str
    params: dict | None = None

    def step(self, h: float) -> int:
        """The first step k with k h ≥ t (:func:`step_of_time`)."""
        return step_of_time(self.t, h)


@dataclass(frozen=True)
class Plan:
    name: str
    stages: tuple[StageSpec, ...]
    loads: tuple[LoadSpec, ...]
    controller: ControllerSpec
    t_end: float
    h: float = DEFAULT_H
    rho_inf: float = DEFAULT_RHO_INF
    mass: str = defaults.MASS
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


# --------------------------------------------------------------------------
# The schema of a plan file (docs/formats.md is generated from it)


class _PlanSchema(Schema):
    list_allowed_keys = True


class StageSchema(_PlanSchema):
    """``plan.stages[i]``: one substructure and the time it is attached."""

    type: str = Field(description="substructure type name (in the substructure database), -")
    start: Real = Field(0.0, ge=0, description="time the substructure is attached, s")


class LoadSchema(_PlanSchema):
    """``plan.loads[i]``: a z force on a frame of some substructures during a time window."""

    target: Literal["every", "newest"] | Integer = Field(
        "newest",
        description="'every' assembled substructure, the 'newest' one at t_k, or a 1-based substructure number, -",
    )
    frame: Literal[LOAD_FRAMES] = Field("tip", description="frame the force acts on, -")
    force: Real = Field(description="z force, N")
    start: Real = Field(0.0, ge=0, description="first time the force acts, s")
    end: Real | None = Field(None, ge=0, description="last time the force acts (none: to the end of the run), s")
    each_stage: Boolean = Field(
        False, description="measure start and end from the start of every stage (the newest substructure), -"
    )

    @model_validator(mode="after")
    def _window(self) -> LoadSchema:
        if self.end is not None and self.end < self.start:
            raise field_error(("end",), self.end, f"before start = {self.start}")
        return self


class PositionGainsSchema(_PlanSchema):
    """``plan.controller.gains.<position>``: Eq. 23 gains of the first, middle or last substructure."""

    kp: Real | None = Field(None, ge=0, le=MAX_GAIN, description="position gain on own y, N/m")
    kd: Real | None = Field(None, ge=0, le=MAX_GAIN, description="velocity gain on own ydot, N s/m")
    kc: Real | None = Field(
        None, ge=0, le=MAX_GAIN, description="coordination gain on y differences to the neighbours, N/m"
    )
    kcd: Real | None = Field(
        None, ge=0, le=MAX_GAIN, description="coordination gain on ydot differences to the neighbours, N s/m"
    )


class GainsSchema(_PlanSchema):
    """``plan.controller.gains``: gains by position along the truss (unset ones keep the law's defaults)."""

    first: PositionGainsSchema | None = Field(None, description="gains of substructure 1")
    middle: PositionGainsSchema | None = Field(None, description="gains of the substructures between")
    last: PositionGainsSchema | None = Field(None, description="gains of the last substructure")

    def flat(self) -> dict[str, float]:
        """``{"first.kp": value, ...}`` of the gains given."""
        out = {}
        for pos in ("first", "middle", "last"):
            g = getattr(self, pos)
            if g is not None:
                out.update({f"{pos}.{k}": v for k, v in g.model_dump(exclude_none=True).items()})
        return out


def _law_error(law: str, params: dict) -> str | None:
    """Why ``law`` with ``params`` cannot run (not registered, unknown parameter, bad value), or None."""
    from lss_core.control.registry import create_law

    try:
        create_law(law, params)
    except ValueError as exc:
        return str(exc)
    return None


def _check_law_fields(law: str, params: dict, where: tuple) -> None:
    """Raise a field error for the first bad value of a known parameter (at ``where + (name,)``),
    else for the law (not registered, unknown parameter)."""
    from lss_core.control.registry import law_class

    try:
        cls = law_class(law)
    except ValueError as exc:
        raise field_error(("law",), law, str(exc)) from None
    for key, value in params.items():
        if key in cls.PARAMETERS or key in cls.ALIASES:
            reason = cls.parameter_error(key, value)
            if reason:
                raise field_error((*where, key), value, reason)
    reason = _law_error(law, params)
    if reason:
        raise field_error(("law",), law, reason)


class ControllerSchema(_PlanSchema):
    """``plan.controller``: the control law every substructure's controller runs."""

    enabled: Boolean = Field(False, description="run controllers (false: open loop), -")
    law: str = Field(
        defaults.CONTROL_LAW, description="registered control-law name (lss controller list --laws-only lists them), -"
    )
    gains: GainsSchema | None = Field(None, description="Eq. 23 gains by position, see below")
    params: dict[str, Real] = Field(
        {},
        description="flat law parameters, e.g. last.kd or gain (units as the law declares them; "
        f"gains are within the law's BOUNDS, by default 0 .. {MAX_GAIN:g})",
    )
    respawn: Boolean = Field(False, description="the manager restarts a controller process that dies, -")
    u_max: Real = Field(
        defaults.U_MAX,
        gt=0,
        description="saturation of the control force: |U| is clipped to it and every clip is counted, N",
    )

    def flat_params(self) -> dict[str, float]:
        return {**(self.gains.flat() if self.gains else {}), **self.params}

    @model_validator(mode="after")
    def _law(self) -> ControllerSchema:
        _check_law_fields(self.law, self.params, ("params",))
        _check_law_fields(self.law, self.flat_params(), ("params",))
        return self


class SwapSchema(_PlanSchema):
    """``plan.swaps[i]``: switch one substructure's law at a time."""

    t: Real = Field(ge=0, description="the swap happens at the first step with t_k >= t, s")
    substructure: Integer = Field(ge=1, description="1-based substructure number, -")
    law: str = Field(description="registered control-law name, -")
    params: dict[str, Real] = Field(
        {},
        description="flat parameters of the new law (units as the law declares them; "
        f"gains are within the law's BOUNDS, by default 0 .. {MAX_GAIN:g})",
    )

    @model_validator(mode="after")
    def _law(self) -> SwapSchema:
        _check_law_fields(self.law, self.params, ("params",))
        return self


class PlanNumericsSchema(_PlanSchema):
    """The numerical settings of a plan (also checked after command-line overrides)."""

    t_end: Real = Field(gt=0, description="simulated time, s")
    h: Real = Field(defaults.H, gt=0, description="time step, s")
    rho_inf: Real = Field(defaults.RHO_INF, ge=0, le=1, description="generalized-alpha spectral radius at infinity, -")
    mass: Literal[defaults.MASS_KINDS] = Field(defaults.MASS, description="element mass matrices, -")

    @model_validator(mode="after")
    def _step(self) -> PlanNumericsSchema:
        if self.h > self.t_end:
            raise field_error(("h",), self.h, f"larger than t_end = {self.t_end}")
        return self


class PlanBodySchema(PlanNumericsSchema):
    """``plan``: an assembly plan (give exactly one of ``sequence`` and ``stages``)."""

    name: str | None = Field(None, description="plan name (default: the file name without .yaml), -")
    description: str = Field("", description="one line for listings, -")
    sequence: str | None = Field(None, description="assembly sequence name in the substructure database, -")
    stage_interval: Real = Field(0.0, ge=0, description="with sequence: time between stage starts, s")
    stages: list[StageSchema] | None = Field(None, min_length=1, description="the substructures in order")
    stage_end: StageEndSchema | None = Field(
        None, description="rule that ends each stage (none: stages start at their start times)"
    )
    loads: list[LoadSchema] = Field([], description="external z forces")
    controller: ControllerSchema = Field(ControllerSchema(), description="the controllers")
    swaps: list[SwapSchema] = Field([], description="scripted law swaps")

    _stages: tuple[StageSpec, ...] = PrivateAttr(())

    @model_validator(mode="after")
    def _cross_fields(self, info: ValidationInfo) -> PlanBodySchema:
        if (self.sequence is None) == (self.stages is None):
            raise field_error(("sequence",), self.sequence, "give exactly one of 'sequence' and 'stages'")
        if self.sequence is not None:
            lookup = (info.context or {}).get("sequences")
            if lookup is None:
                raise field_error(("sequence",), self.sequence, "no substructure database to look the sequence up in")
            try:
                types = lookup(self.sequence)
            except InputError as exc:
                raise field_error(("sequence",), self.sequence, exc.reason) from None
            stages = tuple(StageSpec(t, i * self.stage_interval) for i, t in enumerate(types))
        else:
            stages = tuple(StageSpec(st.type, st.start) for st in self.stages)
        if stages[0].start != 0.0:
            raise field_error(
                ("stages", 0, "start"), stages[0].start, "the first substructure must be present at t = 0"
            )
        for i in range(1, len(stages)):
            if stages[i].start < stages[i - 1].start:
                raise field_error(("stages", i, "start"), stages[i].start, "stage start times must not decrease")
        n = len(stages)
        for i, ld in enumerate(self.loads):
            if isinstance(ld.target, int) and not 1 <= ld.target <= n:
                raise field_error(
                    ("loads", i, "target"),
                    ld.target,
                    f"must be one of {LOAD_TARGETS} or a substructure number 1..{n}",
                )
        for i, sw in enumerate(self.swaps):
            if sw.substructure > n:
                raise field_error(
                    ("swaps", i, "substructure"), sw.substructure, f"must be a substructure number 1..{n}"
                )
            reason = swap_after_end(sw.t, self.h, self.t_end)
            if reason:
                raise field_error(("swaps", i, "t"), sw.t, reason)
        if self.stage_end is not None and any(st.start != 0.0 for st in stages):
            raise field_error(
                ("stage_end",),
                self.stage_end.model_dump(),
                "with a stage_end rule, stages start when the previous one ends: give no start times",
            )
        self._stages = stages
        return self

    def to_plan(self, source: str) -> Plan:
        return Plan(
            name=self.name if self.name is not None else Path(source).stem,
            stages=self._stages,
            loads=tuple(
                LoadSpec(ld.target, ld.frame, ld.force, ld.start, math.inf if ld.end is None else ld.end, ld.each_stage)
                for ld in self.loads
            ),
            controller=ControllerSpec(
                self.controller.enabled,
                self.controller.law,
                self.controller.flat_params() or None,
                self.controller.respawn,
                self.controller.u_max,
            ),
            t_end=self.t_end,
            h=self.h,
            rho_inf=self.rho_inf,
            mass=self.mass,
            description=self.description,
            source=source,
            stage_end=None if self.stage_end is None else self.stage_end.rule_object(),
            swaps=tuple(SwapSpec(sw.t, sw.substructure, sw.law, dict(sw.params) or None) for sw in self.swaps),
        )


class PlanFileSchema(_PlanSchema):
    """A plan file: the root key ``plan``."""

    plan: PlanBodySchema = Field(description="the assembly plan")


def swap_after_end(t: float, h: float, t_end: float) -> str | None:
    """Why a swap at ``t`` (s) never happens in a run to ``t_end`` with steps of ``h``, or None."""
    if step_of_time(t, h) > round(t_end / h):
        return f"after t_end = {t_end:g} s: the swap would never happen"
    return None


def _check_numbers(plan: Plan, src: str) -> None:
    fields = {"t_end": plan.t_end, "h": plan.h, "rho_inf": plan.rho_inf, "mass": plan.mass}
    validate(PlanNumericsSchema, fields, src, "plan")
    for i, sw in enumerate(plan.swaps):
        reason = swap_after_end(sw.t, plan.h, plan.t_end)
        if reason:
            raise InputError(src, f"plan.swaps[{i}].t", sw.t, reason)


def parse_plan(data, source: str, sequences=None) -> Plan:
    """Validate a plan mapping (the content of the YAML file).

    ``sequences`` is a callable name -> list of type names (the database's),
    used for ``sequence:``.
    """
    src = str(source)
    if not isinstance(data, dict) or "plan" not in data:
        raise InputError(src, "plan", None, "the file must have a root key 'plan'")
    parsed = validate(PlanFileSchema, data, src, context={"sequences": sequences})
    return parsed.plan.to_plan(src)


def _check_law(src: str, fld: str, law: str, params: dict) -> None:
    """The law must be registered and accept ``params`` (checked before anything runs)."""
    reason = _law_error(law, params)
    if reason:
        raise InputError(src, f"{fld}.law", law, reason)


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
