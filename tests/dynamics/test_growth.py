"""A substructure appended mid-run (docs/model.md section 5)."""

import numpy as np

from lss_core.dynamics.rigid_attach import fit_rigid_motion, rigid_attachment_state
from lss_core.dynamics.simulation import StructureSimulator
from lss_core.offline import simulate_plan
from lss_core.plan import ControllerSpec, LoadSpec, Plan, StageSpec


def _growing_plan(controller=False):
    return Plan(
        name="grow",
        stages=(StageSpec("truss_bay13", 0.0), StageSpec("truss_bay13", 1.0), StageSpec("truss_bay13", 2.5)),
        loads=(LoadSpec("newest", "tip", 2.0, 0.0, 0.5, each_stage=True),),
        controller=ControllerSpec(enabled=controller),
        t_end=4.0,
    )


def test_rigid_fit_recovers_a_rigid_motion_exactly():
    rng = np.random.default_rng(1)
    xyz = rng.standard_normal((4, 3))
    t, th, c = np.array([0.1, -0.2, 0.05]), np.array([0.01, -0.02, 0.03]), xyz.mean(axis=0)
    u = t + np.cross(th, xyz - c)
    _c2, t2, th2 = fit_rigid_motion(xyz, u)
    assert np.allclose(t2, t) and np.allclose(th2, th)


def test_attached_substructure_moves_rigidly_with_the_interface(truss_bay13):
    # Interface frame rigidly translated and rotated: the whole new substructure follows.
    xyz_if = truss_bay13.node_xyz[list(truss_bay13.frames["tip"])]
    th = np.array([0.0, 1e-3, 2e-3])
    u_if = np.array([0.0, 0.0, 0.01]) + np.cross(th, xyz_if - xyz_if.mean(axis=0))
    new_xyz = truss_bay13.node_xyz + np.array([19.5, 0.0, 0.0])
    q, v = rigid_attachment_state(xyz_if, u_if, 0 * u_if, new_xyz, truss_bay13.frames["root"])
    expected = np.array([0.0, 0.0, 0.01]) + np.cross(th, new_xyz - xyz_if.mean(axis=0))
    assert np.allclose(q, expected, atol=1e-15) and not v.any()


def test_appending_mid_run_causes_no_jump_and_keeps_constraints(truss_bay13):
    sim = StructureSimulator(truss_bay13, 0.01, 0.9)
    f = np.array([[0.0, 2.0]])
    for _ in range(60):
        sim.step(f)
    before = sim.outputs()
    res_before = sim.constraint_residuals()
    q_before, v_before = sim.integrator.q.copy(), sim.integrator.v.copy()
    sim.append(truss_bay13)
    after = sim.outputs()
    # Existing DOF keep their values, the new interface copies the old tip exactly.
    assert np.array_equal(sim.integrator.q[:168], q_before) and np.array_equal(sim.integrator.v[:168], v_before)
    assert after.y[0] == before.y[0] and after.tip_z[0] == before.tip_z[0]
    forces = np.zeros((2, 2))
    sim.prepare(forces)
    # The new connection rows hold exactly; the old rows keep their round-off. (The norm over more rows
    # may round differently in its last bit with some BLAS kernels: seen on an AMD EPYC.)
    assert np.allclose(sim.constraint_residuals(), res_before, rtol=1e-14, atol=0)
    # The step after the attachment changes y by a normal step's amount, not a jump.
    y_hist = [after.y[0]]
    for _ in range(5):
        sim.step(forces)
        y_hist.append(sim.outputs().y[0])
    steps_before = abs(before.ydot[0]) * 0.01
    assert abs(y_hist[1] - y_hist[0]) < 3 * steps_before + 1e-9
    rq, rv = sim.constraint_residuals()
    assert rq < 1e-15 and rv < 1e-13


def test_growth_agrees_between_mdma_and_tdma(truss_bay13):
    """Two independent growth paths (blocks + multipliers vs a rebuilt merged model)."""
    for controller in (False, True):
        plan = _growing_plan(controller)
        a = simulate_plan(plan, lambda n: truss_bay13, "mdma")
        b = simulate_plan(plan, lambda n: truss_bay13, "tdma")
        peak = np.nanmax(np.abs(b.tip_z))
        assert np.nanmax(np.abs(a.tip_z - b.tip_z)) < 1e-8 * peak
        assert list(a.stage_start_step) == [0, 100, 250]
        assert np.isnan(a.y[99, 1]) and not np.isnan(a.y[100, 1]) and np.isnan(a.y[249, 2])
        assert a.constraint_residual.max() < 1e-13 * peak


def test_stages_all_due_at_t0_are_appended_one_by_one_with_one_initialisation(truss_bay13, monkeypatch):
    """A plan of many stages at t = 0 costs that many appends and one consistent initialisation, no refactorisation."""
    from lss_core.dynamics.block_factor import BlockSaddleFactor
    from lss_core.dynamics.mdma_integrator import MDMAIntegrator

    n = 40
    counts = {"init": 0, "factor": 0}
    real_init, real_factor = MDMAIntegrator.initialize, BlockSaddleFactor.__init__

    def init(self, forces):
        counts["init"] += 1
        real_init(self, forces)

    def factor(self, *args, **kwargs):
        counts["factor"] += 1
        real_factor(self, *args, **kwargs)

    monkeypatch.setattr(MDMAIntegrator, "initialize", init)
    monkeypatch.setattr(BlockSaddleFactor, "__init__", factor)
    plan = Plan(
        name="flat",
        stages=tuple(StageSpec("truss_bay13", 0.0) for _ in range(n)),
        loads=(LoadSpec("every", "tip", 0.05, 0.0, 1.0),),
        controller=ControllerSpec(enabled=False),
        t_end=0.2,
    )
    built = []
    res = simulate_plan(plan, lambda name: truss_bay13, "mdma", build_progress=lambda k, total: built.append(k))
    assert counts == {"init": 1, "factor": 2}  # the step and acceleration factors, once, then extended
    assert built == list(range(2, n + 1))
    assert res.meta["stages_assembled"] == n and not np.isnan(res.tip_z).any()
    # The same run as a structure built at once (the factor is built by the same extensions).
    from lss_core.dynamics.assembly import build_structure

    monkeypatch.undo()
    integ = MDMAIntegrator(build_structure([truss_bay13] * n), plan.h, plan.rho_inf)
    f = np.zeros((n, 2))
    f[:, 1] = 0.05
    integ.initialize(f)
    tip = integ.frame_z_dofs("tip")
    for k in range(1, res.t.size):
        integ.step(f)
        assert np.array_equal(integ.q[tip].mean(axis=1), res.tip_z[k])
