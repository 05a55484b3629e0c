"""Running one case: the function a campaign's workers call (no Dask here: any executor can call it).

:func:`run_case` takes a plain task mapping (:func:`case_task`: the case's
resolved plan, its derived type definitions, the paths to read back, the
database path, the method) and returns its result row; it never raises for a
failing case: an exception is the row's ``status: failed`` and ``error``.
Models come from the database the task names, opened once per process, and
derived types are built from their definitions; within one case a type name
always gives the same model object, as ``lss simulate`` does, so that the
integrator groups the same substructures and the case's arrays equal
``lss simulate --plan DIR/cases/<id>/plan.yaml`` bit for bit.
"""

from __future__ import annotations

import os
import socket
import threading
import time
import traceback

from lss_core.campaign.cases import Case
from lss_core.campaign.metrics import case_metrics, mechanical_energy
from lss_core.campaign.paths import parse_path
from lss_core.campaign.readback import applied_value, mismatches, run_options

#: Open databases of this process, by (thread, path): an SQLite connection serves the thread that made it,
#: and an executor may run tasks on several threads.
_DATABASES: dict = {}


class AppliedValueMismatch(RuntimeError):
    """A requested value is not the one the case's plan or models hold."""


def case_task(case: Case, paths: list[str], method: str, database, settle_threshold: float, keep: bool) -> dict:
    """The task of ``case``: everything :func:`run_case` needs, picklable and small.

    ``paths`` are every variation path of the campaign (``stages[*]`` expanded per instance):
    each is read back and recorded, requested or not (the base case requests none).
    """
    return {
        "id": case.id,
        "index": case.index,
        "plan": case.plan,
        "types": case.types,
        "requested": case.requested,
        "paths": list(paths),
        "error": case.error,
        "run": dict(case.run),
        "method": method,
        "database": None if database is None else str(database),
        "settle_threshold": float(settle_threshold),
        "keep_histories": bool(keep),
    }


def _database(path):
    from lss_core.database import open_database

    key = (threading.get_ident(), "" if path is None else str(path))
    db = _DATABASES.get(key)
    if db is None:
        db = open_database(path, create=True, readonly=True)
        _DATABASES[key] = db
    return db


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def run_case(task: dict) -> dict:
    """Run one case; returns ``{"row": {...}, "result": SimulationResult or None}``.

    The row: id, status (``ok``/``failed``), error, wall_s (this call, wall s), cpu_s (the CPU
    time of the thread that ran it, s: wall_s - cpu_s is time spent waiting for a core), worker
    (host:pid), applied (path -> value read back), the metrics of
    :func:`~lss_core.campaign.metrics.case_metrics`. ``result`` only with ``keep_histories``.
    """
    from lss_core.campaign.types import build_definitions
    from lss_core.offline import simulate_plan
    from lss_core.plan import parse_plan

    t0, c0 = time.perf_counter(), time.thread_time()
    row = {"id": task["id"], "status": "ok", "error": "", "worker": _worker_name(), "applied": {}}
    result = None
    try:
        if task["error"]:
            raise ValueError(task["error"])
        source = f"case {task['id']}"
        plan = parse_plan(task["plan"], source)
        db = _database(task["database"])
        definitions = build_definitions(task["types"], source)
        cache: dict = {}

        def models(name):
            if name not in cache:
                cache[name] = definitions[name].model if name in definitions else db.load_model(name)
            return cache[name]

        for stage in plan.stages:
            models(stage.type_name)  # an unknown or corrupt type fails here, before the run
        specs = {name: d.spec for name, d in definitions.items()}
        run = run_options(task.get("run"))
        applied = {p: applied_value(plan, parse_path(p), models, specs, run) for p in task["paths"]}
        row["applied"] = applied
        bad = mismatches(task["requested"], applied)
        if bad:
            raise AppliedValueMismatch("requested values not applied: " + "; ".join(bad))
        energy: list = []
        result = simulate_plan(
            plan,
            models,
            task["method"],
            timeout_policy=run["timeout_policy"],
            at_end=lambda sim: energy.append(mechanical_energy(sim)),
        )
        row.update(case_metrics(plan, result, task["settle_threshold"], energy[0]))
    except Exception as exc:  # a failing case is a row, never a stopped campaign
        row["status"] = "failed"
        row["error"] = f"{type(exc).__name__}: {exc}"
        row["traceback"] = traceback.format_exc(limit=8)
        result = None
    row["wall_s"] = time.perf_counter() - t0
    row["cpu_s"] = time.thread_time() - c0
    return {"row": row, "result": result if task["keep_histories"] else None}
