"""``lss bench``'s core rows: the cost of one step against N, MDMA against TDMA and OpenSeesPy, and of an append.

Rows (h = :data:`H`, ρ∞ = :data:`RHO_INF`, one BLAS thread, truss_bay13 chains):

* :func:`per_step_rows`: wall ms of one generalized-α step of MDMA (block,
  banded), TDMA (merged model, SuperLU) and OpenSeesPy
  (:mod:`lss_cli.bench_opensees`) at N = 6 and 18;
* :func:`mdma_scaling_rows`: MDMA per step, build + factor time and the peak
  RSS of a fresh process at N = 18, 100, 300, 1000;
* :func:`append_rows`: the cost of attaching stage N (block, constraint rows,
  state, factor extension, consistent re-initialisation; the database fetch
  apart) against a TDMA rebuild of stage N.

Times are the best of several repeats (the machine is shared: the minimum is
the least disturbed sample).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from lss_core import defaults

#: The benchmark's step (s) and spectral radius, in every row: the defaults of every run.
H = defaults.H
RHO_INF = defaults.RHO_INF


def _model():
    from lss_core.dynamics.truss import build_truss_model, truss_bay13_spec

    return build_truss_model("truss_bay13", truss_bay13_spec())


def _forces(n: int):
    import numpy as np

    f = np.zeros((n, 2))
    f[:, 1] = 0.05  # the V18 tip load
    f[:, 0] = -0.01
    return f


def _best_step_ms(integ, forces, steps: int, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            integ.step(forces)
        best = min(best, (time.perf_counter() - t0) / steps)
    return 1e3 * best


def per_step_rows(sizes, steps: int, repeats: int, opensees_note: str | None) -> list[dict]:
    from lss_cli.bench_opensees import OpenSeesTruss, opensees_agreement
    from lss_core.dynamics.assembly import build_structure
    from lss_core.dynamics.mdma_integrator import MDMAIntegrator
    from lss_core.dynamics.tdma import TDMAIntegrator

    model = _model()
    rows = []
    for n in sizes:
        f = _forces(n)
        integs = {
            "mdma": MDMAIntegrator(build_structure([model] * n), H, RHO_INF),
            "tdma": TDMAIntegrator([model] * n, H, RHO_INF),
        }
        for integ in integs.values():
            integ.initialize(f)
        if opensees_note is None:
            integs["opensees"] = OpenSeesTruss([model] * n, f, H, RHO_INF)
        best = {k: float("inf") for k in integs}
        for _ in range(repeats):  # interleaved, so each method sees the same load of the machine
            for name, integ in integs.items():
                if name == "opensees":
                    t0 = time.perf_counter()
                    integ.step(steps=steps)
                    best[name] = min(best[name], 1e3 * (time.perf_counter() - t0) / steps)
                else:
                    best[name] = min(best[name], _best_step_ms(integ, f, steps, 1))
        row = {"n": n, "mdma_ms": best["mdma"], "tdma_ms": best["tdma"]}
        row["tdma_over_mdma"] = best["tdma"] / best["mdma"]
        if opensees_note is None:
            row["opensees_ms"] = best["opensees"]
            row["opensees_over_mdma"] = best["opensees"] / best["mdma"]
            row["opensees_vs_mdma_rel_diff"] = opensees_agreement(n, H, RHO_INF)
        else:
            row["opensees_ms"] = None
            row["opensees_note"] = opensees_note
        rows.append(row)
    return rows


def _peak_rss_bytes() -> int:
    """This process's peak resident set size, bytes.

    VmHWM of /proc/self/status: getrusage's ru_maxrss survives execve on
    Linux, so a child started by a big parent would report the parent's peak.
    """
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # KiB on Linux


def _worker_mdma(n: int, steps: int, repeats: int) -> dict:
    """In a fresh process: build, factor and step MDMA at N; its peak RSS."""
    import numpy as np

    from lss_core.dynamics.assembly import build_structure
    from lss_core.dynamics.mdma_integrator import MDMAIntegrator

    model = _model()
    t0 = time.perf_counter()
    integ = MDMAIntegrator(build_structure([model] * n), H, RHO_INF)
    build = time.perf_counter() - t0
    f = _forces(n)
    integ.initialize(f)
    ms = _best_step_ms(integ, f, steps, repeats)
    rq, _ = integ.constraint_residuals()
    peak = float(np.abs(integ.q).max())
    rss = _peak_rss_bytes()
    return {
        "n": n,
        "dof": integ.structure.n_dof,
        "multipliers": integ.structure.n_multipliers,
        "length_m": sum(b.model.length for b in integ.structure.blocks),
        "step_ms": ms,
        "build_and_factor_s": build,
        "peak_rss_mib": rss / 2**20,
        "constraint_residual_rel": rq / peak if peak else None,
    }


def mdma_scaling_rows(sizes, repeats: int) -> list[dict]:
    rows = []
    for n in sizes:
        steps = max(10, min(1000, 20000 // n))
        code = (
            "import json, sys; from lss_cli.bench_core import _worker_mdma; "
            f"print(json.dumps(_worker_mdma({n}, {steps}, {repeats})))"
        )
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900)
        if out.returncode != 0:
            rows.append({"n": n, "error": (out.stderr.strip().splitlines() or ["failed"])[-1]})
        else:
            rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    return rows


def append_rows(sizes, repeats: int, db, tdma_max: int) -> list[dict]:
    """Attach stage N to a structure of N - 1 (built by appends), MDMA against a TDMA rebuild."""
    from lss_core.dynamics.assembly import MDMAStructure
    from lss_core.dynamics.mdma_integrator import MDMAIntegrator
    from lss_core.dynamics.tdma import TDMAIntegrator

    model = _model()
    fetch_ms = None
    if db is not None:
        fetch = []
        for _ in range(max(repeats, 3)):
            t0 = time.perf_counter()
            db.load_model("truss_bay13")
            fetch.append(time.perf_counter() - t0)
        fetch_ms = 1e3 * min(fetch)
    rows = []
    for n in sizes:
        best: dict[str, float] = {}
        for _ in range(repeats):
            st = MDMAStructure()
            st.append(model)
            integ = MDMAIntegrator(st, H, RHO_INF)
            for _ in range(n - 2):
                integ.append(model)
            integ.initialize(_forces(n - 1))
            for _ in range(3):
                integ.step(_forces(n - 1))
            parts: dict[str, float] = {}
            integ.append(model, timings=parts)
            t0 = time.perf_counter()
            integ.initialize(_forces(n))
            parts["reinitialization"] = time.perf_counter() - t0
            for k, v in parts.items():
                best[k] = min(best.get(k, float("inf")), v)
        best["total"] = sum(best.values())  # the sum of each part's least disturbed sample
        row = {"n": n, "fetch_ms": fetch_ms}
        row.update({f"mdma_{k}_ms": 1e3 * v for k, v in best.items()})
        if n <= tdma_max:
            tdma = TDMAIntegrator([model] * (n - 1), H, RHO_INF)
            tdma.initialize(_forces(n - 1))
            tdma.step(_forces(n - 1))
            t0 = time.perf_counter()
            tdma.append(model)
            tdma.initialize(_forces(n))
            row["tdma_rebuild_ms"] = 1e3 * (time.perf_counter() - t0)
            row["tdma_over_mdma"] = row["tdma_rebuild_ms"] / row["mdma_total_ms"]
        else:
            row["tdma_rebuild_ms"] = None
        rows.append(row)
    return rows
