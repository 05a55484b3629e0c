"""``lss bench``: where the whole system stands, measured side by side in one run.

Rows (h = 0.01 s, ρ∞ = 0.9, one BLAS thread, truss_bay13 chains):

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
  targets take the median over them: the rate moves by 20 % from one run to
  the next, so one run says little.

Core times are the best of several repeats (the machine is shared: the
minimum is the least disturbed sample); ratios come from the same run.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from lss_cli.common import add_database_option
from lss_cli.process_cpu import TreeSampler, stepping_cpu_per_step

#: Targets of issue 9 (ms, x, GiB), checked at the end of a run.
TARGET_STEP_MS_N18 = 0.1
TARGET_SPEEDUP_VS_OPENSEES_N18 = 30.0
TARGET_STEP_MS_N1000 = 10.0
TARGET_RSS_GIB_N1000 = 2.0
TARGET_APPEND_MS_N1000 = 5.0
TARGET_APPEND_FLATNESS = 2.0
TARGET_APPEND_VS_TDMA_N1000 = 100.0

H = 0.01
RHO_INF = 0.9


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "bench",
        help="benchmark: step cost of MDMA, TDMA and OpenSeesPy, scaling to N = 1000, appends, distributed run",
        description="Measure the cost per step against N, the cost of an append, and the distributed lockstep rate, "
        "side by side in one run; print a table, optionally write JSON and a log-log plot.",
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
        "--distributed-only",
        action="store_true",
        help="only the lss run rows: N = 6, 18, 100 in every deployment, without and with a bag",
    )
    add_database_option(p)
    p.set_defaults(func=run)


# -- models ------------------------------------------------------------------------------------------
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


# -- OpenSeesPy ------------------------------------------------------------------------------------
def opensees_available() -> str | None:
    """None when openseespy imports, else why not (one line)."""
    try:
        code = "import openseespy.opensees as o; print(o.version())"
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"not installed ({exc})"
    if out.returncode != 0:
        last = (out.stderr.strip().splitlines() or ["import failed"])[-1]
        return f"not installed ({last}); pip install -r requirements-bench.txt"
    return None


class OpenSeesTruss:
    """The merged-node truss of :func:`lss_core.dynamics.tdma.build_tdma` in OpenSeesPy.

    Same nodes, rods (interface rods twice, as in TDMA), consistent mass
    (``-cMass 1``), C = β K (``rayleigh`` with ``-doRayleigh 1``), root frame
    fixed, the same frame loads held constant. Generalized-α with OpenSees'
    convention alphaM = (2 - ρ∞)/(1 + ρ∞), alphaF = 1/(1 + ρ∞), the Linear
    algorithm factored once, BandSPD on an RCM numbering.
    """

    def __init__(self, models, forces, h: float = H, rho_inf: float = RHO_INF) -> None:
        import numpy as np
        import openseespy.opensees as ops

        from lss_core.dynamics.tdma import build_tdma

        self.ops = ops
        self.h = h
        tm = build_tdma(models)
        ops.wipe()
        ops.model("basic", "-ndm", 3, "-ndf", 3)
        for i, xyz in enumerate(tm.node_xyz):
            ops.node(i + 1, *map(float, xyz))
        for node in tm.node_map[0][list(models[0].frames["root"])]:
            ops.fix(int(node) + 1, 1, 1, 1)
        tag = 0
        mats = {}
        for model, local in zip(models, tm.node_map):
            p = model.parameters
            if p["youngs_modulus"] not in mats:
                mats[p["youngs_modulus"]] = len(mats) + 1
                ops.uniaxialMaterial("Elastic", mats[p["youngs_modulus"]], p["youngs_modulus"])
            rho_l = p["density"] * p["area"]  # mass per unit length, kg/m
            for a, b in local[np.asarray(model.rods)]:
                tag += 1
                ops.element(
                    "Truss",
                    tag,
                    int(a) + 1,
                    int(b) + 1,
                    p["area"],
                    mats[p["youngs_modulus"]],
                    "-rho",
                    rho_l,
                    "-cMass",
                    1,
                    "-doRayleigh",
                    1,
                )
        ops.rayleigh(0.0, models[0].parameters["damping_beta"], 0.0, 0.0)
        ops.timeSeries("Constant", 1)
        ops.pattern("Plain", 1, 1)
        for s, (model, local) in enumerate(zip(models, tm.node_map)):
            for col, frame in enumerate(("actuator", "tip")):
                nodes = local[list(model.frames[frame])]
                for node in nodes:
                    ops.load(int(node) + 1, 0.0, 0.0, float(forces[s, col]) / len(nodes))
        self.tip_nodes = [local[list(m.frames["tip"])] + 1 for m, local in zip(models, tm.node_map)]
        ops.constraints("Plain")
        ops.numberer("RCM")
        ops.system("BandSPD")
        ops.algorithm("Linear", "-factorOnce")
        ops.integrator("GeneralizedAlpha", (2.0 - rho_inf) / (1.0 + rho_inf), 1.0 / (1.0 + rho_inf))
        ops.analysis("Transient")

    def step(self, _forces=None, steps: int = 1) -> None:
        """``steps`` steps in one ``analyze`` call (no Python loop on the OpenSees side)."""
        if self.ops.analyze(steps, self.h) != 0:
            raise RuntimeError("OpenSees analyze failed")

    def tip_z(self):
        import numpy as np

        return np.array([np.mean([self.ops.nodeDisp(int(n), 3) for n in nodes]) for nodes in self.tip_nodes])


def opensees_agreement(n: int, steps: int = 100) -> float:
    """max |tip z (OpenSees) - tip z (MDMA)| / peak over ``steps`` steps, both from a = 0.

    OpenSees starts from zero acceleration; the MDMA run here does too (no
    consistent initialisation), so both integrate the same discrete scheme.
    """
    import numpy as np

    from lss_core.dynamics.assembly import build_structure
    from lss_core.dynamics.mdma_integrator import MDMAIntegrator

    model = _model()
    f = _forces(n)
    ost = OpenSeesTruss([model] * n, f)
    mdma = MDMAIntegrator(build_structure([model] * n), H, RHO_INF)
    tip = mdma.frame_z_dofs("tip")
    err = peak = 0.0
    for _ in range(steps):
        ost.step()
        mdma.step(f)
        z = mdma.q[tip].mean(axis=1)
        peak = max(peak, float(np.abs(z).max()))
        err = max(err, float(np.abs(ost.tip_z() - z).max()))
    return err / peak


# -- rows ------------------------------------------------------------------------------------------
def per_step_rows(sizes, steps: int, repeats: int, opensees_note: str | None) -> list[dict]:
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
            integs["opensees"] = OpenSeesTruss([model] * n, f)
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
            row["opensees_vs_mdma_rel_diff"] = opensees_agreement(n)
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
            "import json, sys; from lss_cli.bench import _worker_mdma; "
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


#: The distributed rows: sizes, deployments (process at N = 100 is 100 processes: refused by lss run).
DISTRIBUTED_SIZES = (6, 18, 100)
DISTRIBUTED_DEPLOYS = ("process", "hosts:2", "composed")
#: Sizes also run with a bag of the per-substructure streams (--record-streams).
DISTRIBUTED_STREAM_SIZES = (18,)
#: Targets of issue 10 at N = 18 (steps/s after start-up, start-up s), N = 100 hosts:2, recording overhead.
TARGET_STEPS_PER_S = {"composed": 1000.0, "hosts:2": 600.0, "process": 200.0}
TARGET_STARTUP_S = {"composed": 3.0, "hosts:2": 5.0, "process": 10.0}
TARGET_STEPS_PER_S_N100_HOSTS2 = 100.0
TARGET_RECORDING_SLOWDOWN = 0.15
#: Rounds of the N = 18 rows (no bag, default bag, each deployment), interleaved so that each pair sees
#: the same load of the machine; the targets take medians over them (the rate moves 20 % between runs).
#: In each round the run without a bag is made before and again after the runs with one, and each bag is
#: compared with the mean of the two: a drift of the machine's speed over the round cancels (seen here:
#: the same deployment's no-bag rate went from 237 to 157 steps/s between two runs a minute apart).
DISTRIBUTED_ROUNDS = 3
PAIRED_SIZE = 18
#: Simulated s of each deployment's runs: several wall seconds of stepping after start-up in each (at
#: t_end = 10 s a composed run at N = 18 steps for about 1 s, in which the recorder's start still shows).
DISTRIBUTED_T_END = {"process": 10.0, "hosts:2": 20.0, "composed": 40.0}


def _bench_plan(path: Path, n: int, t_end: float) -> None:
    path.write_text(
        "plan:\n"
        f"  name: bench{n}\n"
        f"  stages: [{', '.join('{type: truss_bay13, start: 0.0}' for _ in range(n))}]\n"
        f"  t_end: {t_end}\n"
        "  loads:\n    - {target: every, frame: tip, force: 0.05, start: 0.0, end: 1.0}\n"
        "  controller: {enabled: true}\n"
    )


def _bag_losses(bag: Path, n: int, steps: int, streams: bool = False) -> int | None:
    """Messages missing from the bag: /clock, /lss/plant/step (and, with ``streams``, every
    measurement topic) hold steps + 1."""
    import yaml

    try:
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    except (OSError, KeyError, TypeError, ValueError):
        return None
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    wanted = ["/clock", "/lss/plant/step"]
    wanted += [f"/lss/substructure_{i}/measurement" for i in range(1, n + 1)] if streams else []
    return sum(max(0, steps + 1 - counts.get(topic, 0)) for topic in wanted)


def _steady_state(out: Path) -> tuple[float, float, int] | None:
    """(start, end, steps) of the run after its first 10 % of steps: wall times (epoch s) and the steps
    between, from the plant's "end of run" line in the run's launch.log ("... (mean R: S steps in T s)")."""
    import re

    try:
        text = (out / "launch.log").read_text(errors="replace")
    except OSError:
        return None
    found = re.findall(
        r"\[(\d+\.\d+)\] \[lss\.plant\]: end of run at step .*\(mean \d+: (\d+) steps in ([\d.]+) s\)", text
    )
    if not found:
        return None
    end, steps, span = found[-1]
    return float(end) - float(span), float(end), int(steps)


def _run_sampled(cmd: list[str], log: Path, row: dict, timeout: float = 600.0) -> tuple[int | None, str]:
    """Run ``cmd`` (output to ``log``), sampling its process tree's CPU every 0.05 s into ``row["_sampler"]``.

    Returns (exit code or None on timeout, the last line of its output).
    """
    with open(log, "w") as handle:
        proc = subprocess.Popen(cmd, stdout=handle, stderr=subprocess.STDOUT, text=True)
        sampler = row["_sampler"] = TreeSampler(proc.pid)
        end = time.monotonic() + timeout
        code = None
        while time.monotonic() < end:
            sampler.sample()
            try:
                code = proc.wait(0.05)
                break
            except subprocess.TimeoutExpired:
                continue
        if code is None:
            proc.kill()
            proc.wait()
    lines = log.read_text(errors="replace").strip().splitlines()
    return code, lines[-1] if lines else "no output"


def distributed_rows(
    sizes=DISTRIBUTED_SIZES,
    deploys=DISTRIBUTED_DEPLOYS,
    database: str | None = None,
    t_end: dict | None = None,
    stream_sizes=DISTRIBUTED_STREAM_SIZES,
    rounds: int = DISTRIBUTED_ROUNDS,
) -> list[dict]:
    """``lss run`` of an N-substructure closed loop from t = 0, without and with a bag, per deployment.

    At the sizes of ``stream_sizes`` also with a bag that holds the loop's streams
    (``--record-streams``). At N = :data:`PAIRED_SIZE` the whole set of runs is made ``rounds``
    times, one round after the other (row ``round``: 0, 1, ...), and in each round the run without a bag
    once before and once after the runs with one. Each row: the plant's steps/s after
    start-up, the start-up time from ``lss run`` to step 0 and the wall time (all from the run's
    summary.json); with a bag, the messages it lacks; ``cpu``: the CPU each kind of process spent per
    step from step 0 to the last (:mod:`lss_cli.process_cpu`). ``t_end``: simulated s per deployment
    (default :data:`DISTRIBUTED_T_END`).
    """
    rows = []
    lss = [str(Path(sys.executable).with_name("lss"))]
    runs = []
    for n in sizes:
        for r in range(rounds if n == PAIRED_SIZE else 1):
            for deploy in deploys:
                bags = ((False, False), (True, False)) + (((True, True),) if n in stream_sizes else ())
                bags += ((False, False),) if n == PAIRED_SIZE else ()  # no bag again, after the bags
                runs += [(n, r, deploy, record, streams) for record, streams in bags]
    for n, round_, deploy, record, streams in runs:
        with tempfile.TemporaryDirectory(prefix="lss_bench_") as tmp:
            plan = Path(tmp) / f"bench{n}.yaml"
            simulated = (t_end or DISTRIBUTED_T_END).get(deploy, 10.0)
            _bench_plan(plan, n, simulated)
            out = Path(tmp) / "run"
            cmd = [*lss, "run", "--plan", str(plan), "--out", str(out), "--no-plots", "--deploy", deploy]
            cmd += [] if record else ["--no-record"]
            cmd += ["--record-streams"] if streams else []
            if database:
                cmd += ["--database", database]
            row = {"n": n, "deploy": deploy, "record": record, "streams": streams, "round": round_, "t_end": simulated}
            row.update(steps_per_s=None, startup_s=None)
            t0 = time.perf_counter()
            code, tail = _run_sampled(cmd, Path(tmp) / "lss_run.log", row)
            summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else {}
            row["steps_per_s"] = summary.get("steps_per_s")
            row["startup_s"] = summary.get("startup_s")
            if record and summary.get("steps") is not None:
                row["bag_lost_messages"] = _bag_losses(out / "bag", n, summary["steps"], streams)
            steady = _steady_state(out)
            row["cpu"] = stepping_cpu_per_step(row.pop("_sampler"), *(steady or (None, None, None)))
            row["mean_steps_per_s"] = steady[2] / (steady[1] - steady[0]) if steady else None
            if code is None:
                row["error"] = "lss run timed out after 600 s"
            elif code != 0 or row["steps_per_s"] is None:
                row["error"] = f"lss run exit {code}: {tail}"
            row["wall_s"] = time.perf_counter() - t0
            rows.append(row)
    return rows


# -- targets, table, plot --------------------------------------------------------------------------
def distributed_groups(rows) -> dict[tuple, list[dict]]:
    """The distributed rows by (n, deploy, record, streams), each group in the order of its rounds."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        key = (r["n"], r["deploy"], r.get("record", False), r.get("streams", False))
        groups.setdefault(key, []).append(r)
    return groups


def recording_slowdowns(plain, recorded) -> list[float]:
    """Per round with both kinds of run measured: 1 - steps/s with the bag / the mean steps/s of the
    round's runs without it (made before and after the bag, so that a drift over the round cancels)."""
    without: dict[int, list[float]] = {}
    for r in plain:
        if r.get("steps_per_s"):
            without.setdefault(r.get("round", 0), []).append(r["steps_per_s"])
    out = []
    for r in recorded:
        base, rate = without.get(r.get("round", 0)), r.get("steps_per_s")
        if base and rate:
            out.append(1.0 - rate / statistics.fmean(base))
    return out


def _median(values):
    """The median of the values that are not None; None if there are none."""
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def check_targets(res: dict) -> list[dict]:
    out = []

    def add(name, value, limit, ok):
        out.append({"target": name, "value": value, "limit": limit, "holds": None if value is None else bool(ok)})

    n18 = next((r for r in res["per_step"] if r["n"] == 18), None)
    if n18:
        add("MDMA step at N=18 (ms)", n18["mdma_ms"], TARGET_STEP_MS_N18, n18["mdma_ms"] <= TARGET_STEP_MS_N18)
        sp = n18.get("opensees_over_mdma")
        add("speed-up vs OpenSeesPy at N=18 (x)", sp, TARGET_SPEEDUP_VS_OPENSEES_N18, sp and sp >= 30.0)
    big = next((r for r in res["mdma_scaling"] if r["n"] == 1000 and "error" not in r), None)
    if big:
        add("MDMA step at N=1000 (ms)", big["step_ms"], TARGET_STEP_MS_N1000, big["step_ms"] <= TARGET_STEP_MS_N1000)
        gib = big["peak_rss_mib"] / 1024
        add("peak RSS at N=1000 (GiB)", gib, TARGET_RSS_GIB_N1000, gib < TARGET_RSS_GIB_N1000)
    ap = {r["n"]: r for r in res["append"]}
    if 1000 in ap:
        a = ap[1000]["mdma_total_ms"]
        add("append at N=1000 (ms)", a, TARGET_APPEND_MS_N1000, a <= TARGET_APPEND_MS_N1000)
        if 10 in ap:
            ratio = a / ap[10]["mdma_total_ms"]
            add("append N=1000 / append N=10", ratio, TARGET_APPEND_FLATNESS, ratio <= TARGET_APPEND_FLATNESS)
            # The consistent re-initialisation is one full solve (O(N), like a step); the rest is the append proper.
            proper = [ap[k]["mdma_total_ms"] - ap[k]["mdma_reinitialization_ms"] for k in (1000, 10)]
            ratio = proper[0] / proper[1]
            add("  same without re-init", ratio, TARGET_APPEND_FLATNESS, ratio <= TARGET_APPEND_FLATNESS)
        tr = ap[1000].get("tdma_over_mdma")
        add("TDMA rebuild / append at N=1000", tr, TARGET_APPEND_VS_TDMA_N1000, tr and tr >= 100.0)
    groups = distributed_groups(res.get("distributed", []))
    for deploy, limit in TARGET_STEPS_PER_S.items():
        runs = groups.get((18, deploy, False, False))
        if runs:
            v = _median([r.get("steps_per_s") for r in runs])
            add(f"N=18 {deploy} steps/s", v, limit, v is not None and v >= limit)
            v = _median([r.get("startup_s") for r in runs])
            add(
                f"N=18 {deploy} start-up (s)",
                v,
                TARGET_STARTUP_S[deploy],
                v is not None and v <= TARGET_STARTUP_S[deploy],
            )
        recorded = groups.get((18, deploy, True, False))
        slow = recording_slowdowns(runs or [], recorded or [])
        if slow:
            v = _median(slow)
            add(f"N=18 {deploy} slowdown with a bag", v, TARGET_RECORDING_SLOWDOWN, v <= TARGET_RECORDING_SLOWDOWN)
            lost = [r.get("bag_lost_messages") for r in recorded]
            lost = None if None in lost else sum(lost)
            add(f"N=18 {deploy} bag lost messages", lost, 0, lost == 0)
    runs = groups.get((100, "hosts:2", False, False))
    if runs:
        v = _median([r.get("steps_per_s") for r in runs])
        add(
            "N=100 hosts:2 steps/s",
            v,
            TARGET_STEPS_PER_S_N100_HOSTS2,
            v is not None and v >= TARGET_STEPS_PER_S_N100_HOSTS2,
        )
    return out


def _bag_kind(row: dict) -> str:
    """no, yes (the default bag) or +streams (--record-streams) for a distributed row."""
    return "+streams" if row.get("streams") else ("yes" if row.get("record") else "no")


def _f(x, fmt="{:.3f}"):
    return "-" if x is None else fmt.format(x)


def table_text(res: dict) -> str:
    lines = [f"lss bench ({'quick' if res['quick'] else 'full'}), h = {H} s, rho_inf = {RHO_INF}, {res['machine']}"]
    lines.append("")
    if res["per_step"]:  # --distributed-only measures none of the core tables
        lines.append("per step (ms, best of repeats)")
        lines.append(f"{'N':>5} {'MDMA':>9} {'TDMA':>9} {'OpenSeesPy':>11} {'TDMA/MDMA':>10} {'OpenSees/MDMA':>14}")
        for r in res["per_step"]:
            ops = _f(r.get("opensees_ms"), "{:.3f}") if r.get("opensees_ms") is not None else "n/a"
            lines.append(
                f"{r['n']:>5} {r['mdma_ms']:>9.4f} {r['tdma_ms']:>9.4f} {ops:>11} {r['tdma_over_mdma']:>9.1f}x "
                f"{_f(r.get('opensees_over_mdma'), '{:.1f}x'):>14}"
            )
            if r.get("opensees_note"):
                lines.append(f"      OpenSeesPy: {r['opensees_note']}")
            elif r.get("opensees_vs_mdma_rel_diff") is not None:
                lines.append(
                    f"      OpenSeesPy vs MDMA tip z (both from a = 0): {r['opensees_vs_mdma_rel_diff']:.1e} of peak"
                )
        lines.append("")
    if res["mdma_scaling"]:  # --distributed-only measures none of the core tables
        lines.append("MDMA against N (fresh process each)")
        lines.append(
            f"{'N':>5} {'DOF':>8} {'mult.':>6} {'km':>6} {'ms/step':>9} {'build+factor s':>15} {'peak RSS MiB':>13}"
        )
        for r in res["mdma_scaling"]:
            if "error" in r:
                lines.append(f"{r['n']:>5} failed: {r['error']}")
                continue
            lines.append(
                f"{r['n']:>5} {r['dof']:>8} {r['multipliers']:>6} {r['length_m'] / 1e3:>6.2f} {r['step_ms']:>9.3f} "
                f"{r['build_and_factor_s']:>15.3f} {r['peak_rss_mib']:>13.0f}"
            )
        lines.append("")
    if res["append"]:  # --distributed-only measures none of the core tables
        fetch = res["append"][0]["fetch_ms"]
        lines.append(f"append stage N (ms; database fetch {_f(fetch)} ms, not included)")
        lines.append(
            f"{'N':>5} {'block':>7} {'rows':>7} {'state':>7} {'factor':>7} {'re-init':>8} {'total':>8} "
            f"{'TDMA rebuild':>13} {'TDMA/MDMA':>10}"
        )
        for r in res["append"]:
            lines.append(
                f"{r['n']:>5} {r['mdma_block_ms']:>7.3f} {r['mdma_constraint_rows_ms']:>7.3f} {r['mdma_state_ms']:>7.3f} "
                f"{r['mdma_factor_extension_ms']:>7.3f} {r['mdma_reinitialization_ms']:>8.3f} {r['mdma_total_ms']:>8.3f} "
                f"{_f(r.get('tdma_rebuild_ms'), '{:.1f}'):>13} {_f(r.get('tdma_over_mdma'), '{:.0f}x'):>10}"
            )
        lines.append("")
    simulated = {r["deploy"]: r["t_end"] for r in res["distributed"] if "t_end" in r} or DISTRIBUTED_T_END
    t_ends = ", ".join(f"{d} {t:g} s" for d, t in simulated.items())
    lines.append(f"distributed lockstep (lss run, closed loop from t = 0, simulated: {t_ends})")
    if not res["distributed"]:
        lines.append(f"  skipped ({res.get('distributed_note', '--quick')})")
    else:
        lines.append(
            f"{'N':>5} {'deploy':<9} {'bag':<8} {'rd':>2} {'steps/s':>8} {'mean':>6} {'start-up s':>11} {'wall s':>7} "
            f"{'bag lost':>9} {'CPU ms/step':>12} {'cores busy':>11}  CPU ms/step by process"
        )
    groups = distributed_groups(res["distributed"])
    for r in (r for group in groups.values() for r in group):
        lost = r.get("bag_lost_messages")
        cpu = r.get("cpu") or {}
        roles = ", ".join(f"{role} {ms:.2f}" for role, ms in (cpu.get("by_role") or {}).items() if ms >= 0.005)
        lines.append(
            f"{r['n']:>5} {r['deploy']:<9} {_bag_kind(r):<8} {r.get('round', 0) + 1:>2} "
            f"{_f(r['steps_per_s'], '{:.0f}'):>8} {_f(r.get('mean_steps_per_s'), '{:.0f}'):>6} "
            f"{_f(r.get('startup_s'), '{:.2f}'):>11} {r['wall_s']:>7.1f} "
            f"{'-' if lost is None else lost:>9} {_f(cpu.get('total_ms_per_step'), '{:.2f}'):>12} "
            f"{_f(cpu.get('cores_busy'), '{:.2f}'):>11}  {roles}  {r.get('error', '')}".rstrip()
        )
    for (n, deploy, record, streams), runs in groups.items():
        if record or streams or len(runs) < 2:
            continue
        rates = [r.get("steps_per_s") for r in runs]
        text = ", ".join(_f(v, "{:.0f}") for v in rates)
        line = f"  N={n} {deploy}: steps/s no bag {text} (median {_f(_median(rates), '{:.0f}')})"
        bagged = groups.get((n, deploy, True, False), [])
        if bagged:
            rates = [r.get("steps_per_s") for r in bagged]
            text = ", ".join(_f(v, "{:.0f}") for v in rates)
            line += f"; default bag {text} (median {_f(_median(rates), '{:.0f}')})"
            slow = recording_slowdowns(runs, bagged)
            if slow:
                text = ", ".join(f"{100 * v:.0f} %" for v in slow)
                line += f"; slowdown per round {text} (median {100 * _median(slow):.0f} %)"
        lines.append(line)
    if res["distributed"]:
        lines.append(
            f"  rd: the round (N = 18 runs three rounds, one after the other, each with its no-bag run before "
            f"and after the bags; a round's slowdown compares its bag with the mean of the two). "
            f"bag: yes is lss run's default bag (/lss/plant/step, /clock, state, diagnostics, the live view), "
            f"+streams adds the loop's streams (--record-streams). "
            f"steps/s: the plant's median after its first 10 % of steps (its log); mean: the same span's mean. "
            f"CPU: user + system time of every process of the run (threads included) over that span, per step "
            f"(sampled from /proc every 0.05 s); this machine has {os.cpu_count()} cores: a run whose cores busy "
            f"is near that is bound by CPU"
        )
    lines.append("")
    lines.append("targets")
    for t in res["targets"]:
        state = "n/a" if t["holds"] is None else ("holds" if t["holds"] else "MISSED")
        lines.append(f"  {t['target']:<38} {_f(t['value'], '{:.3f}'):>10}  (limit {t['limit']:g})  {state}")
    return "\n".join(lines)


def write_plot(res: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    scal = [r for r in res["mdma_scaling"] if "error" not in r]
    ps = res["per_step"]
    mdma_step: dict[int, float] = {}
    for n, ms in [(r["n"], r["mdma_ms"]) for r in ps] + [(r["n"], r["step_ms"]) for r in scal]:
        mdma_step[n] = min(ms, mdma_step.get(n, ms))  # N = 18 is measured in both groups
    series = [
        ("MDMA step", list(mdma_step.items()), "o-"),
        ("TDMA step", [(r["n"], r["tdma_ms"]) for r in ps], "s-"),
        ("OpenSeesPy step", [(r["n"], r["opensees_ms"]) for r in ps if r.get("opensees_ms") is not None], "^-"),
        ("MDMA append (incl. re-init)", [(r["n"], r["mdma_total_ms"]) for r in res["append"]], "o--"),
        (
            "MDMA append without re-init",
            [(r["n"], r["mdma_total_ms"] - r["mdma_reinitialization_ms"]) for r in res["append"]],
            "o:",
        ),
        (
            "TDMA rebuild",
            [(r["n"], r["tdma_rebuild_ms"]) for r in res["append"] if r.get("tdma_rebuild_ms") is not None],
            "s--",
        ),
    ]
    for label, pts, style in series:
        if pts:
            xs, ys = zip(*sorted(pts))
            ax.plot(xs, ys, style, label=label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("substructures N")
    ax.set_ylabel("wall time (ms)")
    ax.set_title("cost against N (h = 0.01 s, one BLAS thread)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run(args) -> int:
    from lss_core.errors import InputError

    quick = args.quick
    repeats = args.repeats or (2 if quick else 5)
    if repeats < 1:
        raise InputError("--repeats", "repeats", repeats, "must be at least 1")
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
    if args.distributed_only:
        res["per_step"], res["mdma_scaling"], res["append"] = [], [], []
        res["distributed"] = distributed_rows(database=args.database)
    elif quick or args.no_distributed:
        res["distributed"] = []
        res["distributed_note"] = "--quick" if quick else "--no-distributed"
    else:
        res["distributed"] = distributed_rows(database=args.database)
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
