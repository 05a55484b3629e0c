"""``lss simulate``: offline runs of the reference cases or a plan file."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from lss_cli.common import (
    DEFAULT_OUT_STEM,
    ProgressBar,
    check_plan_types,
    check_writable_file,
    database_parent,
    default_out,
    open_db,
    out_parent,
    plan_parent,
    plan_text,
    resolve_plan,
    with_cli_swaps,
)
from lss_cli.modes import check_joints
from lss_cli.summary_lists import settling_times_text, start_times_text
from lss_core import defaults
from lss_core.resources import available_memory, format_bytes

#: Dense matrices kept per substructure type (its model: M consistent and lumped, K, C, ...).
MATRICES_PER_TYPE = 6
#: Dense DOF x DOF arrays per attached substructure in the integrator (its block's factor and iteration matrix).
MATRICES_PER_SUBSTRUCTURE = 1
#: Arrays of (steps+1) x N float64 in the result (tip_z, y, ydot, u) and of (steps+1,) (t, two residuals).
RESULT_COLUMN_ARRAYS = 4
RESULT_VECTOR_ARRAYS = 3
#: Where ``lss simulate`` writes without --out (:func:`lss_cli.common.default_out`), as ``lss run``'s directory.
DEFAULT_OUT = DEFAULT_OUT_STEM + ".npz"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="offline run of a reference case or an assembly plan",
        description="Integrate a case of docs/model.md section 7 (v6, v18 open loop; c5, c10 closed loop with the consensus "
        "PD of Eq. 23-25) or a user plan, and write the sampled outputs to an .npz file.",
        parents=[
            plan_parent(note="required"),
            out_parent(
                "output file",
                DEFAULT_OUT,
                metavar="FILE.npz",
                more=".npz is appended unless it ends in .npz (the path written is printed). Arrays: t (steps+1), "
                "tip_z, y, ydot, u (steps+1 x N; m, m/s, N), constraint_residual (steps+1, m)",
            ),
            database_parent(),
        ],
    )
    # The old spelling `lss simulate CASE` (before --plan was every verb's): kept for a release, with a note.
    p.add_argument("case", nargs="?", help=argparse.SUPPRESS)
    p.add_argument(
        "--method",
        choices=defaults.METHODS,
        default=defaults.METHOD,
        help="mdma: block model with Lagrange multipliers; tdma: merged-node model (default %(default)s)",
    )
    p.add_argument(
        "--timeout-policy",
        choices=defaults.TIMEOUT_POLICIES,
        default=defaults.TIMEOUT_POLICY,
        help="what a non-finite U (a law that failed) becomes: hold_last, zero, or abort (exit 3) "
        "(default %(default)s; as the plant's timeout_policy, lss run --timeout-policy)",
    )
    p.add_argument("--h", type=float, default=None, help=f"time step in s (default: the plan's, {defaults.H})")
    p.add_argument(
        "--rho-inf",
        type=float,
        default=None,
        help=f"generalized-alpha spectral radius at infinity, 0..1 (default: the plan's, {defaults.RHO_INF})",
    )
    p.add_argument("--t-end", type=float, default=None, help="end time in s (default: the plan's)")
    p.add_argument(
        "--mass",
        choices=defaults.MASS_KINDS,
        default=None,
        help=f"element mass matrix (default: the plan's, {defaults.MASS})",
    )
    p.add_argument(
        "--swap",
        action="append",
        default=[],
        metavar="T:SUB:LAW[:k=v,...]",
        help="switch substructure SUB's control law to LAW (with parameters k=v) at the first step with t >= T s; "
        "repeatable; added to the plan's swaps",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    from lss_core.errors import InputError
    from lss_core.offline import simulate_plan

    text = plan_text(args, "simulate")
    if text is None:
        raise InputError("--plan", "plan", None, "is required: a built-in plan name or a plan YAML file")
    db = open_db(args)
    plan = resolve_plan(text, sequences=db.sequence)
    plan = plan.with_overrides(h=args.h, rho_inf=args.rho_inf, t_end=args.t_end, mass=args.mass)
    plan = with_cli_swaps(plan, args.swap)
    cache = {}

    def models(name):
        if name not in cache:
            cache[name] = db.load_model(name)
        return cache[name]

    check_plan_types(plan, db)
    check_joints([stage.type_name for stage in plan.stages], db, plan.source or plan.name)
    out = output_path(args.out if args.out is not None else default_out(plan.name, ".npz"))
    check_memory(plan, models)
    check_writable_file(out)
    t0 = time.perf_counter()
    result = simulate_plan(
        plan,
        models,
        args.method,
        timeout_policy=args.timeout_policy,
        progress=ProgressBar(f"{plan.name} {args.method}"),
        build_progress=ProgressBar(f"{plan.name} building", unit="substructures"),
    )
    wall = time.perf_counter() - t0
    save_result(result, out)
    print(summary_text(plan, args.method, result, wall, out))
    bad = non_finite(result)
    if bad:
        print(f"lss simulate: error: the result is not finite ({bad}); {out} holds it as it is", file=sys.stderr)
        return 3
    return 0


def non_finite(result) -> str:
    """What in ``result`` is not finite (empty if everything is): NaN or inf where a value must be.

    The columns of a substructure hold NaN before it is attached (by design); from its
    attachment on, and in the constraint residuals everywhere, a NaN or inf means the run
    diverged or its input was not physical.
    """
    import numpy as np

    problems = []
    for name in ("constraint_residual", "constraint_velocity_residual"):
        values = getattr(result, name)
        if not np.isfinite(values).all():
            problems.append(f"{name} from t = {result.t[np.flatnonzero(~np.isfinite(values))[0]]:g} s")
    steps = np.arange(result.t.size)[:, None]
    present = int(result.meta.get("stages_assembled", result.y.shape[1]))
    starts = np.full(result.y.shape[1], result.t.size)  # never attached: NaN throughout
    starts[:present] = np.asarray(result.stage_start_step)[:present]
    attached = steps >= starts[None, :]
    for name in ("tip_z", "y", "ydot", "u"):
        values = getattr(result, name)
        wrong = attached & ~np.isfinite(values)
        if wrong.any():
            k, s = np.argwhere(wrong)[0]
            problems.append(f"{name} of substructure {s + 1} at t = {result.t[k]:g} s")
    return "; ".join(problems)


def save_result(result, out: Path) -> None:
    """Write ``result`` to ``out`` through a temporary file in the same directory: ``out`` is complete or untouched."""
    import os
    import tempfile

    from lss_core.errors import InputError

    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{out.name[:40]}.", suffix=".tmp.npz", dir=out.parent)
        os.close(fd)
        result.save(tmp)
        os.replace(tmp, out)
        tmp = None
    except OSError as exc:
        raise InputError("--out", "out", str(out), f"cannot be written: {exc.strerror or exc}") from None
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


def output_path(out) -> Path:
    """The file ``lss simulate --out OUT`` writes: OUT, with ``.npz`` appended unless it ends in ``.npz`` (numpy's rule)."""
    out = Path(out)
    return out if out.name.endswith(".npz") else out.with_name(out.name + ".npz")


def memory_estimate(plan, models) -> dict:
    """Bytes the offline run of ``plan`` holds at its largest: the result arrays and the model.

    Result: t, the two residuals ((steps+1) float64 each) and tip_z, y, ydot, u ((steps+1) x N
    float64 each), twice while compressing at the end is not counted. Model: every distinct type
    keeps :data:`MATRICES_PER_TYPE` dense DOF x DOF float64 matrices, every attached
    substructure :data:`MATRICES_PER_SUBSTRUCTURE` more.
    """
    steps = plan.n_steps
    n = max(1, len(plan.stages))
    result = 8 * (steps + 1) * (RESULT_COLUMN_ARRAYS * n + RESULT_VECTOR_ARRAYS)
    dof = {}
    for stage in plan.stages:
        if stage.type_name not in dof:
            dof[stage.type_name] = int(models(stage.type_name).n_dof)
    model = sum(MATRICES_PER_TYPE * 8 * d * d for d in dof.values())
    model += sum(MATRICES_PER_SUBSTRUCTURE * 8 * dof[s.type_name] ** 2 for s in plan.stages)
    return {"steps": steps, "substructures": n, "result_bytes": result, "model_bytes": model, "bytes": result + model}


def check_memory(plan, models, available: int | None = None) -> dict:
    """Refuse (InputError) a run whose :func:`memory_estimate` exceeds the available memory."""
    from lss_core.errors import InputError

    need = memory_estimate(plan, models)
    available = available_memory() if available is None else available
    if available is not None and need["bytes"] > available:
        result_bound = need["result_bytes"] >= need["model_bytes"]
        raise InputError(
            plan.source or plan.name,
            "plan.t_end / plan.h" if result_bound else "plan.stages",
            f"{plan.t_end:g} / {plan.h:g}" if result_bound else need["substructures"],
            f"the run would need about {format_bytes(need['bytes'])} of memory ({need['steps']:,} steps x "
            f"{need['substructures']:,} substructures: results {format_bytes(need['result_bytes'])}, model "
            f"{format_bytes(need['model_bytes'])}) but {format_bytes(available)} is available: "
            + ("use a larger --h or a shorter --t-end" if result_bound else "use fewer substructures"),
        )
    return need


def summary_text(plan, method: str, result, wall: float, out) -> str:
    """The short end-of-run summary: stages, settling, peak force, timing."""
    import numpy as np

    steps = result.t.size - 1
    lines = [
        f"{plan.name} ({method}): {result.meta['stages_assembled']} substructures, t = 0 .. {result.t[-1]:g} s, "
        f"{steps} steps of {plan.h:g} s",
        f"  max |tip_z| {np.nanmax(np.abs(result.tip_z)):.6g} m, max |U| {np.nanmax(np.abs(result.u)):.6g} N, "
        f"max |Phi q| {result.constraint_residual.max():.3g} m",
    ]
    if plan.stage_end is not None:
        where = f"{Path(out).name} (stage_start_step, settling_time)"
        starts = start_times_text([k * plan.h for k in result.stage_start_step], where)
        settle = settling_times_text(list(result.settling_time), where)
        lines.append(f"  stage start times (s): {starts}")
        lines.append(f"  settling times (s):    {settle}")
    rtf = result.t[-1] / wall if wall > 0 else float("inf")
    speed = f"{rtf:.0f}" if rtf >= 10 else f"{rtf:.2g}"  # 0.45x, not 0x, for a run slower than real time
    lines.append(f"  wall {wall:.2f} s ({1e3 * wall / max(steps, 1):.3f} ms/step, {speed}x real time) -> {out}")
    return "\n".join(lines)
