"""Generalized-α on the MDMA model, block by block (the fast path).

The saddle-point iteration matrix ``[[Ŝ, Φᵀ], [Φ, 0]]`` with block-diagonal
``Ŝ = blkdiag(Ŝ_1 … Ŝ_N)`` is factored incrementally by block elimination
(:mod:`lss_core.dynamics.block_factor`):

* ``Ŝ_s⁻¹``, ``W_s = Ŝ_s⁻¹ [E_rootᵀ E_tipᵀ]`` and the folded right-hand-side
  operators once per substructure *type*, shared by every block of it;
* the Schur complement ``G = Φ Ŝ⁻¹ Φᵀ`` (block tridiagonal) as a banded
  Cholesky factor, to which each append adds one block row.

A step is then one matrix product per type group for ``z = Ŝ⁻¹ r`` (the
right-hand side r is folded into a precomputed d x d operator, or d x 3d
acting on [a, v, q] side by side, on every block at once), one gather for
Φ z, one banded Cholesky solve of the size of Φ's rows (Σ_j m_j, 3 per root
node of each substructure: 12 N for a chain of trusses) and one batched
product per group for the multiplier correction: no Python loop over DOF,
elements or substructures, and no dense object of that size squared.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from lss_core import defaults
from lss_core.dynamics.assembly import MDMAStructure
from lss_core.dynamics.block_factor import BlockLayout, BlockSaddleFactor
from lss_core.dynamics.generalized_alpha import GeneralizedAlphaStepper
from lss_core.dynamics.substructure import SubstructureModel
from lss_core.elements.base import Attachment
from lss_core.elements.registry import element_kind

#: Frames that take external z forces, in the column order of ``forces``.
INPUT_FRAMES = ("actuator", "tip")


@dataclass(frozen=True)
class StepOperators:
    """Right-hand-side operators of one type, folded with A_s⁻¹ (shared by its blocks).

    ``kind`` "stiffness_proportional" (C̄ = β K̄): ``op`` is d x d; "general":
    ``op`` is (3d or 2d) x d acting on [a, v, q] or [v, q] side by side.
    ``inputs`` (2, d) maps a block's [actuator, tip] forces (N) to A_s⁻¹ B̄ f.
    """

    kind: str
    inputs: np.ndarray
    op: np.ndarray
    beta: float = 0.0
    w_ratio: float = 0.0
    inv_w_m: float = 0.0


def frame_force_vectors(model: SubstructureModel) -> np.ndarray:
    """B̄ columns: a unit total z force spread over each input frame, (d, n_inputs)."""
    b = np.zeros((model.n_dof, len(INPUT_FRAMES)))
    for j, frame in enumerate(INPUT_FRAMES):
        dofs = model.frame_dofs(frame, model.z_component)
        b[dofs, j] = 1.0 / len(dofs)
    return b


def stiffness_proportional_beta(model: SubstructureModel):
    """β with C̄ = β K̄ (to 1e-12 of |C̄|), or None.

    β comes from the type's stored parameter ``damping_beta``; the stored
    matrices decide whether it holds. (Mass-proportional damping would depend
    on the mass kind chosen per structure: those types take the general path.)
    """
    beta = model.parameters.get("damping_beta")
    if beta is None or model.parameters.get("damping_alpha", 0.0):
        return None
    c = model.damping
    diff = c - beta * model.stiffness
    mismatch = abs(diff).max() if diff.nnz else 0.0
    scale = abs(c).max() if c.nnz else 1.0
    return float(beta) if mismatch <= 1e-12 * scale else None


def attachment_state(rows, prev, block, q, v):
    """State (q, v), each (n_nodes, 3), of ``block`` attached now to ``prev`` (docs/model.md sections 5.8, 8).

    The new block's kind decides (:meth:`ElementKind.attachment_state
    <lss_core.elements.base.ElementKind.attachment_state>`): a truss moves
    rigidly with the previous tip frame; a panel takes its root DOF from the
    joint ``rows`` (``ConstraintBlock``; J q_tip(prev), exactly) and the rest
    from the plate's rigid motion fitted to them.
    """
    tip = prev.global_frame_dofs("tip")

    def root_values():
        # Row r: Σ c q[d] over the tip terms - q_root[r] = 0, so q_root[r] = Σ c q[d].
        tip_terms, tip_coeffs = rows.dofs[:, :-1], rows.coeffs[:, :-1]
        return (q[tip_terms] * tip_coeffs).sum(axis=1), (v[tip_terms] * tip_coeffs).sum(axis=1)

    attach = Attachment(
        new_xyz=block.global_node_xyz(),
        root_nodes=block.model.frames["root"],
        tip_xyz=prev.global_node_xyz()[list(prev.model.frames["tip"])],
        tip_q=q[tip],
        tip_v=v[tip],
        root_values=root_values,
    )
    return element_kind(block.model.kind).attachment_state(attach)


class MDMAIntegrator(GeneralizedAlphaStepper):
    """Generalized-α on an :class:`MDMAStructure`, growing with it.

    Parameters
    ----------
    structure : MDMAStructure
        The model; :meth:`append` grows it while the run goes on.
    h : float
        Step size, s.
    rho_inf : float
        Spectral radius at infinity.

    ``forces`` passed to :meth:`step` and :meth:`initialize` has shape
    (N, 2): total z force on each substructure's actuator frame and on its
    tip frame, N (as applied; the control force is -U).

    For types with stiffness-proportional damping C̄ = β K̄ the right-hand
    side is folded into one d x d product per step, using
    ``Ŝ⁻¹ M̄ = (I - w Ŝ⁻¹ K̄) / w_M`` with ``Ŝ = w_M M̄ + w K̄``; other types
    use a d x 3d operator on [a, v, q].
    """

    def __init__(self, structure: MDMAStructure, h: float = defaults.H, rho_inf: float = defaults.RHO_INF) -> None:
        super().__init__(h, rho_inf)
        self.structure = structure
        n = structure.n_dof
        self.q = np.zeros(n)
        self.v = np.zeros(n)
        self.a = np.zeros(n)
        self.lam = np.zeros(structure.n_multipliers)
        self.layout = BlockLayout(structure)
        self._factor()

    def set_step(self, h: float | None = None, rho_inf: float | None = None) -> None:
        """Change h (s) or ρ∞: the whole structure is refactored once, the state kept."""
        state = (self.q, self.v, self.a, self.lam)
        GeneralizedAlphaStepper.__init__(
            self, self.h if h is None else h, self.params.rho_inf if rho_inf is None else rho_inf, self.step_index
        )
        self.q, self.v, self.a, self.lam = state
        self._factor()

    def _factor(self) -> None:
        """Factor the step's and the consistent-acceleration matrices from scratch.

        Both factors are built by the same block-row extensions an append
        performs, so a structure built at once and one grown stage by stage
        hold the same factor.
        """
        kind = self.structure.mass_kind
        w_mass, w_damp, w_stiff = self.iteration_matrix_weights()
        alpha_m, c_va, c_qv, c_qa = self.residual_weights()

        def s_hat(model):
            return (w_mass * model.mass_matrix(kind) + w_damp * model.damping + w_stiff * model.stiffness).toarray()

        def step_extra(model, ops):
            inputs = frame_force_vectors(model).T @ ops.a_inv
            beta_r = stiffness_proportional_beta(model)
            if beta_r is not None:
                w = w_damp * beta_r + w_stiff
                s_inv_k = ops.a_inv @ model.stiffness.toarray()
                # With Ŝ = w_M M̄ + w K̄: Ŝ⁻¹ (M̄ x + K̄ y) = x / w_M + Ŝ⁻¹ K̄ (y - (w / w_M) x),
                # x = αm a (the mass part of the known right-hand side), y = Q̃ + β Ṽ (the stiffness part).
                return StepOperators("stiffness_proportional", inputs, s_inv_k.T.copy(), beta_r, w / w_mass, 1 / w_mass)
            mm, cc, kk = (model.mass_matrix(kind).toarray(), model.damping.toarray(), model.stiffness.toarray())
            op = np.vstack([alpha_m * mm + c_va * cc + c_qa * kk, cc + c_qv * kk, kk]) @ ops.a_inv
            return StepOperators("general", inputs, op)

        def accel_extra(model, ops):
            inputs = frame_force_vectors(model).T @ ops.a_inv
            beta_r = stiffness_proportional_beta(model)
            if beta_r is not None:
                # F - C̄ v - K̄ q = F - K̄ (q + β v): one d x d product instead of two.
                return StepOperators("stiffness_proportional", inputs, model.stiffness.toarray() @ ops.a_inv, beta_r)
            op = np.vstack([model.damping.toarray(), model.stiffness.toarray()]) @ ops.a_inv
            return StepOperators("general", inputs, op)

        self._step_factor = BlockSaddleFactor(self.layout, s_hat, step_extra)
        self._accel_factor = BlockSaddleFactor(self.layout, lambda m: m.mass_matrix(kind).toarray(), accel_extra)
        self._inv_beta_h2 = 1.0 / (self.params.beta * self.h * self.h)
        self._coeffs = (alpha_m, c_va, c_qv, c_qa)
        self._pred_n = -1  # step coefficients are rebuilt at the next step (they depend on the groups)

    @property
    def step_factor(self) -> BlockSaddleFactor:
        """The factor of the step's iteration matrix ``[[Ŝ, Φᵀ/(βh²)], [Φ, 0]]``."""
        return self._step_factor

    @property
    def accel_factor(self) -> BlockSaddleFactor:
        """The factor of the consistent-acceleration matrix ``[[M, Φᵀ], [Φ, 0]]``."""
        return self._accel_factor

    # -- the state, stored as one (3, n_dof) array [q; v; a] --------------------------------
    # A step's predictor and updates are then a few products of that stack with 3 x 3
    # coefficient matrices, not a dozen passes over separate vectors (at N = 18 each
    # NumPy call costs about as much as the arithmetic it does).
    # The stack lives in the first 3 rows of a (5, capacity) buffer: the step writes its
    # 5-row product into a fresh buffer of the same capacity, and an append fills spare
    # columns in place (a copy only when the capacity doubles), so attaching stage N does
    # not copy the state of the N - 1 before it.
    def _set_state_row(self, row: int, value) -> None:
        value = np.asarray(value, dtype=np.float64).reshape(-1)
        x = self.__dict__.get("_x")
        if x is None or x.shape[1] != value.size:
            buf = np.zeros((5, max(16, value.size)))
            if x is not None:
                m = min(x.shape[1], value.size)
                buf[:3, :m] = x[:, :m]
            self._buf, self._x = buf, buf[:3, : value.size]
        self._x[row] = value
        self._ahead = None  # a prediction of the state before is no longer this state's

    def _grow_state(self, new: np.ndarray) -> None:
        """Append columns (3, k) to the state stack; amortised O(k)."""
        n, k = self._x.shape[1], new.shape[1]
        buf = self._buf
        if n + k > buf.shape[1] or self._x.base is not buf:
            cap = max(buf.shape[1], 16)
            while cap < n + k:
                cap *= 2
            grown = np.empty((5, cap))
            grown[:3, :n] = self._x
            self._buf = buf = grown
        buf[:3, n : n + k] = new
        self._x = buf[:3, : n + k]
        self._ahead = None

    q = property(lambda self: self._x[0], lambda self, v: self._set_state_row(0, v), doc="q, (n_dof,), m")
    v = property(lambda self: self._x[1], lambda self, v: self._set_state_row(1, v), doc="q̇, (n_dof,), m/s")
    a = property(lambda self: self._x[2], lambda self, v: self._set_state_row(2, v), doc="q̈, (n_dof,), m/s²")

    def _step_coefficients(self) -> None:
        """The 3 x 3 / 5 x 3 matrices acting on [q; v; a] in :meth:`step`."""
        p, h = self.params, self.h
        alpha_m, c_va, c_qv, c_qa = self._coeffs
        rows = [
            [1.0, h, h * h * (0.5 - p.beta)],  # q̂
            [0.0, 1.0, h * (1.0 - p.gamma)],  # v̂
            [self._inv_beta_h2, self._inv_beta_h2 * h, self._inv_beta_h2 * h * h * (0.5 - p.beta)],  # q̂ / (β h²)
        ]
        self._fused = None
        groups = self.layout.groups
        if len(groups) == 1 and groups[0].sl == slice(0, self.layout.n_dof):
            op = self._step_factor.type_ops[id(groups[0].model)].extra
            if op.kind == "stiffness_proportional":
                # Ŝ⁻¹ r = f_in - a αm / w_M - Ŝ⁻¹ K̄ (y - (w / w_M) αm a), y = q + c_qv v + c_qa a + β (v + c_va a):
                # collected per state vector, y' = q + c1 v + c2 a feeds the one GEMM.
                c1 = c_qv + op.beta
                c2 = c_qa + op.beta * c_va - op.w_ratio * alpha_m
                rows += [[1.0, c1, c2], [0.0, 0.0, -op.inv_w_m * alpha_m]]
                self._fused = op
                self._fused_shape = (len(self.structure.blocks), groups[0].model.n_dof)
        self._pred = np.array(rows)
        self._upd = np.array([[p.beta * h * h], [p.gamma * h]])
        self._lam_c = (1.0 / (1.0 - p.alpha_f), p.alpha_f / (1.0 - p.alpha_f))

    def predict(self) -> None:
        """Compute the part of the next :meth:`step` that does not depend on its forces, ahead of it: the
        predictor product and (one stiffness-proportional type) the stiffness GEMM of the right-hand side,
        most of a step at N = 1000 (the plant does it while it waits for the step's commands). The next
        :meth:`step` takes them if the state is still the one they were computed from (no write to q, v or a
        and no append since), else computes them itself; either way the same operations on the same values,
        bit for bit."""
        if self._pred_n != self.layout.n_dof:
            self._step_coefficients()
            self._pred_n = self.layout.n_dof
        buf, r = self._predictor()
        stiff = None
        if self._fused is not None:
            stiff = r[3].reshape(self._fused_shape) @ self._fused.op
        self._ahead = (self._x, self.layout.n_dof, buf, r, stiff)

    def _predictor(self):
        """(buf, r): a fresh (5, capacity) buffer and its rows r = P [q; v; a] (q̂, v̂, q̂/(βh²) [, y', -αm a / w_M])."""
        buf = np.empty((5, self._buf.shape[1]))  # fresh: arrays handed out before the step stay valid
        r = buf[: self._pred.shape[0], : self._x.shape[1]]
        if self._fused is None:
            np.matmul(self._pred, self._x, out=r)
        else:
            # The fifth row is a multiple of a alone: one product per value instead of a fifth row of the
            # matrix product (OpenBLAS takes 1.07 ms for the 5 x 3 product at N = 1000, 0.60 ms for 4 x 3).
            np.matmul(self._pred[:4], self._x, out=r[:4])
            np.multiply(self._x[2], self._pred[4, 2], out=r[4])
        return buf, r

    def step(self, forces) -> None:
        """Advance one step with the zero-order-held ``forces`` (N, 2), N.

        The scheme of :class:`GeneralizedAlphaStepper`; the predictor, the
        constraint offset and (one stiffness-proportional type) the folded
        right-hand side come from one product of a coefficient matrix with
        the state stack [q; v; a] (computed ahead by :meth:`predict`, if it
        was called for this state).
        """
        ahead, self._ahead = self.__dict__.get("_ahead"), None
        if self._pred_n != self.layout.n_dof:
            self._step_coefficients()
            self._pred_n = self.layout.n_dof
            ahead = None  # computed with other coefficients
        if ahead is not None and ahead[0] is self._x and ahead[1] == self.layout.n_dof:
            _, _, buf, r, stiff = ahead
        else:
            (buf, r), stiff = self._predictor(), None
        forces = np.asarray(forces, dtype=np.float64)
        op = self._fused
        if op is not None:
            shape = self._fused_shape
            zg = r[4].reshape(shape)
            zg += forces @ op.inputs
            zg -= stiff if stiff is not None else r[3].reshape(shape) @ op.op
            z = r[4]
        else:
            z = self._rhs_by_group(forces)
        a_new, lam_alpha = self._step_factor.constrain(z, r[2])
        x = r[:3]
        x[:2] += self._upd * a_new  # q = q̂ + β h² a', v = v̂ + γ h a'
        x[2] = a_new
        self._buf, self._x = buf, x
        c_new, c_old = self._lam_c
        self.lam = c_new * lam_alpha - c_old * self.lam
        self.step_index += 1

    def _rhs_by_group(self, forces) -> np.ndarray:
        """z = Ŝ⁻¹ r block by block, one GEMM per type group (any mix of types), (n_dof,)."""
        alpha_m, c_va, c_qv, c_qa = self._coeffs
        z = np.empty(self.layout.n_dof)
        factor = self._step_factor
        for grp in self.layout.groups:
            op = factor.type_ops[id(grp.model)].extra
            a, v, q = grp.gather(self.a), grp.gather(self.v), grp.gather(self.q)
            f_in = forces[grp.members] @ op.inputs
            if op.kind == "stiffness_proportional":
                c1 = c_qv + op.beta
                c2 = c_qa + op.beta * c_va - op.w_ratio * alpha_m
                y = c1 * v
                y += q
                y += c2 * a
                zg = (-op.inv_w_m * alpha_m) * a
                zg += f_in
                zg -= y @ op.op
            else:
                zg = f_in - np.concatenate([a, v, q], axis=1) @ op.op
            grp.scatter(z, zg)
        return z

    def _solve_step(self, q_hat, v_hat, forces):
        """(a', λ_α) of the step from the predictor (the base-class interface; :meth:`step` inlines it)."""
        z = self._rhs_by_group(np.asarray(forces, dtype=np.float64))
        return self._step_factor.constrain(z, q_hat * self._inv_beta_h2)

    def _consistent_acceleration(self, forces):
        forces = np.asarray(forces, dtype=np.float64)
        z = np.empty(self.layout.n_dof)
        factor = self._accel_factor
        for grp in self.layout.groups:
            op = factor.type_ops[id(grp.model)].extra
            v, q = grp.gather(self.v), grp.gather(self.q)
            if op.kind == "stiffness_proportional":
                zg = forces[grp.members] @ op.inputs - (q + op.beta * v) @ op.op
            else:
                zg = forces[grp.members] @ op.inputs - np.concatenate([v, q], axis=1) @ op.op
            grp.scatter(z, zg)
        return factor.constrain(z)

    def append(self, model: SubstructureModel, timings: dict | None = None) -> None:
        """Attach a substructure at the tip now (rigidly moved, docs/model.md section 5).

        Cost independent of N: one block and one constraint row per root-frame
        DOF in the structure (12 for a truss), one block row in each factor (per-type operators are
        reused; a new type computes its own once). Call :meth:`initialize`
        with the new stage's forces afterwards: it makes the accelerations and
        multipliers consistent again (that one is a full solve, O(N)).

        ``timings``, if given, receives the wall seconds of each part:
        ``block``, ``constraint_rows``, ``state`` (the rigid attachment and the
        grown state vectors), ``factor_extension`` (index data and both factors).
        """
        clock = time.perf_counter
        t0 = clock()
        prev = self.structure.blocks[-1]
        block = self.structure.add_block(model)
        t1 = clock()
        self.structure.add_interface_rows(block)
        t2 = clock()
        q_new, v_new = attachment_state(self.structure.constraints.blocks[-1], prev, block, self.q, self.v)
        # One copy of the state stack; a of the new block is a placeholder until initialize().
        new = np.zeros((3, model.n_dof))
        new[0], new[1] = q_new.ravel(), v_new.ravel()
        self._grow_state(new)
        self.lam = np.concatenate([self.lam, np.zeros(self.structure.n_multipliers - self.lam.size)])
        t3 = clock()
        self.layout.sync()
        self._step_factor.extend()
        self._accel_factor.extend()
        t4 = clock()
        if timings is not None:
            timings.update(block=t1 - t0, constraint_rows=t2 - t1, state=t3 - t2, factor_extension=t4 - t3)

    # -- outputs ----------------------------------------------------------------
    def frame_z_dofs(self, frame: str) -> np.ndarray:
        """Global z DOF of ``frame`` per substructure, (N, n_frame_nodes)."""
        return self.structure.frame_z_dofs(frame)

    def frame_z_dof_lists(self, frame: str) -> list:
        """Global z DOF of ``frame``, one array per substructure (frames of any size)."""
        return self.structure.frame_z_dof_lists(frame)

    def constraint_residuals(self):
        """(‖Φ q‖, ‖Φ q̇‖), m and m/s."""
        return (
            float(np.linalg.norm(self.layout.phi_times(self.q))),
            float(np.linalg.norm(self.layout.phi_times(self.v))),
        )
