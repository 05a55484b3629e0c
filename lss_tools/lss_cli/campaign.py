"""``lss campaign``: gain sweeps and Monte Carlo dispersions of a plan, on this machine or a Dask cluster.

``lss campaign run SPEC --out DIR`` generates the cases of a campaign spec
(docs/campaigns.md), writes each one's resolved plan into ``DIR/cases/<id>/``
and runs the missing ones on Dask (lss_cli.campaign_engine); ``lss campaign
report DIR`` prints the best cases and a summary and draws the figures
(lss_cli.campaign_report).
"""

from __future__ import annotations

import sys
import time

from lss_cli.common import add_database_option, default_out, out_parent

DEFAULT_OUT = "runs/CAMPAIGN-YYYYmmdd-HHMMSS"


def register(subparsers) -> None:
    from lss_core.campaign.spec import builtin_campaign_names

    parser = subparsers.add_parser(
        "campaign",
        help="campaigns: gain sweeps and Monte Carlo dispersions of a plan (run, report)",
        description="Many runs of one base plan: a grid of values (full factorial) or draws of distributions "
        "at paths into the plan (docs/campaigns.md), run on a local Dask cluster or an existing one.",
    )
    sub = parser.add_subparsers(dest="campaign_command", metavar="CAMPAIGN_COMMAND")
    sub.required = True

    names = ", ".join(builtin_campaign_names())
    p = sub.add_parser(
        "run",
        help="run the missing cases of a campaign",
        description="Generate the campaign's cases, write each resolved plan to DIR/cases/<id>/plan.yaml and run "
        "the cases that have no result yet (identity: the plan's hash), one Dask task each; results go to "
        "DIR/cases/<id>/result.json as they finish and the table to DIR/results.parquet.",
        parents=[out_parent("campaign directory", DEFAULT_OUT, metavar="DIR", more="a directory run again resumes")],
    )
    p.add_argument("spec", metavar="SPEC", help=f"a campaign YAML file or a built-in campaign ({names})")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="worker processes of the local cluster (default: one per core; one thread and one BLAS thread each)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="run on an existing Dask cluster (tcp://HOST:8786) instead of a local one",
    )
    p.add_argument("--serial", action="store_true", help="run the cases one after the other in this process (no Dask)")
    p.add_argument(
        "--dashboard",
        metavar="HOST:PORT",
        default="127.0.0.1:8787",
        help="the local cluster's dashboard address (default %(default)s; 'none': no dashboard)",
    )
    p.add_argument(
        "--keep-histories",
        action="store_true",
        help="also write each case's arrays to DIR/cases/<id>/result.npz (as lss simulate writes them)",
    )
    p.add_argument("--retry-failed", action="store_true", help="run the cases recorded as failed again too")
    p.add_argument(
        "--worker-database",
        action="store_true",
        help="with --scheduler: each worker reads its own default database instead of this one's path",
    )
    add_database_option(p)
    p.set_defaults(func=cmd_run)

    from lss_cli.campaign_report import register_report

    register_report(sub)

    from lss_cli.campaign_bench import CASES

    p = sub.add_parser(
        "bench",
        help="campaign throughput: c10 cases serially and on the local cluster",
        description="Run the same c10 cases serially in this process and on the default local cluster; print both "
        "wall times, the throughput ratio and the overhead per case (lss_cli.campaign_bench).",
    )
    p.add_argument("--cases", type=int, default=CASES, metavar="N", help="cases (default %(default)s)")
    p.add_argument("--workers", type=int, default=None, metavar="N", help="local workers (default: one per core)")
    p.add_argument("--t-end", type=float, default=None, metavar="S", help="simulated time per case (default c10's)")
    add_database_option(p)
    p.set_defaults(func=cmd_bench)


def cmd_bench(args) -> int:
    from lss_cli.campaign_bench import benchmark_text, campaign_benchmark
    from lss_core.errors import InputError

    if args.cases < 2:
        raise InputError("--cases", "cases", args.cases, "must be at least 2 (the base plan and one grid value)")
    if args.t_end is not None and not args.t_end > 0:
        raise InputError("--t-end", "t_end", args.t_end, "must be > 0")
    print(benchmark_text(campaign_benchmark(args.cases, args.workers, args.t_end, args.database)))
    return 0


def cmd_run(args) -> int:
    from lss_cli.campaign_engine import Progress, dashboard_text, dask_client, run_on_dask, run_serially
    from lss_cli.common import open_db
    from lss_core.campaign.prepare import prepare_campaign
    from lss_core.campaign.spec import load_campaign
    from lss_core.errors import InputError

    campaign = load_campaign(args.spec)
    if args.workers is not None and args.workers < 1:
        raise InputError("--workers", "workers", args.workers, "must be at least 1")
    if args.serial and (args.scheduler or args.workers is not None):
        raise InputError("--serial", "serial", True, "runs in this process: give no --scheduler or --workers")
    if args.scheduler and args.workers is not None:
        raise InputError("--workers", "workers", args.workers, "the cluster of --scheduler has its own workers")
    out = args.out if args.out is not None else default_out(campaign.name)
    db = open_db(args)
    t0 = time.perf_counter()
    prepared = prepare_campaign(
        campaign,
        out,
        db,
        keep_histories=args.keep_histories,
        retry_failed=args.retry_failed,
        task_database="" if args.worker_database else None,
    )
    n, todo = len(prepared.cases), len(prepared.tasks)
    print(
        f"campaign {campaign.name}: {n} cases ({n - todo} done before, {todo} to run) -> {prepared.directory.root}",
        flush=True,
    )
    progress = Progress(campaign.name, n, done=n - todo)
    interrupted = False
    try:
        if todo == 0:
            from lss_cli.campaign_table import write_table

            write_table(prepared.directory.root)
        elif args.serial:
            run_serially(prepared, progress)
        else:
            dashboard = None if args.dashboard in ("none", "") else args.dashboard
            with dask_client(args.workers, args.scheduler, dashboard) as client:
                print(dashboard_text(client, bool(args.scheduler or dashboard)), flush=True)
                run_on_dask(prepared, client, progress)
    except KeyboardInterrupt:
        interrupted = True
    wall = time.perf_counter() - t0
    failed = sum(1 for r in prepared.directory.rows() if r.get("status") != "ok")
    done = len(prepared.done)
    print(
        f"{done}/{n} cases done ({failed} failed) in {wall:.1f} s -> {prepared.directory.root / 'results.parquet'}",
        flush=True,
    )
    if prepared.database is not None:
        print(f"  derived types: {prepared.database} (lss simulate --database it to rerun a case)")
    if interrupted:
        print(
            f"lss campaign: interrupted: {n - done} cases left; run the same command again to run only those",
            file=sys.stderr,
        )
        return 130
    return 0
