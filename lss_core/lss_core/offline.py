"""Offline runs of a plan: open or closed loop, MDMA or TDMA.

Per step k (t_k = k h): attach the stages due at t_k, sample the outputs,
compute U_k from them (closed loop), apply ``F_k = -B U_k + D W(t_k)`` over
the whole step (zero-order hold, docs/model.md section 6) and advance. This sits
above both the dynamics core and the control laws, and imports both.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lss_core import defaults
from lss_core.assembly_schedule import AssemblySchedule
from lss_core.control.applied import applied_commands
from lss_core.control.base import Measurement, position_of
from lss_core.control.registry import create_law
from lss_core.dynamics.simulation import SimulationResult, StepOutputs, StructureSimulator
from lss_core.dynamics.substructure import SubstructureModel
from lss_core.plan import Plan, frame_forces


def make_controllers(plan: Plan, n: int):
    """One law object per substructure, or None for open loop."""
    if not plan.controller.enabled:
        return None
    return [create_law(plan.controller.law, plan.controller.params) for _ in range(n)]


def apply_swaps(plan: Plan, laws, k: int) -> None:
    """Replace the laws whose scripted swap falls on step k (before U_k is computed)."""
    for sw in plan.swaps:
        if sw.step(plan.h) == k:
            laws[sw.substructure - 1] = create_law(sw.law, sw.params)


def control_commands(laws, out: StepOutputs) -> np.ndarray:
    """U_k (N,) of every present substructure from this step's outputs (Eq. 23)."""
    n = out.y.size
    meas = [Measurement(float(out.y[i]), float(out.ydot[i])) for i in range(n)]
    u = np.empty(n)
    for i in range(n):
        nbs = [meas[j] for j in (i - 1, i + 1) if 0 <= j < n]
        u[i] = laws[i].compute(meas[i], nbs, position_of(i + 1, n))
    return u


def simulate_plan(
    plan: Plan,
    models: Callable[[str], SubstructureModel],
    method: str = defaults.METHOD,
    progress: Callable[[int, int], None] | None = None,
    build_progress: Callable[[int, int], None] | None = None,
    timeout_policy: str = defaults.TIMEOUT_POLICY,
) -> SimulationResult:
    """Run ``plan`` offline; ``models`` maps a type name to its model.

    Stages are attached as :class:`AssemblySchedule` decides (the same
    decisions the assembly-manager node takes): after the outputs of step k,
    at the boundary to step k+1. The stages due at t = 0 are attached one by
    one, by the same appends (MDMA: constant time each, one consistent
    initialisation at the end); ``build_progress(done, total)`` reports them,
    ``progress(k, steps)`` the steps. The laws' U is applied as the plant
    applies it (:func:`lss_core.control.applied.applied_commands`): clipped
    to the plan's ``u_max``, a non-finite one replaced by ``timeout_policy``.
    """
    n_total = len(plan.stages)
    steps = plan.n_steps
    schedule = AssemblySchedule(plan)
    initial = schedule.attach_initial()
    sim = StructureSimulator(models(initial[0]), plan.h, plan.rho_inf, plan.mass, method)
    for i, name in enumerate(initial[1:], start=2):
        sim.append(models(name))
        if build_progress is not None:
            build_progress(i, len(initial))
    laws = make_controllers(plan, n_total)
    shape = (steps + 1, n_total)
    rec = {k: np.full(shape, np.nan) for k in ("tip_z", "y", "ydot", "u")}
    res = np.zeros(steps + 1)
    vres = np.zeros(steps + 1)
    stage_step = np.zeros(n_total, dtype=np.int64)
    u_last = np.zeros(n_total)
    saturated, substituted = 0, 0
    k = 0
    while True:
        t = k * plan.h
        n = sim.n_present
        out = sim.outputs()
        decision = schedule.after_step(k, out.y)
        if laws is not None:
            apply_swaps(plan, laws, k)
        if laws is not None:
            u, clips, subs = applied_commands(
                control_commands(laws, out), u_last[:n], plan.controller.u_max, timeout_policy, k
            )
            saturated, substituted = saturated + clips, substituted + len(subs)
            u_last[:n] = u
        else:
            u = np.zeros(n)
        rec["tip_z"][k, :n] = out.tip_z
        rec["y"][k, :n] = out.y
        rec["ydot"][k, :n] = out.ydot
        rec["u"][k, :n] = u
        forces = frame_forces(plan, t, sim.attach_times, n)
        forces[:, 0] -= u
        sim.prepare(forces)
        res[k], vres[k] = sim.constraint_residuals()
        if decision.finish:
            break
        sim.step(forces)
        for name in decision.append:
            sim.append(models(name))
            stage_step[sim.n_present - 1] = k + 1
        k += 1
        if progress is not None:
            progress(k, steps)
    if progress is not None and k < steps:
        progress(steps, steps)
    meta = {
        "plan": plan.name,
        "method": method,
        "h": plan.h,
        "rho_inf": plan.rho_inf,
        "mass": plan.mass,
        "t_end": k * plan.h,
        "stages_assembled": sim.n_present,
        "types": [stage.type_name for stage in plan.stages],
        "saturated_commands": saturated,
        "substituted_commands": substituted,
    }
    keep = slice(0, k + 1)
    return SimulationResult(
        np.arange(k + 1) * plan.h,
        rec["tip_z"][keep],
        rec["y"][keep],
        rec["ydot"][keep],
        rec["u"][keep],
        res[keep],
        vres[keep],
        stage_step,
        meta,
        settling_time=np.array(schedule.settling_time),
    )
