"""``lss bench``'s rows of whole workflows: the simulate loop, a campaign, the control-design commands.

* :func:`simulate_loop_rows`: ``lss simulate``'s loop (:func:`lss_core.offline.simulate_plan`)
  per step against the integrator's steps alone on the same structure, interleaved in one
  process (CPU time, best of repeats): the loop around the integrator (outputs, schedule, loads, laws,
  residuals, the record) is their difference, and the target is that it costs at most the
  physics (issue 22 item 11);
* :func:`campaign_rows`: :func:`lss_cli.campaign_bench.campaign_benchmark` (64 c10 cases
  serially, then on the default local cluster): the throughput ratio beside the serial time;
* :func:`linear_rows`: ``lss stability`` and ``lss linearize`` as fresh processes, wall time
  and peak resident memory of each (the child's own VmHWM);
* :func:`figure_rows`: ``lss simulate --plan km1000`` and ``lss plot`` of its result (1000
  substructures: the figures drawn at scale, issue 23 item 6), fresh processes, as the linear rows.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

#: Plans of the simulate-loop row: open loop at N = 18 (the issue's case), the c10 closed loop and the
#: closed loop of 1000 substructures (km1000, 100 steps); ``--quick`` leaves km1000 out.
LOOP_PLANS = ("v18", "c10", "km1000")
LOOP_PLANS_QUICK = ("v18", "c10")


def _loop_and_physics(plan, models, repeats: int) -> tuple[float, float]:
    """(simulate_plan, steps alone), best CPU s per step over ``repeats`` interleaved rounds.

    CPU time of this thread (``time.thread_time``), not wall time: on a shared machine the
    wall time of a single-threaded loop also counts the time it waited for a core, which
    says nothing about its cost. simulate_plan is timed from its first step to its last
    (its progress callback), so the build of the stages at t = 0 is not counted; the steps
    alone step the same structure (every stage attached) with constant frame forces.
    """
    import numpy as np

    from lss_core.dynamics.simulation import StructureSimulator
    from lss_core.offline import simulate_plan

    names = [s.type_name for s in plan.stages]
    sim = StructureSimulator(models(names[0]), plan.h, plan.rho_inf, plan.mass, "mdma")
    for name in names[1:]:
        sim.append(models(name))
    forces = np.zeros((len(names), 2))
    forces[:, 1] = 0.05
    forces[:, 0] = -0.01
    sim.step(forces)
    steps = plan.n_steps
    marks: list[float] = []

    def progress(k, total):
        if k == 1 or k == total:
            marks.append(time.thread_time())

    best_loop = best_physics = float("inf")
    for _ in range(repeats):
        marks.clear()
        simulate_plan(plan, models, progress=progress)
        best_loop = min(best_loop, (marks[-1] - marks[0]) / (steps - 1))
        t0 = time.thread_time()
        for _ in range(steps - 1):
            sim.step(forces)
        best_physics = min(best_physics, (time.thread_time() - t0) / (steps - 1))
    return best_loop, best_physics


def simulate_loop_rows(db, repeats: int, t_end: float | None = None, plans=LOOP_PLANS) -> list[dict]:
    """Per plan: ms per step of simulate_plan and of the steps alone, the loop's cost and its ratio to the physics.

    Every stage of these plans is attached at t = 0, so both time the same structure. ``t_end``
    shortens the plans (``--quick``).
    """
    from lss_cli.common import resolve_plan

    cache: dict = {}

    def models(name):
        if name not in cache:
            cache[name] = db.load_model(name)
        return cache[name]

    rows = []
    for name in plans:
        plan = resolve_plan(name, sequences=db.sequence)
        if t_end is not None:
            plan = plan.with_overrides(t_end=t_end)
        loop, physics = _loop_and_physics(plan, models, repeats)
        rows.append(
            {
                "plan": name,
                "n": len(plan.stages),
                "closed_loop": bool(plan.controller.enabled),
                "steps": plan.n_steps,
                "simulate_ms": 1e3 * loop,
                "physics_ms": 1e3 * physics,
                "loop_ms": 1e3 * (loop - physics),
                "loop_over_physics": (loop - physics) / physics,
            }
        )
    return rows


def campaign_rows(quick: bool, database=None) -> list[dict]:
    """The campaign benchmark (``lss campaign bench``): 64 c10 cases, or 8 of 5 s with ``quick``."""
    from lss_cli.campaign_bench import CASES, campaign_benchmark

    r = campaign_benchmark(8 if quick else CASES, None, 5.0 if quick else None, database)
    r["command"] = "lss campaign bench" + (" --cases 8 --t-end 5" if quick else f" --cases {CASES}")
    return [r]


#: Runs ``lss`` with argv[2:] and writes its peak resident set (VmHWM, kB) to the file argv[1] at exit.
_CHILD = """
import sys
from lss_cli.main import main
try:
    code = main(sys.argv[2:])
finally:
    with open("/proc/self/status") as f:
        hwm = next(line for line in f if line.startswith("VmHWM:")).split()[1]
    with open(sys.argv[1], "w") as f:
        f.write(hwm)
sys.exit(code)
"""


def law_batch_rows(repeats: int, ns=(500, 1000), laws=("pd_consensus", "pd_local")) -> list[dict]:
    """Per law and n: µs per evaluation of n controllers' U, one ``compute`` per node against one
    ``compute_batch`` call (:func:`lss_core.control.batch_bench.law_batch_timings`, which checks that both
    give the same U bit for bit before it times them)."""
    from lss_core.control.batch_bench import law_batch_timings

    rows = []
    for law in laws:
        for n in ns:
            t = law_batch_timings(n, law, max(3, repeats))
            rows.append(
                {
                    "law": law,
                    "n": n,
                    "per_node_us": 1e6 * t["per_node_s"],
                    "batch_us": 1e6 * t["batch_s"],
                    "batch_from_arrays_us": 1e6 * t["batch_from_arrays_s"],
                    "speedup": t["speedup"],
                }
            )
    return rows


def _timed_child(args: list[str], tmp: str) -> dict:
    """Run ``lss ARGS`` in a fresh process; its wall s, peak RSS (MiB) and exit status.

    The peak is the process's own VmHWM (/proc/self/status at its exit): ``ru_maxrss`` of a
    child survives execve on Linux and would report this (larger) process's peak.
    """
    hwm = os.path.join(tmp, "vmhwm")
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, hwm, *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    row = {"wall_s": time.perf_counter() - t0, "exit": proc.returncode, "peak_rss_mib": None}
    if os.path.isfile(hwm):
        with open(hwm) as f:
            row["peak_rss_mib"] = int(f.read()) / 1024
        os.unlink(hwm)
    if proc.returncode:
        err = proc.stderr.strip()
        row["error"] = err.splitlines()[-1] if err else f"exit status {proc.returncode}"
    return row


def linear_commands(quick: bool) -> list[list[str]]:
    """The control-design commands the bench times (``lss`` arguments, without --out and --database)."""
    if quick:
        return [
            ["stability", "--plan", "c5", "--no-plots"],
            ["linearize", "--plan", "c10", "--stage", "10", "--modes", "10"],
        ]
    return [
        ["stability", "--plan", "c10", "--no-plots"],
        ["linearize", "--plan", "spine1000", "--stage", "1000", "--modes", "50"],
    ]


def linear_rows(quick: bool, database=None) -> list[dict]:
    """``lss stability`` and ``lss linearize`` in fresh processes: wall s and peak RSS of each."""
    rows = []
    extra = ["--database", str(database)] if database else []
    with tempfile.TemporaryDirectory(prefix="lss-bench-linear-") as tmp:
        for k, args in enumerate(linear_commands(quick)):
            out = os.path.join(tmp, f"{k}.npz" if args[0] == "linearize" else f"{k}")
            row = _timed_child([*args, "--out", out, *extra], tmp)
            row["command"] = "lss " + " ".join(args)
            rows.append(row)
    return rows


def figure_rows(quick: bool, database=None) -> list[dict]:
    """``lss simulate`` of the closed loop of 1000 substructures (km1000; ``quick``: km300 for 0.2 s)
    and ``lss plot`` of its .npz, fresh processes: wall s and peak RSS of each."""
    plan, more = ("km300", ["--t-end", "0.2"]) if quick else ("km1000", [])
    extra = ["--database", str(database)] if database else []
    rows = []
    with tempfile.TemporaryDirectory(prefix="lss-bench-figures-") as tmp:
        npz = os.path.join(tmp, f"{plan}.npz")
        for args, tail in (
            (["simulate", "--plan", plan, *more], ["--out", npz]),
            (["plot", f"{plan}.npz"], ["--out", os.path.join(tmp, "plots")]),
        ):
            real = [npz if a == f"{plan}.npz" else a for a in args]
            row = _timed_child([*real, *tail, *extra], tmp)
            row["command"] = "lss " + " ".join(args)
            rows.append(row)
            if row.get("error"):
                break  # no result to plot
    return rows
