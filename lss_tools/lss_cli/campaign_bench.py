"""The campaign benchmark: ``n`` c10-sized cases run serially in this process and on the default local cluster.

Both runs execute the same cases (a grid of the last substructure's kp on c10, plus the base plan)
into separate directories, the serial one in two halves, before and after the cluster's.
Reported: each run's wall time (cluster start excluded, the workers
warmed up first: imports, the database opened, truss_bay13 loaded), the throughput ratio
serial / cluster, and the overhead per case: ``(workers x cluster wall - sum of the cases' own wall
times on the workers) / cases``, the worker time not spent inside a case (scheduling, transfer,
writing results, idle workers at the end). Where the rest goes: each case's CPU time on its
thread against its wall time (the difference is time it waited for a core), this process's CPU
time during the cluster run (the scheduler, the client, writing the results: it shares the cores
with the workers) and the load average before and after. ``lss campaign bench`` prints it.
"""

from __future__ import annotations

import io
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

#: Cases of the benchmark (the base plan and a kp grid of cases - 1 values).
CASES = 64


def _spec_text(cases: int, plan_file: Path) -> str:
    return (
        "campaign:\n  name: bench_c10\n  plan: " + str(plan_file) + "\n  variations:\n"
        "    - path: controller.gains.last.kp\n"
        f"      grid: {{start: 50.0, stop: 150.0, num: {cases - 1}}}\n"
    )


def _base_plan(t_end: float | None, directory: Path) -> Path:
    """c10's plan file, with ``t_end`` replaced if given."""
    from lss_core.config_paths import plans_dir
    from lss_core.yaml_io import read_yaml

    path = plans_dir() / "c10.yaml"
    if t_end is None:
        return path
    import yaml

    data = read_yaml(path)
    data["plan"]["t_end"] = float(t_end)
    out = directory / "c10.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


def _warm(database: str) -> int:
    """Run on each worker before timing: imports, the database opened and the truss model loaded."""
    import lss_core.offline  # noqa: F401 - the import is the point
    from lss_core.campaign import runner

    return runner._database(database).load_model("truss_bay13").n_dof


def _serial_part(prepared, stream) -> float:
    """Run ``prepared``'s tasks in this process; wall s."""
    from lss_cli.campaign_engine import Progress, run_serially

    t0 = time.perf_counter()
    run_serially(prepared, Progress(prepared.campaign.name, len(prepared.cases), stream=stream))
    return time.perf_counter() - t0


def campaign_benchmark(
    cases: int = CASES, workers: int | None = None, t_end: float | None = None, database=None
) -> dict:
    """Measure the serial and the local-cluster throughput of ``cases`` c10 cases; returns the numbers.

    Keys: cases, workers, t_end (s), serial_s, cluster_s, cluster_start_s (wall s), ratio,
    overhead_ms (per case), serial_case_ms and cluster_case_ms (mean wall of one case),
    serial_cpu_ms and cluster_cpu_ms (mean CPU time of one case on its thread), main_cpu_s (this
    process's CPU s during the cluster run), load (1-minute load average before the first serial
    half, before and after the cluster run, after the second serial half), failed.

    The serial run is made in two halves, one before the cluster run and one after it, so that a
    drift of the machine's load over the benchmark (it is shared) weighs on both sides alike.
    """
    from lss_cli.campaign_engine import Progress, dask_client, run_on_dask
    from lss_core.campaign.prepare import prepare_campaign
    from lss_core.campaign.spec import parse_campaign
    from lss_core.database import open_database
    from lss_core.yaml_io import parse_yaml_text

    workers = workers or os.cpu_count() or 1
    with tempfile.TemporaryDirectory(prefix="lss-campaign-bench-") as tmp:
        tmp = Path(tmp)
        spec_file = tmp / "bench_c10.yaml"
        spec_file.write_text(_spec_text(cases, _base_plan(t_end, tmp)))
        campaign = parse_campaign(parse_yaml_text(spec_file.read_text(), str(spec_file)), str(spec_file))
        db = open_database(database)
        quiet = io.StringIO()

        serial = prepare_campaign(campaign, tmp / "serial", db)
        half = len(serial.tasks) // 2
        load = [os.getloadavg()[0]]
        serial_s = _serial_part(replace(serial, tasks=serial.tasks[:half]), quiet)

        t0 = time.perf_counter()
        with dask_client(workers, None, None) as client:
            # On each worker's task thread (client.run would use its event-loop thread, whose
            # database connection the tasks could not use).
            names = list(client.scheduler_info()["workers"])
            client.gather([client.submit(_warm, str(db.path), workers=[w], pure=False) for w in names])
            start_s = time.perf_counter() - t0
            cluster = prepare_campaign(campaign, tmp / "cluster", db)
            load.append(os.getloadavg()[0])
            t0, c0 = time.perf_counter(), time.process_time()
            run_on_dask(cluster, client, Progress(campaign.name, len(cluster.cases), stream=quiet))
            cluster_s = time.perf_counter() - t0
            main_cpu_s = time.process_time() - c0
            load.append(os.getloadavg()[0])
        cluster_rows = cluster.directory.rows()
        load.append(os.getloadavg()[0])
        serial_s += _serial_part(replace(serial, tasks=serial.tasks[half:]), quiet)
        serial_rows = serial.directory.rows()
        db.close()
    busy = sum(r["wall_s"] or 0.0 for r in cluster_rows)
    n = len(cluster_rows)
    plan_t_end = float(cluster_rows[0]["t_end_s"]) if cluster_rows and cluster_rows[0].get("t_end_s") else t_end
    return {
        "cases": n,
        "workers": workers,
        "t_end": plan_t_end,
        "serial_s": serial_s,
        "cluster_s": cluster_s,
        "cluster_start_s": start_s,
        "ratio": serial_s / cluster_s,
        "overhead_ms": 1e3 * (workers * cluster_s - busy) / n,
        "serial_case_ms": 1e3 * sum(r["wall_s"] for r in serial_rows) / len(serial_rows),
        "cluster_case_ms": 1e3 * busy / n,
        "serial_cpu_ms": 1e3 * sum(r.get("cpu_s") or 0.0 for r in serial_rows) / len(serial_rows),
        "cluster_cpu_ms": 1e3 * sum(r.get("cpu_s") or 0.0 for r in cluster_rows) / n,
        "main_cpu_s": main_cpu_s,
        "load": load,
        "failed": sum(r["status"] != "ok" for r in serial_rows + cluster_rows),
    }


def benchmark_text(r: dict) -> str:
    """The benchmark's numbers as ``lss campaign bench`` prints them."""
    return "\n".join(
        [
            f"campaign benchmark: {r['cases']} c10 cases (t_end {r['t_end']:g} s), {r['workers']} local workers, "
            f"{os.cpu_count()} cores",
            f"  serial   {r['serial_s']:7.2f} s  ({r['serial_case_ms']:.0f} ms per case, CPU {r['serial_cpu_ms']:.0f} ms)",
            f"  cluster  {r['cluster_s']:7.2f} s  ({r['cluster_case_ms']:.0f} ms per case on its worker, CPU "
            f"{r['cluster_cpu_ms']:.0f} ms; start and warm-up {r['cluster_start_s']:.1f} s, not counted)",
            f"  throughput ratio {r['ratio']:.2f}x, overhead {r['overhead_ms']:.1f} ms per case"
            + (f", {r['failed']} failed cases" if r["failed"] else ""),
            f"  this process's CPU during the cluster run {r['main_cpu_s']:.2f} s; load average "
            + ", ".join(f"{x:.2f}" for x in r["load"])
            + " (before the first serial half, before and after the cluster, after the second half)",
        ]
    )
