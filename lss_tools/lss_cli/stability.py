"""``lss stability``: closed-loop poles per stage: frequencies, damping ratios, the least-damped mode."""

from __future__ import annotations

import json
import sys

from lss_cli.common import (
    STAGES_SYNTAX,
    database_parent,
    default_out,
    open_db,
    out_parent,
    parse_stages,
    plan_parent,
    resolve_plan,
)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "stability",
        parents=[
            plan_parent(),
            out_parent("directory for the figures", "runs/PLAN-stability-YYYYmmdd-HHMMSS", metavar="DIR"),
            database_parent(),
        ],
        description="Per stage, the poles of the linear model with the plan's control law closed (or open): the "
        "lowest modes' frequencies and damping ratios, the least-damped mode, stable or not; figures of the "
        "damping ratio against stage and a pole map per stage.",
    )
    p.add_argument("--stages", default=None, help=f"{STAGES_SYNTAX} (default: every stage of the plan)")
    p.add_argument("--count", type=int, default=6, help="modes per stage in the table and figures (default 6)")
    p.add_argument("--loop", choices=("open", "closed"), default="closed", help="default closed")
    p.add_argument("--json", action="store_true", help="print the result as JSON instead of the table")
    p.add_argument("--no-plots", action="store_true", help="do not draw the figures")
    p.set_defaults(func=run)


def stage_poles(plan, models, stages, loop: str, count: int, progress=None) -> list:
    """:class:`lss_core.linear.poles.StagePoles` of each stage (sparse models where they are large)."""
    from lss_core.linear.poles import model_poles
    from lss_core.linear.state_space import linearize_stage

    out = []
    for i, stage in enumerate(stages):
        model = linearize_stage(plan, models, stage, loop, dense=False)
        out.append(model_poles(model, count))
        if progress is not None:
            progress(i + 1, len(stages))
    return out


def table_text(plan_name: str, loop: str, results, count: int) -> str:
    lines = [
        f"{plan_name}: {loop}-loop poles per stage (f in Hz, zeta the damping ratio)",
        f"{'stage':>5}  {'f1':>10} {'zeta1':>9}  {'least damped f':>14} {'zeta':>9}  {'max Re':>10}  stable",
    ]
    for r in results:
        ld = r.least_damped
        lines.append(
            f"{r.stage:>5}  {r.frequency_hz[0]:>10.5g} {r.damping_ratio[0]:>9.3g}  "
            f"{r.frequency_hz[ld]:>14.5g} {r.damping_ratio[ld]:>9.3g}  {r.max_real_part:>10.3g}  "
            f"{'yes' if r.stable else 'NO'}"
        )
    scope = {r.all_poles for r in results}
    if scope == {True}:
        lines.append("every pole of every stage computed")
    else:
        lines.append(
            f"stages with many states: the {2 * count + 6} poles of smallest magnitude computed (the lowest modes; "
            "stiffness-proportional damping damps the higher ones more)"
        )
    return "\n".join(lines)


def run(args) -> int:
    from pathlib import Path

    from lss_cli.common import ProgressBar
    from lss_core.errors import InputError
    from lss_core.linear.feedback import NonlinearLawError

    if args.plan is None:
        raise InputError("command line", "--plan", None, "give the plan: a built-in name or a plan file")
    if args.count < 1:
        raise InputError("--count", "count", args.count, "must be at least 1")
    db = open_db(args)
    plan = resolve_plan(args.plan, sequences=db.sequence)
    n = len(plan.stages)
    stages = parse_stages(args.stages, limit=n, what=f"the plan ({n} stages)") if args.stages else list(range(1, n + 1))
    cache: dict = {}

    def models(name):
        if name not in cache:
            cache[name] = db.load_model(name)
        return cache[name]

    try:
        results = stage_poles(
            plan, models, stages, args.loop, args.count, ProgressBar(f"{plan.name} stages", unit="stages")
        )
    except NonlinearLawError as exc:
        raise InputError(plan.source or plan.name, "controller.law", plan.controller.law, str(exc)) from None
    if args.json:
        doc = {"plan": plan.name, "loop": args.loop, "stages": [r.as_dict(args.count) for r in results]}
        json.dump(doc, sys.stdout, indent=1)
        print()
    else:
        print(table_text(plan.name, args.loop, results, args.count))
    if not args.no_plots:
        from lss_plots.stability_figures import draw_stability

        out = Path(args.out) if args.out else default_out(f"{plan.name}-stability")
        written = draw_stability(results, out, plan.name, args.loop, args.count)
        print(f"figures: {len(written)} in {out}", file=sys.stderr if args.json else sys.stdout)
    return 0 if all(r.stable for r in results) else 1
