"""``lss modes``: natural frequencies per stage (docs/model.md case F18, section 8 for panels)."""

from __future__ import annotations

import json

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
from lss_core import defaults

DEFAULT_STAGES = "1-18"
DEFAULT_SEQUENCE = "v18"
#: Above this relative gap between the eigensolver's frequencies and their Rayleigh quotients a
#: stage's modes are solved again by inverse iteration to convergence (lss_core.linear.state_space.lowest_modes).
CONVERGENCE_GAP = 1e-8


def check_joints(types, db, what: str) -> None:
    """Refuse (InputError) a chain whose substructures cannot be joined (e.g. a truss after a panel)."""
    from lss_core.errors import InputError
    from lss_core.seed import interface_mismatch

    bad = interface_mismatch(types, db.interfaces())
    if bad is not None:
        raise InputError(what, f"stages[{bad[0]}]", types[bad[0]], bad[1])


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "modes",
        help="lowest natural frequencies of each stage",
        description="Lowest natural frequencies (Hz) of the structure after each stage. Stage N is the first N "
        "substructures of the assembly sequence, root of the first fixed.",
        parents=[
            plan_parent(
                note="take the substructures from the plan: stage N is its first N stages (not with --sequence)"
            ),
            database_parent(),
            out_parent("with --shapes: directory for the mode-shape figures", "runs/PLAN-modes-YYYYmmdd-HHMMSS", "DIR"),
        ],
    )
    p.add_argument(
        "--stages",
        "--stage",
        default=None,
        help=f"stages to analyse: {STAGES_SYNTAX}; a range is cut at the sequence's length, a single stage past it "
        "is an error (default 1-18, i.e. every stage of a sequence of up to 18)",
    )
    p.add_argument("--count", type=int, default=6, help="number of frequencies per stage (default 6)")
    p.add_argument(
        "--method",
        choices=defaults.METHODS,
        default=defaults.METHOD,
        help="mdma: constrained eigenproblem of the block model with multipliers; tdma: merged-node model (default %(default)s)",
    )
    p.add_argument(
        "--mass",
        choices=defaults.MASS_KINDS,
        default=defaults.MASS,
        help="element mass matrix (default %(default)s)",
    )
    p.add_argument(
        "--sequence", default=None, help="assembly sequence from the database (default v18: 18 x truss_bay13)"
    )
    p.add_argument("--json", action="store_true", help='print {"stages": [{"stage": N, "frequencies_hz": [...]}, ...]}')
    p.add_argument(
        "--shapes",
        action="store_true",
        help="also draw the lowest --count mode shapes of each stage (deformed over undeformed, side and top view) "
        "into --out DIR",
    )
    p.set_defaults(func=run)


def check_count(count: int, models, stage: int) -> None:
    """InputError if ``count`` frequencies exceed what stage ``stage`` (``models``) has: its independent DOF."""
    from lss_core.dynamics.assembly import build_structure
    from lss_core.errors import InputError

    structure = build_structure(models)
    free = structure.n_dof - structure.n_multipliers
    if count > free - 1:
        raise InputError(
            "--count", "count", count, f"stage {stage} has {free} independent DOF: give at most {free - 1} frequencies"
        )


def converged_frequencies(models, count: int, mass: str):
    """(Hz, steady-to) of the stage's lowest modes by inverse iteration to convergence (refused if not)."""
    import numpy as np

    from lss_core.dynamics.assembly import build_structure
    from lss_core.linear.state_space import lowest_modes, stage_matrices

    sm = stage_matrices(build_structure(models, mass))
    omega2, _, _, change = lowest_modes(sm.stiffness, sm.mass, count, sm.strain)
    return np.sqrt(np.maximum(omega2, 0.0)) / (2 * np.pi), float(change.max())


def run(args) -> int:
    from lss_core.dynamics.modal import natural_frequencies
    from lss_core.errors import InputError

    if args.count < 1:
        raise InputError("--count", "count", args.count, "must be at least 1")
    parse_stages(args.stages or DEFAULT_STAGES)  # the syntax, before the database is opened
    if args.plan is not None and args.sequence is not None:
        raise InputError("command line", "--plan/--sequence", args.plan, "give at most one of --plan and --sequence")
    db = open_db(args)
    plan = None
    if args.plan is not None:
        plan = resolve_plan(args.plan, sequences=db.sequence)
        types = [stage.type_name for stage in plan.stages]
        what = f"plan {args.plan!r}"
    else:
        types = db.sequence(args.sequence or DEFAULT_SEQUENCE)
        what = f"sequence {args.sequence or DEFAULT_SEQUENCE!r}"
    check_joints(types, db, what)
    stages = parse_stages(args.stages or DEFAULT_STAGES, limit=len(types), what=what)
    cache = {}
    models = [cache.setdefault(t, db.load_model(t)) if t not in cache else cache[t] for t in types]
    check_count(args.count, models[: min(stages)], min(stages))
    result = []
    for n in stages:
        check: dict = {}
        freqs = natural_frequencies(models[:n], args.count, args.method, args.mass, check=check)
        row = {
            "stage": n,
            "frequencies_hz": [float(f) for f in freqs],
            # The eigensolver's own values against the reported Rayleigh quotients (docs: modal.py).
            "eigensolver_rel_gap": check.get("max_rel_gap"),
        }
        if args.method == "mdma" and (row["eigensolver_rel_gap"] or 0.0) > CONVERGENCE_GAP:
            from lss_core.linear.state_space import ModalConvergenceError

            try:
                freqs, steady = converged_frequencies(models[:n], args.count, args.mass)
            except ModalConvergenceError as exc:
                raise InputError(what, "stage", n, f"its lowest modes do not converge: {exc}") from None
            row["frequencies_hz"] = [float(f) for f in freqs]
            row["inverse_iteration_steady_to"] = steady
        result.append(row)
    if args.shapes:
        draw_shapes(args, plan.name if plan is not None else (args.sequence or DEFAULT_SEQUENCE), models, stages)
    if args.json:
        print(json.dumps({"method": args.method, "mass": args.mass, "stages": result}))
        return 0
    if plan is not None:  # the plan's name: --plan NAME and --plan FILE print the same
        print(f"plan {plan.name}: {len(types)} stages ({', '.join(types)})")
    print(f"natural frequencies (Hz), {args.method.upper()}, {args.mass} mass")
    print("stage  " + "  ".join(f"f{i + 1:<10d}" for i in range(args.count)))
    for row in result:
        print(f"{row['stage']:5d}  " + "  ".join(f"{f:<11.6g}" for f in row["frequencies_hz"]))
    for row in result:
        if "inverse_iteration_steady_to" in row:
            print(
                f"note: at stage {row['stage']} the eigensolver's own frequencies differ from their Rayleigh quotients "
                f"by up to {row['eigensolver_rel_gap']:.1e}; the modes were iterated to convergence (inverse iteration, "
                f"every eigenvalue steady to {row['inverse_iteration_steady_to']:.0e}) and those are reported"
            )
    return 0


def draw_shapes(args, name: str, models, stages) -> None:
    """The mode-shape figures of every stage in ``stages`` into ``args.out``."""
    import sys
    from pathlib import Path

    from lss_core.linear.mode_shapes import stage_mode_shapes
    from lss_plots.mode_shape_figures import draw_mode_shapes

    out = Path(args.out) if args.out else default_out(f"{name}-modes")
    written = []
    for n in stages:
        shapes = stage_mode_shapes(models[:n], args.count, args.mass)
        written += draw_mode_shapes(shapes, out, f"{name} stage {n}")
    print(f"mode shapes: {len(written)} figures in {out}", file=sys.stderr if args.json else sys.stdout)
