"""The stage's state-space model against independent results: lss modes, the exact LTI response, Eq. 23."""

import numpy as np
import pytest

from lss_core.dynamics.assembly import build_structure
from lss_core.dynamics.modal import natural_frequencies
from lss_core.linear.feedback import NonlinearLawError, output_feedback_gain, plan_laws
from lss_core.linear.poles import model_poles
from lss_core.linear.state_space import (
    ModalConvergenceError,
    linearize_stage,
    linearize_structure,
    load_values,
    lowest_modes,
    sampled_loop_response,
    sampled_response,
)
from lss_core.offline import simulate_plan
from lss_core.plan import load_plan


def _undamped_hz(model):
    """Frequencies (Hz, ascending) of the dense standard-form model's stiffness block -A21 = M_r⁻¹ K_r."""
    n = model.n_states // 2
    lam = np.linalg.eigvals(-model.a[n:, :n]).real
    return np.sort(np.sqrt(lam)) / (2 * np.pi)


@pytest.mark.parametrize(("plan_name", "stage"), [("c5", 3), ("solar_wing6", 3), ("sps_segment", 4)])
def test_the_open_loop_models_undamped_frequencies_equal_lss_modes(db, plan_name, stage):
    plan = load_plan(plan_name, sequences=db.sequence)
    model = linearize_stage(plan, db.load_model, stage, "open")
    expected = natural_frequencies([db.load_model(s.type_name) for s in plan.stages[:stage]], 6)
    np.testing.assert_allclose(_undamped_hz(model)[:6], expected, rtol=1e-8)


@pytest.mark.parametrize(("plan_name", "stage"), [("c5", 3), ("solar_wing6", 3), ("sps_segment", 4)])
def test_a_modal_models_frequencies_equal_lss_modes_and_pass_the_residual_check(db, plan_name, stage):
    plan = load_plan(plan_name, sequences=db.sequence)
    model = linearize_stage(plan, db.load_model, stage, "open", modes=8)
    expected = natural_frequencies([db.load_model(s.type_name) for s in plan.stages[:stage]], 6)
    np.testing.assert_allclose(model.frequencies_hz[:6], expected, rtol=1e-8)
    assert model.n_states == 16 and model.coordinates == "modal"


def test_an_unconverged_mode_is_refused_not_returned():
    # The Ritz step uses a stiffness factor S of K + I, the check the K it is given: the modes
    # that come back are those of another pencil and must fail the residual check.
    import scipy.sparse as sp

    rng = np.random.default_rng(1)
    a = rng.standard_normal((30, 30))
    k = sp.csr_matrix(a @ a.T + 30 * np.eye(30))
    m = sp.identity(30, format="csr")
    strain = sp.csr_matrix(np.linalg.cholesky(a @ a.T + 31 * np.eye(30)).T)  # K' = K + I, not K
    with pytest.raises(ModalConvergenceError, match="not converged"):
        lowest_modes(k, m, 5, strain)


def test_the_closed_loop_gain_is_eq23_as_written_out_by_hand(db, eq23_commands):
    plan = load_plan("c5", sequences=db.sequence)
    gain = output_feedback_gain(plan_laws(plan, 5))
    rng = np.random.default_rng(3)
    y, ydot = rng.standard_normal((4, 5)), rng.standard_normal((4, 5))
    np.testing.assert_allclose(np.hstack([y, ydot]) @ gain.T, eq23_commands(y, ydot), rtol=1e-14)


def test_a_law_that_is_not_linear_is_refused_by_name():
    from lss_core.control.base import ControlLaw

    class Saturating(ControlLaw):
        name = "bang_bang"

        def compute(self, own, neighbours, position):
            return float(np.sign(own.y))

    with pytest.raises(NonlinearLawError, match="bang_bang"):
        output_feedback_gain([Saturating(), Saturating()])

    class Lying(Saturating):
        name = "lying"
        LINEAR = True

    with pytest.raises(NonlinearLawError, match=r"lying.*declares LINEAR but is not"):
        output_feedback_gain([Lying(), Lying()])


def _sim_y(plan, db, h):
    result = simulate_plan(plan.with_overrides(h=h), db.load_model)
    return result.y, result.ydot, result.u


def _difference(plan, db, h, reference):
    y, _, _ = _sim_y(plan, db, h)
    return np.abs(y - reference(h)[:, : y.shape[1]]).max()


def test_open_loop_simulate_converges_to_the_exact_lti_response_at_second_order(db, chain_plan):
    plan = chain_plan(2, t_end=1.0)
    model = linearize_stage(plan, db.load_model, 2, "open")

    def exact(h):
        t = np.arange(round(plan.t_end / h) + 1) * h
        return sampled_response(model, h, load_values(plan.loads, t))

    errors = [_difference(plan, db, h, exact) for h in (0.01, 0.005, 0.0025)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(3.5 < r < 4.5 for r in ratios), (errors, ratios)


def test_closed_loop_simulate_converges_to_the_sampled_loop_at_second_order_and_to_the_continuous_loop_at_first(
    db, chain_plan
):
    plan = chain_plan(2, controller={"enabled": True, "law": "pd_consensus"}, t_end=1.0)
    open_model = linearize_stage(plan, db.load_model, 2, "open")
    closed_model = linearize_stage(plan, db.load_model, 2, "closed")
    gain = output_feedback_gain(plan_laws(plan, 2))

    def w(h):
        return load_values(plan.loads, np.arange(round(plan.t_end / h) + 1) * h)

    sampled = [
        _difference(plan, db, h, lambda h: sampled_loop_response(open_model, gain, h, w(h))[0])
        for h in (0.01, 0.005, 0.0025)
    ]
    continuous = [
        _difference(plan, db, h, lambda h: sampled_response(closed_model, h, w(h))) for h in (0.01, 0.005, 0.0025)
    ]
    r_sampled = [sampled[0] / sampled[1], sampled[1] / sampled[2]]
    r_continuous = [continuous[0] / continuous[1], continuous[1] / continuous[2]]
    # Holding U over a step is a first-order approximation of the continuous loop.
    assert all(3.5 < r < 4.5 for r in r_sampled), (sampled, r_sampled)
    assert all(1.7 < r < 2.3 for r in r_continuous), (continuous, r_continuous)


def test_the_reduced_models_lowest_poles_equal_the_full_models_at_18_substructures(db):
    plan = load_plan("v18", sequences=db.sequence)
    models = [db.load_model(s.type_name) for s in plan.stages]
    full = linearize_stage(plan, db.load_model, 18, "open", dense=False)
    reduced = linearize_stage(plan, db.load_model, 18, "open", modes=12)
    p_full, p_reduced = model_poles(full, 8), model_poles(reduced, 8)
    assert not p_full.all_poles  # the sparse shift-invert path
    # The full model's shift-invert poles carry the factor's rounding (about ε κ(K) ≈ 2e-8 here);
    # the reduced model's come from Rayleigh quotients free of cancellation.
    np.testing.assert_allclose(p_reduced.poles[:8], p_full.poles[:8], rtol=5e-8)
    # Independently: C = β K, so each mode's pole is ω (-ζ ± i sqrt(1 - ζ²)) with ζ = β ω / 2,
    # ω from lss modes.
    omega = 2 * np.pi * natural_frequencies(models, 8)
    zeta = models[0].parameters["damping_beta"] * omega / 2
    expected = omega * (-zeta + 1j * np.sqrt(1 - zeta**2))
    np.testing.assert_allclose(p_reduced.poles[:8], expected, rtol=1e-10)


def test_sparse_and_dense_poles_agree(db, chain_plan):
    plan = chain_plan(3, controller={"enabled": True, "law": "pd_consensus"})
    structure = build_structure([db.load_model("truss_bay13")] * 3)
    gain = output_feedback_gain(plan_laws(plan, 3))
    dense = model_poles(linearize_structure(structure, plan.loads, gain, dense=True), 6)
    sparse_model = linearize_structure(structure, plan.loads, gain, dense=False)
    from lss_core.linear import poles

    limit, poles.DENSE_POLE_LIMIT = poles.DENSE_POLE_LIMIT, 10
    try:
        sparse = model_poles(sparse_model, 6)
    finally:
        poles.DENSE_POLE_LIMIT = limit
    assert dense.all_poles and not sparse.all_poles
    np.testing.assert_allclose(sparse.poles[:6], dense.poles[:6], rtol=1e-9)


def test_gains_that_make_a_stage_unstable_are_reported_unstable_and_simulate_grows_at_that_rate(db, chain_plan):
    # Velocity coordination on the first substructure only: not colocated, not symmetric. u_max
    # out of the way: clipping would make the loop nonlinear and slow the growth.
    gains = {"first.kcd": 1000.0, "middle.kcd": 0.0, "last.kcd": 0.0, "kp": 0.0, "kd": 0.0, "kc": 0.0}
    controller = {"enabled": True, "law": "pd_consensus", "params": gains, "u_max": 1e6}
    plan = chain_plan(3, controller=controller, t_end=16.0)
    poles = model_poles(linearize_stage(plan, db.load_model, 3, "closed"), 6)
    assert not poles.stable and poles.max_real_part > 0.1
    y, _, _ = _sim_y(plan, db, 0.01)
    envelope = np.abs(y).max(axis=1)
    # The last 4 s: the fastest-growing mode dominates; |y| grows as e^{Re λ t}.
    rate = np.log(envelope[-100:].max() / envelope[1101:1201].max()) / 4.0
    assert rate == pytest.approx(poles.max_real_part, rel=0.1)

    stable = chain_plan(3, controller={"enabled": True, "law": "pd_consensus"}, t_end=12.0)
    assert model_poles(linearize_stage(stable, db.load_model, 3, "closed"), 6).stable
