"""``lss plot``: the paper's figures as PNGs, from an offline result or a run directory."""

from __future__ import annotations

from pathlib import Path

from lss_cli.common import STAGES_SYNTAX, database_parent, open_db, out_parent, parse_stages

#: (file name, paper figure) in the order they are made.
FIGURES = (
    ("first_frequency_per_stage.png", "Fig. 5"),
    ("tip_responses.png", "Fig. 6"),
    ("mdma_tdma_error.png", "Fig. 7"),
    ("mdma_tdma_relative_error.png", "Fig. 8"),
    ("control_response.png", "Fig. 10"),
    ("control_force.png", "Fig. 11"),
    ("sparsity.png", "Fig. 1, 4"),
    ("stage_timeline.png", "assembly"),
)
DEFAULT_STAGES_NPZ = 18
DEFAULT_SEQUENCE = "v18"
SPARSITY_MAX_STAGE = 3  # stages 1..3 (3 blocks of 168 DOF) are shown in full
#: Where the PNGs go without --out (:func:`default_out_dir`).
DEFAULT_OUT = "RUN_DIR/plots for a run directory, as `lss run` writes them; NAME-plots beside FILE.npz or a bag"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plot",
        help="PNGs of the paper's figures from an .npz of `lss simulate` or a run directory of `lss run`",
        description="Write the paper's figures as PNGs: first frequency per stage (Fig. 5), tip responses (Fig. 6), "
        "MDMA-TDMA error (Fig. 7-8, with --compare), controlled response and control force (Fig. 10-11), sparsity "
        "of M, K, Phi (Fig. 1, 4) and the assembly timeline. Figures the data cannot support are skipped and "
        "listed on stdout.",
        parents=[
            out_parent("directory for the PNGs, created if missing", DEFAULT_OUT, metavar="DIR"),
            database_parent(),
        ],
    )
    p.add_argument(
        "source", metavar="SOURCE", help="FILE.npz written by `lss simulate`, or RUN_DIR written by `lss run`"
    )
    p.add_argument(
        "--compare",
        metavar="FILE",
        help="a second result of the same case: with the other --method it gives the MDMA-TDMA error "
        "figures; open loop (U = 0) it is drawn dashed in the control-response figure",
    )
    p.add_argument(
        "--stages",
        default=None,
        help=f"stages of the frequency figure: {STAGES_SYNTAX}, as in `lss modes`; a range is cut at the "
        "sequence's length (default 1-N, N the run's number of substructures, or "
        f"1-{DEFAULT_STAGES_NPZ} for an .npz without growth of at most {DEFAULT_STAGES_NPZ}; above 20 stages "
        "the series 1, 2, 5, 10, 20, 50, ..., N: each stage is an eigen-solve, about 3 s at N = 1000)",
    )
    p.add_argument(
        "--sequence",
        default=None,
        help=f"assembly sequence for the frequency and sparsity figures (default: the run's types; "
        f"{DEFAULT_SEQUENCE} for an .npz)",
    )
    p.add_argument("--dpi", type=float, default=150.0, help="resolution of the PNGs in dots per inch (default 150)")
    p.set_defaults(func=run)


def default_out_dir(source) -> Path:
    """The directory ``lss plot SOURCE`` writes without --out (:data:`DEFAULT_OUT`).

    A run directory of ``lss run`` (it has bag/ or summary.json): its plots/. An .npz file or a
    bare bag directory: NAME-plots beside it (NAME: the file's name without .npz, or the bag's).
    """
    source = Path(source)
    if source.is_dir() and ((source / "bag").is_dir() or (source / "summary.json").is_file()):
        return source / "plots"
    name = source.name[: -len(".npz")] if source.name.endswith(".npz") else source.name
    return source.with_name(f"{name}-plots")


def check_out_directory(out: Path, option: str = "--out") -> None:
    """InputError unless ``out`` is a directory or can be made one (before anything is loaded)."""
    from lss_core.errors import InputError

    if out.exists() and not out.is_dir():
        raise InputError(option, "out", str(out), "exists and is not a directory: --out takes a directory for the PNGs")
    ancestor = out
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise InputError(option, "out", str(out), f"cannot be made: {ancestor} is not a directory")


def _models(db, types):
    cache = {}
    for name in types:
        if name not in cache:
            cache[name] = db.load_model(name)
    return [cache[name] for name in types]


def frequency_stages(n: int) -> list:
    """The stages of the frequency figure without --stages: 1..n up to LEGEND_MAX, else the 1-2-5 series
    up to n and n itself (1, 2, 5, 10, 20, 50, ..., n): each stage is an eigen-solve that grows with it
    (about 3 s at 1000 substructures), so every stage of a 1000-stage run would take about 25 minutes."""
    from lss_plots.figures import LEGEND_MAX

    if n <= LEGEND_MAX:
        return list(range(1, n + 1))
    series, decade = set(), 1
    while decade <= n:
        series.update(m * decade for m in (1, 2, 5) if m * decade <= n)
        decade *= 10
    return sorted(series | {n})


#: Seconds between two progress lines of the frequency figure's eigen-solves.
PROGRESS_INTERVAL_S = 5.0


def first_frequencies(models, stages, say=print, interval: float = PROGRESS_INTERVAL_S) -> list:
    """f1 (Hz) of each stage (the first ``s`` of ``models``), with a progress line every ``interval`` s."""
    import time

    from lss_core.dynamics.modal import natural_frequencies

    t0 = last = time.perf_counter()
    out = []
    for done, n in enumerate(stages, start=1):
        out.append(float(natural_frequencies(models[:n], 1)[0]))
        now = time.perf_counter()
        if now - last >= interval and done < len(stages):
            last = now
            say(f"  first natural frequencies: {done} of {len(stages)} stages (stage {n}), {now - t0:.0f} s")
    return out


def sparsity_stages(n: int) -> list:
    """Stages 1, N/2, N with N capped at :data:`SPARSITY_MAX_STAGE`: [1], [1, 2] or [1, 2, 3]."""
    n = max(1, min(n, SPARSITY_MAX_STAGE))
    return sorted({1, (n + 1) // 2, n})


def run(args) -> int:
    import numpy as np

    from lss_core.dynamics.assembly import build_structure
    from lss_core.errors import InputError
    from lss_plots import figures as F
    from lss_plots import sparsity_figures
    from lss_plots.sources import load_source

    if not (0 < args.dpi <= 1200):
        raise InputError("--dpi", "dpi", args.dpi, "must be in (0, 1200]")
    if args.stages is not None:
        parse_stages(args.stages)  # the syntax, before anything is loaded
    out = Path(args.out) if args.out is not None else default_out_dir(args.source)
    check_out_directory(out, "--out" if args.out is not None else "the default --out")
    data = load_source(args.source)
    compare = load_source(args.compare) if args.compare else None
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError("--out", "out", str(out), f"cannot be made: {exc.strerror or exc}") from None
    written, skipped = [], []

    def save(fig, name):
        path = out / name
        F.save_figure(fig, path, args.dpi)
        written.append(path)
        print(f"wrote {path}")

    def skip(names, reason):
        for name in names:
            skipped.append(name)
        print(f"skipped {', '.join(names)}: {reason}")

    # types of stage 1..N for the model-based figures (Fig. 5, Fig. 1/4)
    db = open_db(args)
    if args.sequence is not None or not data.types:
        seq_name = args.sequence or DEFAULT_SEQUENCE
        types = list(db.sequence(seq_name))
        types_from = f"sequence {seq_name}"
    else:
        types = list(data.types)
        types_from = "the run's types"
    if args.stages is not None:
        stages = parse_stages(args.stages, limit=len(types), what=types_from)
    elif data.kind == "run" or data.grows or data.n_substructures > DEFAULT_STAGES_NPZ:
        stages = frequency_stages(min(data.n_substructures, len(types)))
    else:
        stages = list(range(1, min(DEFAULT_STAGES_NPZ, len(types)) + 1))
    n_stages = stages[-1]
    models = _models(db, types[:n_stages])
    model_label = f"{data.name}: {types_from}"

    # Fig. 5
    if args.stages is None and len(stages) < n_stages:
        print(
            f"first_frequency_per_stage.png: {len(stages)} of the {n_stages} stages "
            f"({', '.join(map(str, stages))}; --stages 1-{n_stages} draws every one)"
        )
    freqs = first_frequencies(models, stages)
    save(
        F.first_frequency_figure(stages, freqs, model_label, types[:n_stages], highlight=data.n_substructures),
        "first_frequency_per_stage.png",
    )

    # Fig. 6
    if np.isfinite(data.tip_z).any():
        save(F.tip_response_figure(data), "tip_responses.png")
    else:
        skip(["tip_responses.png"], f"{data.source} has no tip displacements")

    # Fig. 7-8
    error_names = ["mdma_tdma_error.png", "mdma_tdma_relative_error.png"]
    if compare is None:
        skip(error_names, "no --compare result (e.g. the same case with --method tdma)")
    else:
        reason = _comparable(data, compare)
        if reason is None:
            _, err, _, _, _ = F.method_errors(data, compare)
            if not np.isfinite(err).any() or np.nanmax(err) == 0.0:
                reason = "the two results are identical (zero difference)"
        if reason is None:
            fig_abs, fig_rel = F.method_error_figures(data, compare)
            save(fig_abs, error_names[0])
            save(fig_rel, error_names[1])
        else:
            skip(error_names, reason)

    # Fig. 10-11
    if data.has_control:
        open_loop = compare if compare is not None and compare.is_open_loop else None
        if compare is not None and open_loop is None:
            print(f"note: {compare.source} is not open loop (U != 0); control_response.png has no uncontrolled curves")
        save(F.control_response_figure(data, open_loop), "control_response.png")
        save(F.control_force_figure(data), "control_force.png")
    else:
        skip(["control_response.png", "control_force.png"], f"no control in {data.name} (U is zero everywhere)")

    # Fig. 1 and 4
    sp_stages = sparsity_stages(n_stages)
    mats = [sparsity_figures.stage_matrices(build_structure(models[:s]), s) for s in sp_stages]
    sp_label = f"{data.name}: stage N = first N of {types_from} ({F.types_text(types[: sp_stages[-1]])})"
    save(sparsity_figures.sparsity_figure(mats, sp_label), "sparsity.png")

    # assembly timeline
    if data.grows:
        save(F.stage_timeline_figure(data), "stage_timeline.png")
    else:
        skip(["stage_timeline.png"], f"{data.name} is not an assembly run (every substructure attached at t = 0)")

    print(f"{len(written)} figure(s) in {out}" + (f", {len(skipped)} skipped" if skipped else ""))
    return 0


def _comparable(a, b):
    """None if a and b can be differenced step by step, else the reason they cannot."""
    if a.n_substructures != b.n_substructures:
        return f"{a.source} has {a.n_substructures} substructures, {b.source} {b.n_substructures}"
    if abs(a.h - b.h) > 1e-12 * max(a.h, b.h):
        return f"different time steps ({a.h:g} s and {b.h:g} s)"
    if a.method and b.method and a.method == b.method:
        return f"both results use --method {a.method} (give the other method with --compare)"
    if min(a.t.size, b.t.size) < 2:
        return "fewer than two common steps"
    return None
