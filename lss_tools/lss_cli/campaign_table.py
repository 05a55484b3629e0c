"""A campaign's results table, ``DIR/results.parquet``: one row per finished case, rebuilt from the case files.

Columns, in order: ``id``, ``index``, ``base`` (the base plan), ``sample``, ``seed``, ``status``
(``ok``/``failed``), ``error``, ``wall_s`` (wall s of the case on its worker), ``cpu_s`` (CPU s of the thread
that ran it), ``worker`` (host:pid); per varied path (``stages[*]`` per instance) ``param:<path>`` (the value read back
from the case's plan and models) and ``requested:<path>`` (the value set; null for the base
case); then the metrics of :mod:`lss_core.campaign.metrics` and ``settling_s`` (a list, one per
stage). A value that is not a number, a string or a boolean (a list of swaps) is JSON text.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

from lss_core.campaign.metrics import METRICS
from lss_core.campaign.store import CampaignDirectory

TABLE = "results.parquet"
LEADING = ("id", "index", "base", "sample", "seed", "status", "error", "wall_s", "cpu_s", "worker")


def _kind(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, (int, float)):
        return "number"
    if isinstance(value, str):
        return "string"
    return "json"


def _column(values: list):
    """A pyarrow array of one column: numbers as float64 (int64 if all are ints), else strings or JSON text."""
    import pyarrow as pa

    kinds = {_kind(v) for v in values} - {"null"}
    if kinds == {"number"}:
        if all(isinstance(v, int) for v in values if v is not None):
            return pa.array(values, pa.int64())
        return pa.array([None if v is None else float(v) for v in values], pa.float64())
    if kinds == {"bool"}:
        return pa.array(values, pa.bool_())
    if kinds <= {"string"}:
        return pa.array(values, pa.string())
    return pa.array([None if v is None else json.dumps(v, sort_keys=True) for v in values], pa.string())


def _metric(row: dict, name: str):
    value = row.get(name)
    return math.nan if value is None and row.get("status") == "ok" and name != "unsettled_stages" else value


def build_table(rows: list[dict], record: dict):
    """The pyarrow Table of ``rows`` (:meth:`CampaignDirectory.rows`) for campaign ``record``."""
    import pyarrow as pa

    paths = [p for v in record["variations"] for p in v["instances"]]
    columns: dict = {}
    for name in LEADING:
        columns[name] = _column([r.get(name) for r in rows])
    columns["base"] = pa.array([bool(r.get("base")) for r in rows], pa.bool_())
    columns["error"] = pa.array([r.get("error") or "" for r in rows], pa.string())
    for p in paths:
        columns[f"param:{p}"] = _column([(r.get("applied") or {}).get(p) for r in rows])
    for p in paths:
        columns[f"requested:{p}"] = _column([(r.get("requested") or {}).get(p) for r in rows])
    for name in METRICS:
        values = [_metric(r, name) for r in rows]
        if name in ("unsettled_stages", "saturated_commands", "substituted_commands", "stages_assembled"):
            columns[name] = pa.array(values, pa.int64())
        else:
            columns[name] = pa.array([None if v is None else float(v) for v in values], pa.float64())
    settling = [
        None if r.get("settling_s") is None else [math.nan if x is None else x for x in r["settling_s"]] for r in rows
    ]
    columns["settling_s"] = pa.array(settling, pa.list_(pa.float64()))
    return pa.table(columns)


def write_table(root) -> Path:
    """Rebuild ``root/results.parquet`` from the case files (atomically); returns its path."""
    import pyarrow.parquet as pq

    directory = CampaignDirectory(root)
    table = build_table(directory.rows(), directory.campaign_record())
    path = Path(root) / TABLE
    fd, tmp = tempfile.mkstemp(prefix=f".{TABLE}.", suffix=".tmp", dir=root)
    os.close(fd)
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def read_table(root):
    """``root/results.parquet`` as rows (dicts), rebuilt first when a case finished after it was written."""
    import pyarrow.parquet as pq

    root = Path(root)
    path = root / TABLE
    directory = CampaignDirectory(root)
    record = directory.campaign_record()
    results = [directory.result_file(c) for c in record["cases"] if directory.result_file(c).is_file()]
    newest = max((p.stat().st_mtime for p in results), default=0.0)
    if not path.is_file() or path.stat().st_mtime < newest:
        write_table(root)
    return pq.read_table(path).to_pylist(), record
