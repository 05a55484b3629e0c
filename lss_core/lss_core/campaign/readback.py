"""The values a case actually runs with, read back from the parsed plan and the built models.

A campaign that writes a value the simulation never uses (a key the plan
ignores, a gain overridden elsewhere, a dispersion that did not reach the
model) must not pass as a result: each requested value is read back from
the :class:`~lss_core.plan.Plan` that :func:`~lss_core.plan.parse_plan` made
of the case's plan, and for a material path from the model the derived type
was built into (its ``parameters``), and compared with what was requested
(:func:`mismatches`). Gains are read from the law object the plan's
parameters make, so an alias (``kp`` for every position) or a default counts
as what it is.
"""

from __future__ import annotations

import math
from dataclasses import asdict

from lss_core.campaign.paths import EVERY, STAGE_KEYS, PlanPath, get_value
from lss_core.plan import LoadSchema, Plan, SwapSchema
from lss_core.stage_rule import StageEndRule

#: Plan-level scalar fields (``t_end``, ...) read back as the Plan's attributes.
PLAN_SCALARS = ("t_end", "h", "rho_inf", "mass", "stage_interval")
CONTROLLER_FIELDS = ("enabled", "law", "respawn", "u_max")
POSITIONS = ("first", "middle", "last")
#: Options of the run, not of the plan (``run.<option>``): what ``lss simulate`` takes on its command line.
RUN_OPTIONS = ("timeout_policy",)
#: A material path inside a type definition -> the model's ``parameters`` key it becomes.
MODEL_PARAMETER = {
    ("material", "youngs_modulus"): "youngs_modulus",
    ("material", "density"): "density",
    ("material", "poisson_ratio"): "poisson_ratio",
    ("section", "area"): "area",
    ("damping", "stiffness_proportional"): "damping_beta",
    ("geometry", "thickness"): "thickness",
}


def path_problem(path: PlanPath) -> str | None:
    """Why ``path`` cannot be varied and read back, or None."""
    t = path.tokens
    head = t[0]
    if len(t) == 1 and head in (*PLAN_SCALARS, "stage_end", "loads", "swaps"):
        return None
    if head == "stage_end" and len(t) == 2 and isinstance(t[1], str):
        fields = tuple(StageEndRule.__dataclass_fields__)
        return None if t[1] in fields else f"stage_end has no field {t[1]!r} ({', '.join(fields)})"
    if head in ("loads", "swaps") and len(t) >= 2 and isinstance(t[1], int):
        fields = tuple((LoadSchema if head == "loads" else SwapSchema).model_fields)
        if len(t) == 2 or (len(t) == 3 and t[2] in fields) or (head == "swaps" and len(t) >= 4 and t[2] == "params"):
            return None
        return f"{head}[i] takes a whole entry or one of {', '.join(fields)}"
    if head == "controller" and len(t) >= 2:
        if len(t) == 2 and t[1] in CONTROLLER_FIELDS:
            return None
        if t[1] == "gains" and len(t) == 4 and t[2] in POSITIONS and isinstance(t[3], str):
            return None
        if t[1] == "params" and len(t) >= 3 and all(isinstance(x, str) for x in t[2:]):
            return None
        return f"controller takes {', '.join(CONTROLLER_FIELDS)}, gains.<first|middle|last>.<gain> or params.<name>"
    if head == "run":
        if len(t) == 2 and t[1] in RUN_OPTIONS:
            return None
        return f"run takes {', '.join(RUN_OPTIONS)} (an option of the run, not of the plan)"
    if head == "stages" and len(t) >= 3 and (isinstance(t[1], int) or t[1] == EVERY):
        if t[2] in STAGE_KEYS and len(t) == 3:
            return None
        if t[2] not in STAGE_KEYS and all(isinstance(x, str) for x in t[2:]):
            return None
        return "stages[i] takes type, start or a path into the substructure type (material.density)"
    return (
        "not a path the campaign can read back: use t_end, h, rho_inf, mass, stage_interval, stage_end[.field], "
        "loads[i][.field], swaps[i][.field], controller.<field>, controller.gains.<position>.<gain>, "
        "controller.params.<name>, stages[i|*].<type|start|material path> or run.timeout_policy"
    )


def _law_value(law: str, params, key: str):
    """The value the law object made of ``params`` holds for ``key`` (an alias: its first target)."""
    from lss_core.control.registry import law_class

    cls = law_class(law)  # one look-up: each scans the installed packages' entry points
    obj = cls(**dict(params or {}))
    targets = cls.ALIASES.get(key, (key,))
    return obj.parameters.get(targets[0])


def _load_dict(ld) -> dict:
    return {
        "target": ld.target,
        "frame": ld.frame,
        "force": ld.force,
        "start": ld.start,
        "end": None if math.isinf(ld.end) else ld.end,
        "each_stage": ld.each_stage,
    }


def _swap_dict(sw) -> dict:
    return {"t": sw.t, "substructure": sw.substructure, "law": sw.law, "params": dict(sw.params or {})}


def applied_value(plan: Plan, path: PlanPath, models=None, definitions=None, run=None):
    """What the parsed ``plan`` (and, for a material path, the models) holds at ``path``.

    ``models``: type name -> SubstructureModel (the run's); ``definitions``: type name -> the
    validated spec of a derived type (for a material path the model's parameters do not name);
    ``run``: the options the run is given (``run.<option>`` paths, :func:`run_options`).
    """
    t = path.tokens
    head = t[0]
    if head == "run":
        return run_options(run)[t[1]]
    if head == "stage_interval":
        starts = [s.start for s in plan.stages]
        step = starts[1] - starts[0] if len(starts) > 1 else 0.0
        return step if all(s == i * step for i, s in enumerate(starts)) else starts
    if len(t) == 1 and head in PLAN_SCALARS:
        return getattr(plan, head)
    if head == "stage_end":
        if plan.stage_end is None:
            return None
        rule = asdict(plan.stage_end)
        return rule if len(t) == 1 else rule.get(t[1])
    if head == "loads":
        entries = [_load_dict(ld) for ld in plan.loads]
        if len(t) == 1:
            return entries
        entry = entries[t[1]] if t[1] < len(entries) else None
        return entry if len(t) == 2 or entry is None else entry.get(t[2])
    if head == "swaps":
        if len(t) == 1:
            return [_swap_dict(sw) for sw in plan.swaps]
        if t[1] >= len(plan.swaps):
            return None
        sw = plan.swaps[t[1]]
        if len(t) == 2:
            return _swap_dict(sw)
        if t[2] == "params":
            return _law_value(sw.law, sw.params, ".".join(t[3:]))
        return _swap_dict(sw).get(t[2])
    if head == "controller":
        c = plan.controller
        if t[1] == "gains":
            return _law_value(c.law, c.params, f"{t[2]}.{t[3]}")
        if t[1] == "params":
            return _law_value(c.law, c.params, ".".join(t[2:]))
        return getattr(c, t[1])
    if head == "stages":
        stage = plan.stages[t[1]] if t[1] < len(plan.stages) else None
        if stage is None:
            return None
        if t[2] == "type":
            return stage.type_name
        if t[2] == "start":
            return stage.start
        key = MODEL_PARAMETER.get(tuple(t[2:]))
        if models is not None and key is not None:
            params = models(stage.type_name).parameters
            if key in params:
                return params[key]
        if definitions is not None and stage.type_name in definitions:
            return get_value(definitions[stage.type_name], t[2:], None)
        return None
    raise ValueError(f"no read-back for {path}")


def run_options(run) -> dict:
    """The run's options: ``run`` (a case's ``run.<option>`` values) over the defaults of ``lss simulate``.

    ``timeout_policy``: what a non-finite U becomes (:data:`lss_core.defaults.TIMEOUT_POLICIES`).
    """
    from lss_core import defaults

    out = {"timeout_policy": defaults.TIMEOUT_POLICY}
    out.update(run or {})
    return out


def run_option_error(option: str, value) -> str | None:
    """Why ``value`` is no valid value of run option ``option``, or None."""
    from lss_core import defaults

    if option == "timeout_policy" and value not in defaults.TIMEOUT_POLICIES:
        return f"run.timeout_policy = {value!r}: must be one of {', '.join(defaults.TIMEOUT_POLICIES)}"
    return None


def same_value(requested, applied) -> bool:
    """``applied`` is ``requested``: numbers exactly (2 == 2.0), mappings on the requested keys, lists entry by entry."""
    if isinstance(requested, dict):
        return isinstance(applied, dict) and all(
            k in applied and same_value(v, applied[k]) for k, v in requested.items()
        )
    if isinstance(requested, list):
        return (
            isinstance(applied, list)
            and len(requested) == len(applied)
            and all(same_value(a, b) for a, b in zip(requested, applied, strict=True))
        )
    if isinstance(requested, bool) or isinstance(applied, bool):
        return requested is applied
    if isinstance(requested, (int, float)) and isinstance(applied, (int, float)):
        return float(requested) == float(applied)
    return requested == applied


def mismatches(requested: dict, applied: dict) -> list[str]:
    """``path: requested X, applied Y`` for every requested value the run does not use."""
    return [
        f"{path}: requested {requested[path]!r}, applied {applied.get(path)!r}"
        for path in requested
        if not same_value(requested[path], applied.get(path))
    ]
