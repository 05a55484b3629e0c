"""``lss bench``: where the whole system stands, measured side by side in one run.

Rows (the default h = 0.01 s and ρ∞ = 0.9, one BLAS thread, truss_bay13 chains):

* ``per_step``: wall time of one generalized-α step of MDMA (block, banded),
  TDMA (merged model, SuperLU) and OpenSeesPy (the same merged truss, its
  GeneralizedAlpha with the same ρ∞, factored once) at N = 6 and 18;
* ``mdma_scaling``: MDMA per step, build + factor time and the peak RSS of a
  fresh process at N = 18, 100, 300, 1000;
* ``append``: the cost of attaching stage N (database fetch reported apart;
  block, constraint rows, state, factor extension, consistent
  re-initialisation) against a TDMA rebuild of stage N;
* ``distributed``: ``lss run`` of an N = 6, 18, 100 closed loop in every
  deployment (process, hosts:2, composed), without and with a bag: the
  plant's steps/s after start-up, the start-up time to step 0, and the
  messages the bag lacks (``--distributed-only`` runs these rows alone).
  At N = 18 every run is made three times in interleaved rounds, and the
  targets take the median over them: the rate moves from one run to the
  next, so one run says little;
* ``distributed_km`` (only with ``--km`` or ``--km-only``): ``lss run`` of the
  built-in plans km300 and km1000 (N truss_bay13 at t = 0, W on the newest
  tip, controllers on, 1 s) in hosts:2 and composed, without and with the
  default bag; a run over its time limit is stopped and its row says so
  (up to about an hour when every run times out, so not in the default bench);
* ``simulate_loop``: ``lss simulate``'s loop per step against the integrator's
  steps alone (v18 open loop, c10 and km1000 closed loops): what the loop
  around the physics costs;
* ``campaign``: ``lss campaign bench`` (64 c10 cases serially and on the
  default local cluster): the throughput ratio beside the serial time;
* ``linear``: ``lss stability --plan c10`` and ``lss linearize --plan
  spine1000 --stage 1000 --modes 50``, wall time and peak memory of each
  process;
* ``figures``: ``lss simulate --plan km1000`` and ``lss plot`` of its 1000
  substructures, the same way (``--no-workflows`` skips these four).

The rows are made by :mod:`lss_cli.bench_core` (with :mod:`lss_cli.bench_opensees`),
:mod:`lss_cli.bench_distributed` and :mod:`lss_cli.bench_workflows`, the targets, table
and plot by :mod:`lss_cli.bench_report`.
Core times are the best of several repeats (the machine is shared: the
minimum is the least disturbed sample); ratios come from the same run.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path

from lss_cli.bench_core import RHO_INF, H, append_rows, mdma_scaling_rows, per_step_rows
from lss_cli.bench_distributed import KM_DEPLOYS, KM_PLANS, KM_TIMEOUT_S, distributed_rows, km_rows
from lss_cli.bench_opensees import opensees_available
from lss_cli.bench_report import check_targets, table_text, write_plot
from lss_cli.bench_workflows import (
    LOOP_PLANS_QUICK,
    campaign_rows,
    figure_rows,
    law_batch_rows,
    linear_rows,
    simulate_loop_rows,
)
from lss_cli.common import database_parent


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "bench",
        help="benchmark: step cost of MDMA, TDMA and OpenSeesPy, scaling to N = 1000, appends, distributed run",
        description="Measure the cost per step against N, the cost of an append, and the distributed lockstep rate, "
        "side by side in one run; print a table, optionally write JSON and a log-log plot.",
        parents=[database_parent()],
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="small sizes and few repeats (N <= 100, no distributed run): a smoke test of the benchmark",
    )
    p.add_argument("--json", metavar="FILE", help="write every figure as JSON")
    p.add_argument("--plot", metavar="FILE.png", help="write cost against N (log-log) as a PNG")
    p.add_argument("--repeats", type=int, default=None, help="repeats per timing (default 5, --quick 2)")
    p.add_argument("--no-distributed", action="store_true", help="skip the lss run rows")
    p.add_argument(
        "--no-workflows",
        action="store_true",
        help="skip the simulate-loop, campaign, control-design and figure rows",
    )
    p.add_argument(
        "--distributed-only",
        action="store_true",
        help="only the lss run rows: N = 6, 18, 100 in every deployment, without and with a bag",
    )
    sizes = ", ".join(f"{n} ({KM_PLANS[n]}, {KM_TIMEOUT_S[n]:.0f} s)" for n in KM_PLANS)
    p.add_argument(
        "--km",
        action="store_true",
        help=f"also the kilometre rows: lss run of the built-in plans {', '.join(KM_PLANS.values())} in "
        f"{', '.join(KM_DEPLOYS)}, without and with the default bag; each run has a wall-time limit "
        f"(N = {sizes}) and one over it is stopped and reported as such",
    )
    p.add_argument("--km-only", action="store_true", help="only the kilometre rows (see --km)")
    p.add_argument(
        "--km-sizes",
        default=",".join(map(str, KM_PLANS)),
        metavar="N[,N]",
        help=f"sizes of the kilometre rows, of {', '.join(map(str, KM_PLANS))} (default all)",
    )
    p.set_defaults(func=run)


def km_sizes(text: str) -> tuple[int, ...]:
    """``--km-sizes 300,1000`` -> (300, 1000); InputError naming the option for another size."""
    from lss_core.errors import InputError

    sizes = []
    for item in text.split(","):
        try:
            n = int(item)
        except ValueError:
            n = None
        if n not in KM_PLANS:
            raise InputError("--km-sizes", "km_sizes", item, f"must be one of {', '.join(map(str, KM_PLANS))}")
        sizes.append(n)
    return tuple(sizes)


def run(args) -> int:
    from lss_core.errors import InputError

    quick = args.quick
    repeats = args.repeats or (2 if quick else 5)
    if repeats < 1:
        raise InputError("--repeats", "repeats", repeats, "must be at least 1")
    sizes = km_sizes(args.km_sizes)
    if args.km_only:
        args.distributed_only = True
    db = None
    try:
        from lss_cli.common import open_db

        db = open_db(args)
    except Exception as exc:  # the fetch row reports it; the rest needs no database
        print(f"note: database not available ({exc}); fetch not measured", file=sys.stderr)
    note = opensees_available()
    res: dict = {
        "quick": quick,
        "h": H,
        "rho_inf": RHO_INF,
        "repeats": repeats,
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, BLAS threads {os.environ.get('OPENBLAS_NUM_THREADS')}",
        "python": platform.python_version(),
    }
    t0 = time.perf_counter()
    if not args.distributed_only:
        res["per_step"] = per_step_rows((6, 18), 200 if quick else 1000, repeats, note)
        res["mdma_scaling"] = mdma_scaling_rows((18, 100) if quick else (18, 100, 300, 1000), repeats)
        res["append"] = append_rows((2, 10, 18, 100) if quick else (2, 10, 18, 100, 1000), repeats, db, 1000)
        res["law_batch"] = law_batch_rows(repeats, (100, 500) if quick else (500, 1000))
    res["simulate_loop"], res["campaign"], res["linear"], res["figures"] = [], [], [], []
    if not (args.distributed_only or args.no_workflows):
        if db is not None:
            if quick:
                res["simulate_loop"] = simulate_loop_rows(db, repeats, 5.0, LOOP_PLANS_QUICK)
            else:
                res["simulate_loop"] = simulate_loop_rows(db, repeats)
        res["campaign"] = campaign_rows(quick, args.database)
        res["linear"] = linear_rows(quick, args.database)
        res["figures"] = figure_rows(quick, args.database)
    if args.distributed_only:
        res["per_step"], res["mdma_scaling"], res["append"], res["law_batch"] = [], [], [], []
        res["distributed"] = [] if args.km_only else distributed_rows(database=args.database)
        if args.km_only:
            res["distributed_note"] = "--km-only"
    elif quick or args.no_distributed:
        res["distributed"] = []
        res["distributed_note"] = "--quick" if quick else "--no-distributed"
    else:
        res["distributed"] = distributed_rows(database=args.database)
    res["distributed_km"] = km_rows(sizes, database=args.database) if (args.km or args.km_only) else []
    res["targets"] = check_targets(res)
    res["wall_s"] = time.perf_counter() - t0
    print(table_text(res))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    if args.plot:
        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        write_plot(res, args.plot)
    return 0
