"""Generalized-α on the MDMA model, block by block (the fast path).

The saddle-point iteration matrix ``[[Ŝ, Φᵀ], [Φ, 0]]`` with block-diagonal
``Ŝ = blkdiag(Ŝ_1 … Ŝ_N)`` is factored by block elimination:

* ``Ŝ_s⁻¹`` once per substructure *type* (dense, d x d, shared by every
  block of that type);
* ``W_s = Ŝ_s⁻¹ Φ_sᵀ`` for the (at most 24) constraint rows touching block s;
* the Schur complement ``G = Φ Ŝ⁻¹ Φᵀ`` (12N x 12N, SPD, block tridiagonal),
  Cholesky-factored.

A step is then one matrix product per type group for ``z = Ŝ⁻¹ r`` (the
right-hand side r is folded into a precomputed d x 3d operator acting on
[a, v, q] of every block at once), one sparse product with Φ, one Cholesky
solve of size 12N and one batched product for the multiplier correction:
no Python loop over DOF, elements or substructures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la

from lss_core.dynamics.assembly import MDMAStructure
from lss_core.dynamics.generalized_alpha import GeneralizedAlphaStepper
from lss_core.dynamics.rigid_attach import rigid_attachment_state
from lss_core.dynamics.substructure import SubstructureModel

#: Frames that take external z forces, in the column order of ``forces``.
INPUT_FRAMES = ("actuator", "tip")


@dataclass
class _TypeGroup:
    """Blocks sharing one SubstructureModel, with the inverse of their block A_s.

    ``dof_index`` has shape (n_g, d); ``sl`` is a slice when the group's DOF
    are contiguous (then gathers are reshapes, not copies).
    """

    model: SubstructureModel
    members: np.ndarray  # 0-based block indices, shape (n_g,)
    dof_index: np.ndarray  # (n_g, d)
    sl: slice | None
    a_inv: np.ndarray  # (d, d)
    w: np.ndarray  # (n_g, d, R): A_s⁻¹ Φ_sᵀ for the rows touching each block
    rows: np.ndarray  # (n_g, R): those rows' indices in λ (padding points at a zero slot)

    def gather(self, flat: np.ndarray) -> np.ndarray:
        if self.sl is not None:
            return flat[self.sl].reshape(self.dof_index.shape)
        return flat[self.dof_index]

    def scatter(self, flat: np.ndarray, values: np.ndarray) -> None:
        if self.sl is not None:
            flat[self.sl] = values.reshape(-1)
        else:
            flat[self.dof_index] = values


def frame_force_vectors(model: SubstructureModel) -> np.ndarray:
    """B̄ columns: a unit total z force spread over each input frame, (d, n_inputs)."""
    b = np.zeros((model.n_dof, len(INPUT_FRAMES)))
    for j, frame in enumerate(INPUT_FRAMES):
        dofs = model.frame_dofs(frame, 2)
        b[dofs, j] = 1.0 / len(dofs)
    return b


def _spd_inverse(a: np.ndarray) -> np.ndarray:
    """Inverse of a symmetric positive definite matrix via Cholesky, symmetrised."""
    c = la.cho_factor(a, lower=True)
    inv = la.cho_solve(c, np.eye(a.shape[0]))
    return 0.5 * (inv + inv.T)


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


class BlockSaddleFactor:
    """Block elimination of ``[[A, Φᵀ], [Φ, 0]]`` with A = blkdiag(A_s).

    ``A_s⁻¹`` is formed once per type, ``W_s = A_s⁻¹ Φ_sᵀ`` per block and the
    inverse of the Schur complement ``G = Φ A⁻¹ Φᵀ`` (SPD, 12N x 12N) once.

    Parameters
    ----------
    structure : MDMAStructure
    block_matrix : callable(model) -> ndarray (d, d)
        A_s of a type (symmetric positive definite).
    """

    def __init__(self, structure: MDMAStructure, block_matrix) -> None:
        self.n_dof = structure.n_dof
        phi = structure.constraint_matrix().tocsr()
        self.phi = phi
        n_rows = phi.shape[0]
        # Φ g as a gather: each row is Σ_j coeff[r, j] g[dofs[r, j]] (padding: coeff 0).
        width = max((b.dofs.shape[1] for b in structure.constraints.blocks), default=1)
        self._phi_dofs = np.zeros((n_rows, width), dtype=np.int64)
        self._phi_coeffs = np.zeros((n_rows, width))
        for blk in structure.constraints.blocks:
            r = slice(blk.row_offset, blk.row_offset + blk.n_rows)
            self._phi_dofs[r, : blk.dofs.shape[1]] = blk.dofs
            self._phi_coeffs[r, : blk.dofs.shape[1]] = blk.coeffs
        self._mu_ext = np.zeros(n_rows + 1)
        phi_csc = phi.tocsc()
        block_rows = [np.unique(phi_csc[:, b.dofs].tocoo().row) for b in structure.blocks]
        by_model = {}
        for i, b in enumerate(structure.blocks):
            by_model.setdefault(id(b.model), []).append(i)
        schur = np.zeros((n_rows + 1, n_rows + 1))
        self.groups: list[_TypeGroup] = []
        for members in by_model.values():
            model = structure.blocks[members[0]].model
            d = model.n_dof
            a_inv = _spd_inverse(block_matrix(model))
            width = max(len(block_rows[i]) for i in members)
            rows = np.full((len(members), width), n_rows, dtype=np.int64)
            w = np.zeros((len(members), d, width))
            for g, i in enumerate(members):
                r = block_rows[i]
                rows[g, : len(r)] = r
                phi_s = np.zeros((width, d))
                phi_s[: len(r)] = phi[r][:, structure.blocks[i].dofs].toarray()
                w[g] = a_inv @ phi_s.T
                schur[np.ix_(rows[g], rows[g])] += phi_s @ w[g]
            dof_index = np.vstack(
                [np.arange(structure.blocks[i].dofs.start, structure.blocks[i].dofs.stop) for i in members]
            )
            first = int(dof_index[0, 0])
            contiguous = np.array_equal(dof_index.ravel(), np.arange(first, first + dof_index.size))
            sl = slice(first, first + dof_index.size) if contiguous else None
            self.groups.append(_TypeGroup(model, np.array(members), dof_index, sl, a_inv, w, rows))
        self.schur_inverse = _spd_inverse(schur[:n_rows, :n_rows]) if n_rows else np.zeros((0, 0))

    def constrain(self, z: np.ndarray, offset: np.ndarray | None = None):
        """Turn z = A⁻¹ r into the solution x of the saddle-point system, in place.

        Returns ``(x, μ)`` with ``A x + Φᵀ μ = r`` and ``Φ x = -Φ offset``
        (``offset`` None: ``Φ x = 0``).
        """
        g = z if offset is None else z + offset
        mu = self.schur_inverse @ (self._phi_coeffs * g[self._phi_dofs]).sum(axis=1)
        mu_ext = self._mu_ext
        mu_ext[:-1] = mu
        for grp in self.groups:
            corr = np.matmul(grp.w, mu_ext[grp.rows][:, :, None])[:, :, 0]
            grp.scatter(z, grp.gather(z) - corr)
        return z, mu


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

    def __init__(self, structure: MDMAStructure, h: float = 0.01, rho_inf: float = 0.9) -> None:
        super().__init__(h, rho_inf)
        self.structure = structure
        n = structure.n_dof
        self.q = np.zeros(n)
        self.v = np.zeros(n)
        self.a = np.zeros(n)
        self.lam = np.zeros(structure.n_multipliers)
        self._factor()

    def _factor(self) -> None:
        """Factor the step's iteration matrix and the consistent-acceleration one."""
        kind = self.structure.mass_kind
        w_mass, w_damp, w_stiff = self.iteration_matrix_weights()
        alpha_m, c_va, c_qv, c_qa = self.residual_weights()

        def s_hat(model):
            return (w_mass * model.mass_matrix(kind) + w_damp * model.damping + w_stiff * model.stiffness).toarray()

        self._step_factor = BlockSaddleFactor(self.structure, s_hat)
        self._accel_factor = BlockSaddleFactor(self.structure, lambda m: m.mass_matrix(kind).toarray())
        self._step_ops = []
        for grp in self._step_factor.groups:
            m = grp.model
            inputs = frame_force_vectors(m).T @ grp.a_inv
            beta_r = stiffness_proportional_beta(m)
            if beta_r is not None:
                w = w_damp * beta_r + w_stiff
                s_inv_k = grp.a_inv @ m.stiffness.toarray()
                # With Ŝ = w_M M̄ + w K̄: Ŝ⁻¹ (M̄ x + K̄ y) = x / w_M + Ŝ⁻¹ K̄ (y - (w / w_M) x),
                # x = αm a (the mass part of the known right-hand side), y = Q̃ + β Ṽ (the stiffness part).
                self._step_ops.append(
                    ("stiffness_proportional", inputs, s_inv_k.T.copy(), beta_r, w / w_mass, 1.0 / w_mass)
                )
            else:
                mm, cc, kk = (m.mass_matrix(kind).toarray(), m.damping.toarray(), m.stiffness.toarray())
                op = np.vstack([alpha_m * mm + c_va * cc + c_qa * kk, cc + c_qv * kk, kk]) @ grp.a_inv
                self._step_ops.append(("general", inputs, op))
        self._accel_ops = []
        for grp in self._accel_factor.groups:
            m = grp.model
            op = np.vstack([m.damping.toarray(), m.stiffness.toarray()]) @ grp.a_inv
            self._accel_ops.append((frame_force_vectors(m).T @ grp.a_inv, op))
        self._inv_beta_h2 = 1.0 / (self.params.beta * self.h * self.h)
        self._coeffs = (alpha_m, c_va, c_qv, c_qa)

    def _solve_step(self, q_hat, v_hat, forces):
        forces = np.asarray(forces, dtype=np.float64)
        alpha_m, c_va, c_qv, c_qa = self._coeffs
        z = np.empty(self._step_factor.n_dof)
        for grp, op in zip(self._step_factor.groups, self._step_ops):
            a, v, q = grp.gather(self.a), grp.gather(self.v), grp.gather(self.q)
            if op[0] == "stiffness_proportional":
                _, inputs, s_inv_k_t, beta_r, w_ratio, inv_w_m = op
                x = alpha_m * a  # M̄ part of the known right-hand side
                v_tilde = v + c_va * a
                y = q + c_qv * v + c_qa * a + beta_r * v_tilde  # K̄ part
                zg = forces[grp.members] @ inputs - inv_w_m * x - (y - w_ratio * x) @ s_inv_k_t
            else:
                _, inputs, general_op = op
                zg = forces[grp.members] @ inputs - np.concatenate([a, v, q], axis=1) @ general_op
            grp.scatter(z, zg)
        return self._step_factor.constrain(z, q_hat * self._inv_beta_h2)

    def _consistent_acceleration(self, forces):
        forces = np.asarray(forces, dtype=np.float64)
        z = np.empty(self._accel_factor.n_dof)
        for grp, (inputs, op) in zip(self._accel_factor.groups, self._accel_ops):
            x = np.concatenate([grp.gather(self.v), grp.gather(self.q)], axis=1)
            grp.scatter(z, forces[grp.members] @ inputs - x @ op)
        return self._accel_factor.constrain(z)

    def append(self, model: SubstructureModel) -> None:
        """Attach a substructure at the tip now (rigidly moved, docs/model.md section 5).

        Call :meth:`initialize` with the new stage's forces afterwards: it
        makes the accelerations and multipliers consistent again.
        """
        prev = self.structure.blocks[-1]
        block = self.structure.append(model)
        tip = prev.global_frame_dofs("tip")
        q_new, v_new = rigid_attachment_state(
            prev.global_node_xyz()[list(prev.model.frames["tip"])],
            self.q[tip],
            self.v[tip],
            block.global_node_xyz(),
            model.frames["root"],
        )
        self.q = np.concatenate([self.q, q_new.ravel()])
        self.v = np.concatenate([self.v, v_new.ravel()])
        self._factor()

    # -- outputs ----------------------------------------------------------------
    def frame_z_dofs(self, frame: str) -> np.ndarray:
        """Global z DOF of ``frame`` per substructure, (N, n_frame_nodes)."""
        return self.structure.frame_z_dofs(frame)

    def constraint_residuals(self):
        """(‖Φ q‖, ‖Φ q̇‖), m and m/s."""
        f = self._step_factor
        return (
            float(np.linalg.norm((f._phi_coeffs * self.q[f._phi_dofs]).sum(axis=1))),
            float(np.linalg.norm((f._phi_coeffs * self.v[f._phi_dofs]).sum(axis=1))),
        )
