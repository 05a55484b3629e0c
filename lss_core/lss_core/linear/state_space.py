"""The constrained structure of one stage as a first-order state-space model.

The stage's DAE (docs/model.md, Eq. 12)

    M q̈ + C q̇ + K q + Φᵀ λ = -F_a U + F_w w,     Φ q = 0

is written in independent coordinates z with q = T z, T a basis of Φ's null
space (the slave elimination of :meth:`ConstraintSet.null_space_basis`), so
that the model is exactly the DAE's dynamics with λ eliminated:

    M_r z̈ + C_r ż + K_r z = B_r U + E_r w,   M_r = Tᵀ M T (C_r, K_r alike),
    B_r = -Tᵀ F_a,  E_r = Tᵀ F_w.

State x = [z; ż] (m, m/s), inputs U_i (N, the actuator force of each
substructure, applied as -U_i as in section 4), disturbances w_j (N, the
total force of each plan load on its frames), outputs [y_1..y_N, ẏ_1..ẏ_N]
(m, m/s; the sensor-frame centroids). Then

    ẋ = A x + B U + E w,   y = C x + D U   (D = 0).

With ``modes=M`` the model is reduced to the lowest M modes ψ of
(K_r, M_r), mass-normalised: x = [η; η̇], A = [[0, I], [-Ω², -Ψᵀ C_r Ψ]]
(the plan's damping, projected). Every mode is checked (relative residual
and eigenvalue against its Rayleigh quotient) and a model whose modes fail
the check is refused rather than returned.

A full model of a large stage stays sparse, in descriptor form
``mass @ ẋ = A x + B U + E w`` with ``mass = blkdiag(I, M_r)``.

``loop="closed"`` closes the plan's linear laws as static output feedback
U = G y (Eq. 23, :mod:`lss_core.linear.feedback`): A becomes A + B G C; B is
kept, so U = G y + v with v an extra input. The clipping to ``u_max`` is not
part of the linear model.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from lss_core.dynamics.assembly import MDMAStructure, build_structure
from lss_core.dynamics.substructure import SubstructureModel
from lss_core.linear.feedback import output_feedback_gain, plan_laws
from lss_core.plan import LoadSpec, Plan

#: Independent DOF up to which the full model is dense standard form (A about 128 MB at the limit).
DENSE_DOF_LIMIT = 2000
#: Independent DOF up to which the modal reduction uses the dense symmetric solver.
DENSE_MODES_LIMIT = 2500
#: Largest relative residual ‖K ψ - ω² M ψ‖ / ‖K ψ‖ and relative gap between an eigenvalue and the
#: Rayleigh quotient of its mode that a retained mode may have.
MODE_TOLERANCE = 1e-8

#: Most steps of subspace inverse iteration after the first solve, and the relative change of
#: the Ritz values at which they stop (see :func:`lowest_modes`).
#: 1e-9 is a decade below :data:`MODE_TOLERANCE` and above the rounding noise of the Ritz values of
#: a nearly double pair (the lateral and vertical bending of a square truss, ~5e-10 at N = 1000).
MAX_INVERSE_ITERATIONS = 12
ITERATION_TOLERANCE = 1e-9
#: Least number of guard vectors iterated beside the requested modes.
GUARD_VECTORS = 8
#: Margin on the rounding bound of a mode's residual (see :func:`lowest_modes`).
FLOOR_MARGIN = 4.0

LOOPS = ("open", "closed")


class ModalConvergenceError(ValueError):
    """The eigensolver's lowest modes of a stage fail the residual check."""


@dataclass
class StateSpaceModel:
    """ẋ = A x + B u + E w, y = C x + D u of one stage (``mass @ ẋ`` in descriptor form).

    Attributes
    ----------
    a : ndarray or sparse, shape (n_x, n_x)
    b : shape (n_x, n_u)
        Inputs: the actuator force U_i of every substructure, N.
    c : shape (n_y, n_x)
        Outputs: y_i (m) then ẏ_i (m/s) of every substructure.
    d : ndarray, shape (n_y, n_u)
        Zero: no feed-through.
    e : shape (n_x, n_w)
        Disturbances: the total force w_j of each plan load, N.
    mass : sparse, shape (n_x, n_x), or None
        The descriptor matrix blkdiag(I, M_r) of a sparse full model; None in standard form.
    state_names, input_names, output_names, disturbance_names : tuple of str
    stage : int
        Substructures present (the plan's first ``stage`` stages).
    loop : str
        ``"open"`` or ``"closed"``.
    coordinates : str
        ``"independent"`` (z, the null space of Φ) or ``"modal"`` (the lowest modes).
    frequencies_hz : ndarray, shape (M,)
        Modal models: the undamped frequency of each retained mode, Hz.
    mode_residuals : ndarray, shape (M,)
        Modal models: each retained mode's relative residual ‖K ψ - ω² M ψ‖ / ‖K ψ‖.
    mode_changes : ndarray, shape (M,)
        Modal models: each retained eigenvalue's relative change in the last inverse iteration.
    gain : ndarray, shape (n_u, n_y), or None
        Closed loop: the output-feedback gain G (U = G y).
    """

    a: object
    b: object
    c: object
    d: np.ndarray
    e: object
    state_names: tuple
    input_names: tuple
    output_names: tuple
    disturbance_names: tuple
    stage: int
    loop: str
    coordinates: str
    plan: str = ""
    mass: object = None
    frequencies_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))
    mode_residuals: np.ndarray = field(default_factory=lambda: np.zeros(0))
    mode_changes: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gain: np.ndarray | None = None
    disturbance_descriptions: tuple = ()

    @property
    def n_states(self) -> int:
        return self.a.shape[0]

    @property
    def is_sparse(self) -> bool:
        return sp.issparse(self.a)

    def dense(self) -> StateSpaceModel:
        """This model in dense standard form (a sparse descriptor model solved for ẋ)."""
        if not self.is_sparse and self.mass is None:
            return self
        arrays = {k: _dense(getattr(self, k)) for k in ("a", "b", "c", "e")}
        if self.mass is not None:
            lu = la.lu_factor(_dense(self.mass))
            for k in ("a", "b", "e"):
                arrays[k] = la.lu_solve(lu, arrays[k])
        return StateSpaceModel(**{**self.__dict__, **arrays, "mass": None})


def _dense(m) -> np.ndarray:
    return m.toarray() if sp.issparse(m) else np.asarray(m)


@dataclass
class StageMatrices:
    """The stage's reduced second-order matrices and input/output maps (independent coordinates z)."""

    mass: sp.csr_matrix  # M_r (n, n), kg
    damping: sp.csr_matrix  # C_r, N s/m
    stiffness: sp.csr_matrix  # K_r, N/m
    actuators: sp.csr_matrix  # B_r (n, N): -Tᵀ F_a, per newton of U_i
    loads: np.ndarray  # E_r (n, n_w): Tᵀ F_w, per newton of w_j
    sensors: sp.csr_matrix  # C_y (N, n): y = C_y z
    load_descriptions: tuple
    strain: sp.csr_matrix | None = None  # S T with K_r = (S T)ᵀ (S T)


def _load_pattern(load: LoadSpec, n: int) -> np.ndarray:
    """Unit frame forces (n, 2) [actuator, tip] of ``load`` on a stage of n substructures."""
    out = np.zeros((n, 2))
    col = 0 if load.frame == "actuator" else 1
    if load.target == "every":
        out[:, col] = 1.0
    elif load.target == "newest":
        out[n - 1, col] = 1.0
    elif load.target <= n:
        out[load.target - 1, col] = 1.0
    return out


def describe_load(load: LoadSpec) -> str:
    """One line naming a plan load: its frame, target and window."""
    window = f"{load.start:g} <= t{' - t_stage' if load.each_stage else ''} <= {load.end:g} s"
    return f"{load.force:g} N on the {load.frame} frame of substructure {load.target}, {window}"


def stage_matrices(structure: MDMAStructure, loads: Sequence[LoadSpec] = ()) -> StageMatrices:
    """The reduced matrices of ``structure`` and its input/output maps, all sparse but the loads."""
    basis = structure.constraint_null_space().tocsc()
    n = structure.n_substructures

    def reduce(m):
        return (basis.T @ m @ basis).tocsr()

    actuator = structure.frame_force_matrix("actuator")
    tip = structure.frame_force_matrix("tip")
    sensors = (structure.frame_force_matrix("sensor").T @ basis).tocsr()
    strain = structure_square_root(structure)
    frames = np.zeros((basis.shape[1], len(loads)))
    for j, load in enumerate(loads):
        pattern = _load_pattern(load, n)
        frames[:, j] = basis.T @ (actuator @ pattern[:, 0] + tip @ pattern[:, 1])
    return StageMatrices(
        mass=reduce(structure.mass_matrix()),
        damping=reduce(structure.damping_matrix()),
        stiffness=reduce(structure.stiffness_matrix()),
        actuators=(-(basis.T @ actuator)).tocsr(),
        loads=frames,
        sensors=sensors,
        load_descriptions=tuple(describe_load(ld) for ld in loads),
        strain=(strain @ basis).tocsr(),
    )


def stiffness_square_root(model: SubstructureModel) -> sp.csr_matrix:
    """S with K̄ = Sᵀ S for one substructure type, from the eigendecomposition of its K̄ (any kind).

    ψᵀ K ψ = ‖S ψ‖² then loses about ε sqrt(λmax/λ) relative instead of the ε λmax/λ of the
    product with K, which for the soft, smooth lowest modes of a long structure is the difference
    between a Rayleigh quotient good to 1e-12 and one good to 1e-8. Eigenvalues of K̄ below
    1e-13 of the largest (its rigid-body modes) are taken as zero.
    """
    mu, q = la.eigh(model.stiffness.toarray())
    keep = mu > 1e-13 * mu.max()
    return sp.csr_matrix(np.sqrt(mu[keep])[:, None] * q[:, keep].T)


def structure_square_root(structure: MDMAStructure) -> sp.csr_matrix:
    """Block-diagonal S of every block (K = Sᵀ S), one factor per substructure type."""
    ops: dict[int, sp.csr_matrix] = {}
    for blk in structure.blocks:
        if id(blk.model) not in ops:
            ops[id(blk.model)] = stiffness_square_root(blk.model)
    return sp.block_diag([ops[id(b.model)] for b in structure.blocks], format="csr")


def _rayleigh_ritz(stiffness, mass, vecs, strain):
    """Ritz values (ascending) and M-orthonormal Ritz vectors of the pencil on span(vecs).

    The projected stiffness is ‖S T V‖² when ``strain`` is given (no cancellation), else Vᵀ K V.
    """
    if strain is not None:
        sv = strain @ vecs
        projected_k = sv.T @ sv
    else:
        projected_k = vecs.T @ (stiffness @ vecs)
    vals, ritz = la.eigh(projected_k, vecs.T @ (mass @ vecs))
    return vals, vecs @ ritz


def lowest_modes(stiffness, mass, count: int, strain=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The lowest ``count`` modes of (K_r, M_r): ω² (rad²/s², ascending), Ψ (n, count, Ψᵀ M Ψ = I),
    each mode's relative residual and the relative change of its eigenvalue in the last iteration.

    A first solve (dense below :data:`DENSE_MODES_LIMIT` DOF, else shift-invert Lanczos at σ = 0),
    then subspace inverse iteration with a factor of K_r and a Rayleigh-Ritz step each time, until
    the Ritz values change by at most :data:`ITERATION_TOLERANCE` (relative). With ``strain``
    (S T, K_r = (S T)ᵀ (S T), :func:`structure_square_root`) the projected stiffness is ‖S T Ψ‖²,
    free of the cancellation of Ψᵀ K Ψ: the first solve's eigenvalues of a long, soft structure
    are off by up to 1e-8 (18 stages) or more (1000), its Rayleigh quotients after the iteration
    are not. Raises :class:`ModalConvergenceError` if a mode's eigenvalue and its Rayleigh quotient
    after one more step differ by more than :data:`MODE_TOLERANCE`, or its relative residual
    exceeds both MODE_TOLERANCE and the rounding floor of K ψ.
    """
    n = stiffness.shape[0]
    if not 1 <= count <= n:
        raise ValueError(f"--modes {count}: the stage has {n} independent DOF (give 1 .. {n})")
    # The iterated block has guard vectors beyond ``count``: mode i's error shrinks by
    # λ_i / λ_(block+1) per step, so the requested modes converge even where λ_count ≈ λ_(count+1).
    block = min(n, count + max(GUARD_VECTORS, count // 5))
    if n <= DENSE_MODES_LIMIT:
        k_dense = stiffness.toarray()
        vals, vecs = la.eigh(k_dense, mass.toarray(), subset_by_index=[0, block - 1])
        factor = la.cho_factor(k_dense)

        def solve(rhs):
            return la.cho_solve(factor, rhs)

    else:
        solve = spla.splu(stiffness.tocsc()).solve
        inverse = spla.LinearOperator((n, n), matvec=solve, dtype=float)
        v0 = np.linspace(1.0, 2.0, n)
        vals, vecs = spla.eigsh(
            stiffness.tocsc(), k=min(block, n - 1), M=mass.tocsc(), sigma=0.0, OPinv=inverse, which="LM", v0=v0
        )
    for _ in range(MAX_INVERSE_ITERATIONS):
        previous = vals[:count]
        vals, vecs = _rayleigh_ritz(stiffness, mass, solve(np.asarray(mass @ vecs)), strain)
        change = np.abs(vals[:count] - previous) / np.abs(vals[:count])
        if change.max() <= ITERATION_TOLERANCE:
            break
    vals, vecs = vals[:count], vecs[:, :count]
    kv, mv = stiffness @ vecs, mass @ vecs
    k_norm = np.linalg.norm(kv, axis=0)
    residual = np.linalg.norm(kv - mv * vals, axis=0) / k_norm
    # The residual cannot be computed more exactly than K ψ - ω² M ψ itself: each entry carries a
    # rounding error up to about (entries per row) ε (Σ |K_rc| |ψ_c| + ω² Σ |M_rc| |ψ_c|), which for
    # the soft lowest modes of a long structure (‖K‖ ψ ≫ K ψ) exceeds 1e-8 of ‖K ψ‖ even for the
    # exact mode. FLOOR_MARGIN times that bound is what a converged mode may show.
    per_row = max(np.diff(stiffness.tocsr().indptr).max(), np.diff(mass.tocsr().indptr).max())
    bound = np.linalg.norm(abs(stiffness) @ np.abs(vecs) + (abs(mass) @ np.abs(vecs)) * np.abs(vals), axis=0)
    floor = FLOOR_MARGIN * per_row * np.finfo(float).eps * bound / k_norm
    bad = (residual > np.maximum(MODE_TOLERANCE, floor)) | (change > MODE_TOLERANCE)
    if bad.any():
        worst = int(np.flatnonzero(bad)[0])
        raise ModalConvergenceError(
            f"mode {worst + 1} of the lowest {count} is not converged: its eigenvalue changed by {change[worst]:.2e} "
            f"(relative) in the last inverse iteration, relative residual {residual[worst]:.2e} (rounding floor of "
            f"K psi {floor[worst]:.1e}; tolerance {MODE_TOLERANCE:g}); its frequency cannot be trusted"
        )
    return vals, vecs, residual, change


def _names(n: int, n_x: int, n_w: int, modal: bool, n_coords: int) -> dict:
    coord = "eta" if modal else "z"
    return {
        "state_names": tuple(f"{coord}_{i + 1}" for i in range(n_coords))
        + tuple(f"d{coord}_{i + 1}" for i in range(n_coords)),
        "input_names": tuple(f"U_{i + 1}" for i in range(n)),
        "output_names": tuple(f"y_{i + 1}" for i in range(n)) + tuple(f"ydot_{i + 1}" for i in range(n)),
        "disturbance_names": tuple(f"w_{j + 1}" for j in range(n_w)),
    }


def linearize_structure(
    structure: MDMAStructure,
    loads: Sequence[LoadSpec] = (),
    gain: np.ndarray | None = None,
    modes: int | None = None,
    dense: bool | None = None,
    plan_name: str = "",
) -> StateSpaceModel:
    """The state-space model of ``structure`` (see the module docstring).

    ``gain`` (N, 2N): close the loop U = gain @ [y; ẏ]. ``modes``: reduce to the lowest modes.
    ``dense``: standard dense form (default: up to :data:`DENSE_DOF_LIMIT` independent DOF; a
    modal model is always dense).
    """
    sm = stage_matrices(structure, loads)
    n = structure.n_substructures
    n_dof = sm.mass.shape[0]
    n_w = sm.loads.shape[1]
    extra: dict = {}
    if modes is not None:
        omega2, psi, residual, change = lowest_modes(sm.stiffness, sm.mass, modes, sm.strain)
        m = modes
        zeros, eye = np.zeros((m, m)), np.eye(m)
        a = np.block([[zeros, eye], [-np.diag(omega2), -(psi.T @ (sm.damping @ psi))]])
        b = np.vstack([np.zeros((m, n)), psi.T @ sm.actuators.toarray()])
        e = np.vstack([np.zeros((m, n_w)), psi.T @ sm.loads])
        cy = sm.sensors @ psi
        c = np.block([[cy, np.zeros_like(cy)], [np.zeros_like(cy), cy]])
        mass = None
        extra = {
            "frequencies_hz": np.sqrt(np.maximum(omega2, 0.0)) / (2 * np.pi),
            "mode_residuals": residual,
            "mode_changes": change,
        }
        coords, n_coords = "modal", m
    else:
        dense = n_dof <= DENSE_DOF_LIMIT if dense is None else dense
        coords, n_coords = "independent", n_dof
        cy = sm.sensors
        c = sp.bmat([[cy, None], [None, cy]], format="csr")
        if dense:
            factor = la.cho_factor(sm.mass.toarray())
            a = np.block(
                [
                    [np.zeros((n_dof, n_dof)), np.eye(n_dof)],
                    [-la.cho_solve(factor, sm.stiffness.toarray()), -la.cho_solve(factor, sm.damping.toarray())],
                ]
            )
            b = np.vstack([np.zeros((n_dof, n)), la.cho_solve(factor, sm.actuators.toarray())])
            e = np.vstack([np.zeros((n_dof, n_w)), la.cho_solve(factor, sm.loads)])
            c = c.toarray()
            mass = None
        else:
            eye = sp.identity(n_dof, format="csr")
            a = sp.bmat([[None, eye], [-sm.stiffness, -sm.damping]], format="csr")
            b = sp.bmat([[sp.csr_matrix((n_dof, n))], [sm.actuators]], format="csr")
            e = np.vstack([np.zeros((n_dof, n_w)), sm.loads])
            mass = sp.block_diag([eye, sm.mass], format="csr")
    loop = "open"
    if gain is not None:
        gain = np.asarray(gain, dtype=float)
        if gain.shape != (n, 2 * n):
            raise ValueError(f"gain has shape {gain.shape}, the stage needs ({n}, {2 * n})")
        if sp.issparse(a):
            a = (a + b @ sp.csr_matrix(gain) @ c).tocsr()
        else:
            a = a + b @ (gain @ c)
        loop = "closed"
    return StateSpaceModel(
        a=a,
        b=b,
        c=c,
        d=np.zeros((2 * n, n)),
        e=e,
        mass=mass,
        stage=n,
        loop=loop,
        coordinates=coords,
        plan=plan_name,
        gain=gain,
        disturbance_descriptions=sm.load_descriptions,
        **_names(n, 2 * n_coords, n_w, modes is not None, n_coords),
        **extra,
    )


def linearize_stage(
    plan: Plan,
    models: Callable[[str], SubstructureModel],
    stage: int,
    loop: str = "open",
    modes: int | None = None,
    dense: bool | None = None,
) -> StateSpaceModel:
    """The model of ``plan`` at stage ``stage`` (its first ``stage`` substructures, root fixed).

    ``models`` maps a type name to its :class:`SubstructureModel` (the database's
    ``load_model``). ``loop="closed"`` closes the plan's control law, which must be
    linear (:func:`lss_core.linear.feedback.output_feedback_gain`); a plan whose
    controllers are off has U = 0 in closed loop (G = 0). Scripted swaps are not applied.
    """
    if loop not in LOOPS:
        raise ValueError(f"loop {loop!r} is not one of {LOOPS}")
    if not 1 <= stage <= len(plan.stages):
        raise ValueError(f"stage {stage}: the plan has stages 1 .. {len(plan.stages)}")
    cache: dict = {}

    def model(name):
        if name not in cache:
            cache[name] = models(name)
        return cache[name]

    structure = build_structure([model(s.type_name) for s in plan.stages[:stage]], plan.mass)
    gain = None
    if loop == "closed":
        gain = output_feedback_gain(plan_laws(plan, stage)) if plan.controller.enabled else np.zeros((stage, 2 * stage))
    return linearize_structure(structure, plan.loads, gain, modes, dense, plan.name)


def load_values(loads: Sequence[LoadSpec], t: np.ndarray, stage_start: float = 0.0) -> np.ndarray:
    """w_j(t) of each load, shape (len(t), n_loads), N: the load's force inside its window, else 0.

    ``stage_start`` (s) is the stage's start time, from which an ``each_stage`` load's window counts.
    """
    t = np.asarray(t, dtype=float)
    out = np.zeros((t.size, len(loads)))
    for j, ld in enumerate(loads):
        rel = t - stage_start if ld.each_stage else t
        out[:, j] = np.where((ld.start <= rel) & (rel <= ld.end), ld.force, 0.0)
    return out


def sampled_response(model: StateSpaceModel, h: float, w: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
    """Outputs y_k (steps+1, n_y) of the model driven by w held over each step (w: (steps+1, n_w), N).

    Exact for piecewise-constant w (the zero-order hold the simulator applies): x_{k+1} = Φ x_k + Γ w_k
    with [Φ, Γ] from the matrix exponential of [[A, E], [0, 0]] h. Dense models only.
    """
    model = model.dense()
    nx, nw = model.e.shape
    aug = np.zeros((nx + nw, nx + nw))
    aug[:nx, :nx], aug[:nx, nx:] = model.a, model.e
    exp = la.expm(aug * h)
    phi, gamma = exp[:nx, :nx], exp[:nx, nx:]
    x = np.zeros(nx) if x0 is None else np.asarray(x0, dtype=float)
    out = np.empty((w.shape[0], model.c.shape[0]))
    for k in range(w.shape[0]):
        out[k] = model.c @ x
        x = phi @ x + gamma @ w[k]
    return out


def sampled_loop_response(
    model: StateSpaceModel, gain: np.ndarray, h: float, w: np.ndarray, x0: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The sampled closed loop of an open-loop ``model``: U_k = gain @ y_k held over each step.

    The simulator's convention (docs/model.md section 6): y_k sampled at t_k, U_k and w_k held
    over [t_k, t_{k+1}). Exact for that loop (matrix exponential of [[A, B, E], 0] h). Returns
    (y (steps+1, n_y), U (steps+1, n_u)). Dense models only.
    """
    model = model.dense()
    nx, nu = model.b.shape
    nw = model.e.shape[1]
    aug = np.zeros((nx + nu + nw, nx + nu + nw))
    aug[:nx, :nx], aug[:nx, nx : nx + nu], aug[:nx, nx + nu :] = model.a, model.b, model.e
    exp = la.expm(aug * h)
    phi, gamma_u, gamma_w = exp[:nx, :nx], exp[:nx, nx : nx + nu], exp[:nx, nx + nu :]
    x = np.zeros(nx) if x0 is None else np.asarray(x0, dtype=float)
    ys, us = np.empty((w.shape[0], model.c.shape[0])), np.empty((w.shape[0], nu))
    for k in range(w.shape[0]):
        ys[k] = model.c @ x
        us[k] = gain @ ys[k]
        x = phi @ x + gamma_u @ us[k] + gamma_w @ w[k]
    return ys, us
