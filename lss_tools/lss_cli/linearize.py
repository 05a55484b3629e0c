"""``lss linearize``: a stage's state-space model for control design (.npz or MATLAB .mat)."""

from __future__ import annotations

from lss_cli.common import database_parent, default_out, open_db, out_parent, plan_parent, resolve_plan

LOOPS = ("open", "closed")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "linearize",
        parents=[
            plan_parent(),
            out_parent("the model file, .npz or .mat (MATLAB)", "runs/PLAN-stageK-LOOP-YYYYmmdd-HHMMSS.npz"),
            database_parent(),
        ],
        description="The constrained structure at stage K (the plan's first K substructures, root fixed) as "
        "xdot = A x + B U + E w, y = C x + D U in independent coordinates (the null space of Phi): inputs the "
        "actuator forces U_i (N), disturbances the plan's loads w_j (N), outputs every y_i (m) and ydot_i (m/s). "
        "docs/control_design.md describes the model and the files.",
    )
    p.add_argument("--stage", type=int, required=True, metavar="K", help="the stage: the plan's first K substructures")
    p.add_argument(
        "--loop",
        choices=LOOPS,
        default="open",
        help="closed: close the plan's control law as static output feedback U = G y (Eq. 23; linear laws only: "
        "pd_consensus, pd_local, dvf, off); default open",
    )
    p.add_argument(
        "--modes",
        type=int,
        default=None,
        metavar="M",
        help="reduce to the lowest M modes of the constrained structure (modal coordinates, the plan's damping); "
        "each mode is checked and an unconverged one refused",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    from pathlib import Path

    from lss_core.errors import InputError
    from lss_core.linear.export import FORMATS, save_model
    from lss_core.linear.feedback import NonlinearLawError
    from lss_core.linear.state_space import ModalConvergenceError, linearize_stage

    if args.plan is None:
        raise InputError("command line", "--plan", None, "give the plan: a built-in name or a plan file")
    db = open_db(args)
    plan = resolve_plan(args.plan, sequences=db.sequence)
    if not 1 <= args.stage <= len(plan.stages):
        raise InputError("--stage", "stage", args.stage, f"the plan {plan.name!r} has stages 1 .. {len(plan.stages)}")
    if args.modes is not None and args.modes < 1:
        raise InputError("--modes", "modes", args.modes, "must be at least 1")
    out = Path(args.out) if args.out else default_out(f"{plan.name}-stage{args.stage}-{args.loop}", ".npz")
    if out.suffix not in FORMATS:
        raise InputError("--out", "out", str(out), f"must end in {' or '.join(FORMATS)}")
    try:
        model = linearize_stage(plan, db.load_model, args.stage, args.loop, args.modes)
    except NonlinearLawError as exc:
        raise InputError(plan.source or plan.name, "controller.law", plan.controller.law, str(exc)) from None
    except ModalConvergenceError as exc:
        raise InputError("--modes", "modes", args.modes, str(exc)) from None
    except ValueError as exc:
        raise InputError("--modes", "modes", args.modes, str(exc)) from None
    out.parent.mkdir(parents=True, exist_ok=True)
    save_model(model, out)
    form = "descriptor (sparse; M xdot = A x + ...)" if model.mass is not None else "standard"
    print(
        f"{plan.name} stage {model.stage} ({model.loop} loop, {model.coordinates} coordinates, {form}): "
        f"{model.n_states} states, {len(model.input_names)} inputs U, {len(model.disturbance_names)} disturbances w, "
        f"{len(model.output_names)} outputs -> {out}"
    )
    if model.frequencies_hz.size:
        f = model.frequencies_hz
        print(
            f"  modes {f[0]:.6g} .. {f[-1]:.6g} Hz, each eigenvalue steady to {model.mode_changes.max():.1e} "
            "(relative) under inverse iteration"
        )
    return 0
