"""Offline runs of a plan: open or closed loop, MDMA or TDMA.

Per step k (t_k = k h): attach the stages due at t_k, sample the outputs,
compute U_k from them (closed loop), apply ``F_k = -B U_k + D W(t_k)`` over
the whole step (zero-order hold, docs/model.md section 6) and advance. This sits
above both the dynamics core and the control laws, and imports both.

The loop around the integrator is kept cheap (``lss bench``'s ``simulate_loop``
row measures it against the steps alone): the outputs are sampled with fewer
NumPy calls than :meth:`StructureSimulator.outputs` but the same arithmetic
(equal bit for bit, tested), the law class is looked up once, and U goes
through :func:`~lss_core.control.applied.applied_commands` only when a value
must be clipped or substituted.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lss_core import defaults
from lss_core.assembly_schedule import AssemblySchedule
from lss_core.control.applied import applied_commands
from lss_core.control.base import Measurement, position_of
from lss_core.control.registry import create_law, law_class
from lss_core.dynamics.simulation import SimulationResult, StructureSimulator
from lss_core.dynamics.substructure import SubstructureModel
from lss_core.plan import Plan, frame_forces


def make_controllers(plan: Plan, n: int):
    """One law object per substructure, or None for open loop (the law's class is looked up once)."""
    if not plan.controller.enabled:
        return None
    cls = law_class(plan.controller.law)
    return [cls(**dict(plan.controller.params or {})) for _ in range(n)]


def chain_of(n: int) -> list[tuple[tuple[int, ...], str]]:
    """Per substructure of ``n``: its neighbours' 0-based indices and its position (Eq. 23's chain)."""
    return [(tuple(j for j in (i - 1, i + 1) if 0 <= j < n), position_of(i + 1, n)) for i in range(n)]


def _commands(laws, y: np.ndarray, ydot: np.ndarray, chain) -> np.ndarray:
    """U_k (N,) from y, ẏ (N,) (m, m/s): each law called with its own and its neighbours' measurements."""
    meas = list(map(Measurement, y.tolist(), ydot.tolist()))
    return np.array(
        [law.compute(meas[i], [meas[j] for j in nbs], pos) for i, (law, (nbs, pos)) in enumerate(zip(laws, chain))],
        dtype=float,
    )


class _OutputSampler:
    """y, ẏ and tip_z (each (N,), m and m/s) of every present substructure at the current step.

    The arithmetic of :meth:`StructureSimulator.outputs`, frame by frame (the mean of q or
    q̇ over each frame's z DOF: a sum along each row, then one division; with frames of
    different sizes, the sum of the values weighted by 1/size over rows padded to the
    largest frame), so the values are equal bit for bit, in fewer NumPy calls: when every
    sensor and tip frame has one size the two gathers of q are one, and ẏ at the tip,
    which the loop does not record, is not computed. The index grows with an MDMA append
    (the new blocks' rows) and is rebuilt after a TDMA one (its merged model renumbers).
    """

    def __init__(self, sim: StructureSimulator) -> None:
        self.sim = sim
        self._lists: dict[str, list[np.ndarray]] = {"sensor": [], "tip": []}
        self._n = 0
        self._update()

    def _update(self) -> None:
        sim = self.sim
        for frame, lists in self._lists.items():
            if sim.method == "mdma" and self._n:
                lists += [b.frame_z_dofs(frame) for b in sim.integrator.structure.blocks[self._n :]]
            else:
                lists[:] = [np.asarray(d, dtype=np.int64) for d in sim.integrator.frame_z_dof_lists(frame)]
        self._n = sim.n_present
        self._frames = {frame: _frame_average(lists) for frame, lists in self._lists.items()}
        (si, sk), (ti, tk) = self._frames["sensor"], self._frames["tip"]
        self._stacked = np.vstack([si, ti]) if np.ndim(sk) == 0 and np.ndim(tk) == 0 and sk == tk else None

    def __call__(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(y, ẏ, tip_z) now."""
        if self.sim.n_present != self._n:
            self._update()
        integ = self.sim.integrator
        q, v = integ.q, integ.v
        if self._stacked is not None:
            n = self._n
            si, k = self._frames["sensor"]
            yq = np.add.reduce(q[self._stacked], axis=1)
            yq /= k
            yd = np.add.reduce(v[si], axis=1)
            yd /= k
            return yq[:n], yd, yq[n:]
        sensor, tip = self._frames["sensor"], self._frames["tip"]
        return _average(q, sensor), _average(v, sensor), _average(q, tip)


def _frame_average(lists: list[np.ndarray]):
    """(index, k) for frames of one size k (rows of DOF), else (padded index, weights 1/size, 0 in the padding)."""
    sizes = {d.size for d in lists}
    if len(sizes) == 1:
        return np.vstack(lists), float(sizes.pop())
    width = max(sizes)
    index = np.zeros((len(lists), width), dtype=np.int64)
    weights = np.zeros((len(lists), width))
    for s, d in enumerate(lists):
        index[s, : d.size] = d
        weights[s, : d.size] = 1.0 / d.size
    return index, weights


def _average(x: np.ndarray, frame) -> np.ndarray:
    """Each frame's mean of ``x`` (:func:`_frame_average`'s form), (N,)."""
    index, k = frame
    if np.ndim(k) == 0:
        out = np.add.reduce(x[index], axis=1)
        out /= k
        return out
    return (x[index] * k).sum(axis=1)


def simulate_plan(
    plan: Plan,
    models: Callable[[str], SubstructureModel],
    method: str = defaults.METHOD,
    progress: Callable[[int, int], None] | None = None,
    build_progress: Callable[[int, int], None] | None = None,
    timeout_policy: str = defaults.TIMEOUT_POLICY,
    at_end: Callable[[StructureSimulator], None] | None = None,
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
    ``at_end(sim)`` is called with the simulator in its final state (t = the
    result's last t), for what the sampled outputs do not hold (the energy).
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
    swaps_at: dict[int, list] = {}
    for sw in plan.swaps:
        swaps_at.setdefault(sw.step(plan.h), []).append(sw)
    u_max = plan.controller.u_max
    sample = _OutputSampler(sim)
    chain: list = []
    shape = (steps + 1, n_total)
    tip_rec, y_rec, ydot_rec, u_rec = (np.full(shape, np.nan) for _ in range(4))
    res = np.zeros(steps + 1)
    vres = np.zeros(steps + 1)
    stage_step = np.zeros(n_total, dtype=np.int64)
    u_last = np.zeros(n_total)
    saturated, substituted = 0, 0
    k = 0
    while True:
        t = k * plan.h
        n = sim.n_present
        y, ydot, tip_z = sample()
        decision = schedule.after_step(k, y)
        if laws is not None:
            for sw in swaps_at.get(k, ()):
                laws[sw.substructure - 1] = create_law(sw.law, sw.params)
            if len(chain) != n:
                chain = chain_of(n)
            u = _commands(laws, y, ydot, chain)
            if not np.abs(u).max() <= u_max:  # a clip or a non-finite U (the comparison is False for NaN)
                u, clips, subs = applied_commands(u, u_last[:n], u_max, timeout_policy, k)
                saturated, substituted = saturated + clips, substituted + len(subs)
            u_last[:n] = u
        else:
            u = np.zeros(n)
        tip_rec[k, :n] = tip_z
        y_rec[k, :n] = y
        ydot_rec[k, :n] = ydot
        u_rec[k, :n] = u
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
    if at_end is not None:
        at_end(sim)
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
        tip_rec[keep],
        y_rec[keep],
        ydot_rec[keep],
        u_rec[keep],
        res[keep],
        vres[keep],
        stage_step,
        meta,
        settling_time=np.array(schedule.settling_time),
    )
