"""``lss simulate``: offline runs of the reference cases or a plan file."""

from __future__ import annotations

import time
from pathlib import Path

from lss_cli.common import ProgressBar, add_database_option, check_plan_types, open_db, with_cli_swaps
from lss_core import defaults


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="offline run of a reference case or an assembly plan",
        description="Integrate a case of docs/model.md section 7 (v6, v18 open loop; c5, c10 closed loop with the consensus "
        "PD of Eq. 23-25) or a user plan, and write the sampled outputs to an .npz file.",
    )
    p.add_argument("case", nargs="?", help="built-in plan: v6, v18, c5, c10 (or any name in msgs_config/config/plans)")
    p.add_argument("--plan", metavar="FILE.yaml", help="a plan file instead of a built-in case (format: README.md)")
    p.add_argument(
        "--method",
        choices=defaults.METHODS,
        default=defaults.METHOD,
        help="mdma: block model with Lagrange multipliers; tdma: merged-node model (default %(default)s)",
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
        "--out",
        metavar="FILE.npz",
        required=True,
        help="output: t (steps+1), tip_z, y, ydot, u (steps+1 x N; m, m/s, N), constraint_residual (steps+1, m)",
    )
    p.add_argument(
        "--swap",
        action="append",
        default=[],
        metavar="T:SUB:LAW[:k=v,...]",
        help="switch substructure SUB's control law to LAW (with parameters k=v) at the first step with t >= T s; "
        "repeatable; added to the plan's swaps",
    )
    add_database_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from lss_core.errors import InputError
    from lss_core.offline import simulate_plan
    from lss_core.plan import load_plan

    if (args.case is None) == (args.plan is None):
        raise InputError("command line", "CASE/--plan", args.case or args.plan, "give exactly one of CASE and --plan")
    db = open_db(args)
    plan = load_plan(args.plan or args.case, sequences=db.sequence)
    plan = plan.with_overrides(h=args.h, rho_inf=args.rho_inf, t_end=args.t_end, mass=args.mass)
    plan = with_cli_swaps(plan, args.swap)
    cache = {}

    def models(name):
        if name not in cache:
            cache[name] = db.load_model(name)
        return cache[name]

    check_plan_types(plan, db)
    t0 = time.perf_counter()
    result = simulate_plan(
        plan,
        models,
        args.method,
        progress=ProgressBar(f"{plan.name} {args.method}"),
        build_progress=ProgressBar(f"{plan.name} building", unit="substructures"),
    )
    wall = time.perf_counter() - t0
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    result.save(out)
    print(summary_text(plan, args.method, result, wall, out))
    return 0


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
        starts = ", ".join(f"{k * plan.h:g}" for k in result.stage_start_step)
        settle = ", ".join("-" if np.isnan(s) else f"{s:.2f}" for s in result.settling_time)
        lines.append(f"  stage start times (s): {starts}")
        lines.append(f"  settling times (s):    {settle}")
    rtf = result.t[-1] / wall if wall > 0 else float("inf")
    lines.append(f"  wall {wall:.2f} s ({1e3 * wall / max(steps, 1):.3f} ms/step, {rtf:.0f}x real time) -> {out}")
    return "\n".join(lines)
