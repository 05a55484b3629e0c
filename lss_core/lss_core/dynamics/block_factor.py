"""Incremental block elimination of the MDMA saddle-point matrix.

The iteration matrix of a step (and the consistent-acceleration matrix) is::

    [[A, Φᵀ], [Φ, 0]],   A = blkdiag(A_1 … A_N)  (SPD, d_s x d_s per block)

and is solved by block elimination: ``z = A⁻¹ r``, ``G μ = Φ z``,
``x = z - A⁻¹ Φᵀ μ`` with the Schur complement ``G = Φ A⁻¹ Φᵀ``.

Structure used (docs/model.md sections 3 and 8): constraint block j (the
m_j rows the j-th append added, one per DOF of substructure j's root frame:
3 per root node, so 12 for the 4-node truss frames and 15 for a 5-node
panel edge) touches substructure j-1's tip frame and substructure j's root
frame only, so G is block tridiagonal::

    G_jj     = C_t,j A_{j-1}⁻¹[tip, tip] C_t,jᵀ + D_r,j A_j⁻¹[root, root] D_r,j
    G_j,j-1  = C_t,j A_{j-1}⁻¹[tip, root] D_r,j-1

(D_r the diagonal of the rows' root coefficients, -1 for a joint and +1 for
the boundary rows; C_t (m_j x m_t) the rows' coefficients on the previous
tip's DOF: the identity for the truss joint of Eq. 2, with the -l_c entries
of Eq. 1 for panels, dense for the truss-to-panel fit). Its Cholesky factor
is block bidiagonal, and appending substructure N+1 adds exactly one block
row::

    B_{N+1}     = G_{N+1,N} L_NN⁻ᵀ
    L_{N+1,N+1} = chol(G_{N+1,N+1} - B_{N+1} B_{N+1}ᵀ)

computed from the new rows alone; no earlier row of L changes (G's earlier
rows do not change either: A is block diagonal). L is kept twice: as the
list of its immutable blocks, L_jj (m_j x m_j) and B_j (m_j x m_{j-1}), which
the growth tests check by identity, and packed in LAPACK lower band storage
of a bandwidth kd >= m_j + m_{j-1} - 1 for every j (2·12 - 1 = 23 for a chain
of trusses; widened, by copying the stored blocks, when a larger interface
appears), where one ``dpbtrs`` call solves G μ = b for the whole structure.

What is stored once per substructure *type* (shared by every block of it),
with m_r and m_t the DOF of its root and tip frames (12 and 12 for a truss,
15 and 15 for ``panel_2x1``): ``A_s⁻¹`` (d x d),
``W_s = A_s⁻¹ [E_rootᵀ E_tipᵀ]`` (d x (m_r + m_t)) and the interface blocks
of ``A_s⁻¹`` ([root, root], [tip, tip], [tip, root]). What is stored per
block is only index data: which m_r + m_t multipliers touch it and their
coefficients (more where one interface DOF is in several rows, see
:class:`TypeGroup`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.linalg as la
from scipy.linalg import lapack

from lss_core.dynamics.assembly import MDMAStructure
from lss_core.dynamics.substructure import SubstructureModel


class GrowableRows:
    """An array grown along axis 0 with amortised doubling of its capacity.

    ``array`` is a view of the filled rows. Filled rows are never rewritten by
    growth except by the memory copy of a capacity doubling (amortised O(1)
    per row); values are never recomputed.

    Parameters
    ----------
    tail : tuple of int
        Shape of one row.
    dtype : numpy dtype
    fill : scalar
        Value of rows not written yet.
    """

    def __init__(self, tail: tuple = (), dtype=np.float64, fill=0, capacity: int = 16) -> None:
        self._tail = tuple(tail)
        self._fill = fill
        self._data = np.full((max(capacity, 1), *self._tail), fill, dtype=dtype)
        self.n = 0

    def _reserve(self, n: int) -> None:
        if n <= self._data.shape[0]:
            return
        cap = self._data.shape[0]
        while cap < n:
            cap *= 2
        data = np.full((cap, *self._tail), self._fill, dtype=self._data.dtype)
        data[: self.n] = self._data[: self.n]
        self._data = data

    def extend(self, rows) -> int:
        """Append rows (k, *tail); returns the index of the first."""
        rows = np.asarray(rows, dtype=self._data.dtype).reshape(-1, *self._tail)
        first = self.n
        self._reserve(first + rows.shape[0])
        self._data[first : first + rows.shape[0]] = rows
        self.n += rows.shape[0]
        return first

    def __setitem__(self, index, value) -> None:
        self.array[index] = value

    @property
    def array(self) -> np.ndarray:
        return self._data[: self.n]


class TypeGroup:
    """The blocks of one substructure type, stepped together.

    Attributes
    ----------
    model : SubstructureModel
    root_local, tip_local : ndarray of int, shape (m_r,), (m_t,)
        Local DOF of the root and tip frames, in the order of the constraint rows.
    members : (n_g,) 0-based block indices.
    dof_index : (n_g, d) global DOF of each member.
    rows : (n_g, m_r + m_t) multiplier indices touching each member: its root rows,
        then its tip rows (-1 = not there yet, i.e. the free tip: reads a zero slot).
    signs : (n_g, m_r + m_t) the coefficient of the member's DOF in those rows (0 for -1).
    extra_rows, extra_signs : (n_g, m_r + m_t, k) or None
        Further rows on the same interface DOF (a panel tip's θy is in two rows of
        Eq. 1; a truss tip feeding a panel in up to 15): (Φᵀ μ) at a slot is
        ``signs μ[rows] + Σ extra_signs μ[extra_rows]``. None while no member needs them.
    """

    def __init__(self, model: SubstructureModel) -> None:
        self.model = model
        self.root_local = model.frame_dofs("root").reshape(-1)
        self.tip_local = model.frame_dofs("tip").reshape(-1)
        width = self.root_local.size + self.tip_local.size
        self._members = GrowableRows((), np.int64)
        self._dof_index = GrowableRows((model.n_dof,), np.int64)
        self._rows = GrowableRows((width,), np.int64, fill=-1)
        self._signs = GrowableRows((width,), np.float64)
        self._extra: tuple[GrowableRows, GrowableRows] | None = None
        self._contiguous = True
        self._views = None

    def add(self, block_index: int, dof_offset: int, root_rows, root_signs) -> int:
        """Add a member whose root rows are known (its tip rows come with the next append)."""
        d = self.model.n_dof
        if self._members.n and self._dof_index.array[-1, -1] + 1 != dof_offset:
            self._contiguous = False
        pos = self._members.extend([block_index])
        self._dof_index.extend(dof_offset + np.arange(d))
        m_r = self.root_local.size
        rows = np.full(self._rows._tail, -1, dtype=np.int64)
        signs = np.zeros(self._signs._tail)
        rows[:m_r], signs[:m_r] = root_rows, root_signs
        self._rows.extend(rows)
        self._signs.extend(signs)
        if self._extra is not None:
            self._extra[0].extend(np.full(self._extra[0]._tail, -1))
            self._extra[1].extend(np.zeros(self._extra[1]._tail))
        self._views = None
        return pos

    def set_tip_rows(self, pos: int, tip_rows, tip_signs) -> None:
        """One row per tip DOF (the truss joint): row ``tip_rows[p]`` has ``tip_signs[p]`` on tip DOF p."""
        m_r = self.root_local.size
        self._rows.array[pos, m_r:] = tip_rows
        self._signs.array[pos, m_r:] = tip_signs

    def set_tip_terms(self, pos: int, row_offset: int, c_tip: np.ndarray) -> None:
        """The rows of the next joint on this member's tip DOF: ``c_tip`` (n_rows, m_t), rows from ``row_offset``."""
        m_r = self.root_local.size
        nz = c_tip != 0.0
        per_dof = nz.sum(axis=0)
        if per_dof.max(initial=0) > 1:
            self._widen_extra(int(per_dof.max()) - 1)
        for p in range(c_tip.shape[1]):
            rows = np.flatnonzero(nz[:, p])
            if rows.size == 0:
                continue
            self._rows.array[pos, m_r + p] = row_offset + rows[0]
            self._signs.array[pos, m_r + p] = c_tip[rows[0], p]
            if rows.size > 1:
                k = rows.size - 1
                self._extra[0].array[pos, m_r + p, :k] = row_offset + rows[1:]
                self._extra[1].array[pos, m_r + p, :k] = c_tip[rows[1:], p]
        self._views = None

    def _widen_extra(self, k: int) -> None:
        """Room for k further rows per interface DOF (once per new width: copies this group's index rows)."""
        old = self._extra
        if old is not None and old[0]._tail[1] >= k:
            return
        width = self.root_local.size + self.tip_local.size
        rows = GrowableRows((width, k), np.int64, fill=-1)
        signs = GrowableRows((width, k), np.float64)
        n = self._members.n
        rows.extend(np.full((n, width, k), -1))
        signs.extend(np.zeros((n, width, k)))
        if old is not None:
            k0 = old[0]._tail[1]
            rows.array[:, :, :k0] = old[0].array
            signs.array[:, :, :k0] = old[1].array
        self._extra = (rows, signs)

    def multipliers_on_interface(self, mu_ext: np.ndarray) -> np.ndarray:
        """(Φᵀ μ) on each member's root and tip DOF, (n_g, m_r + m_t); ``mu_ext`` ends with a 0 slot."""
        loc = mu_ext[self.rows]
        loc *= self.signs
        if self._extra is not None:
            views = self._view()
            loc += np.einsum("gsk,gsk->gs", mu_ext[views[6]], views[7])
        return loc

    def _view(self):
        # The per-step accessors, built once per growth (a step makes no Python-level rebuilds).
        if self._views is None:
            n, d = self._members.n, self.model.n_dof
            sl = None
            if self._contiguous:
                first = int(self._dof_index.array[0, 0])
                sl = slice(first, first + n * d)
            extra = (None, None) if self._extra is None else (self._extra[0].array, self._extra[1].array)
            self._views = (
                self._members.array,
                self._dof_index.array,
                self._rows.array,
                self._signs.array,
                sl,
                (n, d),
                *extra,
            )
        return self._views

    @property
    def members(self) -> np.ndarray:
        return self._view()[0]

    @property
    def dof_index(self) -> np.ndarray:
        return self._view()[1]

    @property
    def rows(self) -> np.ndarray:
        return self._view()[2]

    @property
    def signs(self) -> np.ndarray:
        return self._view()[3]

    @property
    def sl(self) -> slice | None:
        """The members' DOF as one slice when contiguous (gathers are then reshapes)."""
        return self._view()[4]

    def gather(self, flat: np.ndarray) -> np.ndarray:
        """Members' values of a global vector, (n_g, d): a view when contiguous."""
        views = self._view()
        if views[4] is not None:
            return flat[views[4]].reshape(views[5])
        return flat[views[1]]

    def scatter(self, flat: np.ndarray, values: np.ndarray) -> None:
        views = self._view()
        if views[4] is not None:
            flat[views[4]] = values.reshape(-1)
        else:
            flat[views[1]] = values

    def subtract(self, flat: np.ndarray, values: np.ndarray) -> None:
        """flat[members' DOF] -= values (n_g, d), in place."""
        views = self._view()
        if views[4] is not None:
            view = flat[views[4]].reshape(views[5])
            np.subtract(view, values, out=view)
        else:
            flat[views[1]] -= values


class BlockLayout:
    """Index data of a growing :class:`MDMAStructure`, extended on each append.

    Holds the type groups and Φ as a gather (each row is
    ``Σ_j coeffs[r, j] g[dofs[r, j]]``: two terms for trusses, three for
    panels, 13 for a truss-to-panel joint; shorter rows padded with zero
    terms), and each joint's coefficients ``C_t`` (n_rows, m_t) on the
    previous tip's DOF. Shared by the factors of one integrator.
    """

    def __init__(self, structure: MDMAStructure) -> None:
        self.structure = structure
        self.groups: list[TypeGroup] = []
        self._group_of: dict[int, TypeGroup] = {}
        self._position: list[tuple[TypeGroup, int]] = []
        self._phi_dofs = GrowableRows((2,), np.int64)
        self._phi_coeffs = GrowableRows((2,), np.float64)
        self.tip_coeffs: list[np.ndarray | None] = []  # C_t of each constraint block (None: the boundary)
        self.n_dof = 0
        self._phi_cols = None
        self.sync()

    @property
    def n_blocks(self) -> int:
        return len(self._position)

    @property
    def n_rows(self) -> int:
        return self._phi_dofs.n

    @property
    def phi_dofs(self) -> np.ndarray:
        return self._phi_dofs.array

    @property
    def phi_coeffs(self) -> np.ndarray:
        return self._phi_coeffs.array

    def sync(self) -> list[int]:
        """Take in the blocks appended to the structure since the last call; their indices."""
        st = self.structure
        new = list(range(self.n_blocks, st.n_substructures))
        for i in new:
            blk, cb = st.blocks[i], st.constraints.blocks[i]
            grp = self._group_of.get(id(blk.model))
            if grp is None:
                grp = TypeGroup(blk.model)
                self._group_of[id(blk.model)] = grp
                self.groups.append(grp)
            rows = cb.row_offset + np.arange(cb.n_rows)
            # The block's root DOF are the last term of its rows (docs/model.md section 3).
            if not np.array_equal(cb.dofs[:, -1], blk.dof_offset + grp.root_local):
                raise ValueError(f"constraint rows of substructure {i + 1} do not end on its root frame")
            c_tip = None
            if i > 0:
                prev_grp, prev_pos = self._position[i - 1]
                prev = st.blocks[i - 1]
                c_tip = self._tip_coefficients(cb, prev.dof_offset + prev_grp.tip_local, i)
                if cb.dofs.shape[1] == 2 and np.array_equal(cb.dofs[:, 0], prev.dof_offset + prev_grp.tip_local):
                    prev_grp.set_tip_rows(prev_pos, rows, cb.coeffs[:, 0])  # one row per tip DOF (Eq. 2)
                else:
                    prev_grp.set_tip_terms(prev_pos, cb.row_offset, c_tip)
            self.tip_coeffs.append(c_tip)
            pos = grp.add(i, blk.dof_offset, rows, cb.coeffs[:, -1])
            self._position.append((grp, pos))
            width = max(2, cb.dofs.shape[1])
            if width > self._phi_dofs._tail[0]:
                self._widen_phi(width)
            width = self._phi_dofs._tail[0]
            dofs = np.zeros((cb.n_rows, width), dtype=np.int64)
            coeffs = np.zeros((cb.n_rows, width))
            # Padding goes before the last term (each row ends on its root DOF) and reads DOF 0 with weight 0.
            dofs[:, : cb.dofs.shape[1] - 1] = cb.dofs[:, :-1]
            coeffs[:, : cb.dofs.shape[1] - 1] = cb.coeffs[:, :-1]
            dofs[:, -1], coeffs[:, -1] = cb.dofs[:, -1], cb.coeffs[:, -1]
            self._phi_dofs.extend(dofs)
            self._phi_coeffs.extend(coeffs)
            self.n_dof = blk.dof_offset + blk.model.n_dof
        return new

    @staticmethod
    def _tip_coefficients(cb, tip_dofs: np.ndarray, index: int) -> np.ndarray:
        """C_t (n_rows, m_t): the rows' coefficients on the previous tip's DOF ``tip_dofs``."""
        pos = {int(d): p for p, d in enumerate(tip_dofs)}
        c_tip = np.zeros((cb.n_rows, tip_dofs.size))
        for col in range(cb.dofs.shape[1] - 1):
            for r in np.flatnonzero(cb.coeffs[:, col] != 0.0):
                p = pos.get(int(cb.dofs[r, col]))
                if p is None:
                    raise ValueError(f"constraint rows of substructure {index + 1} reach beyond the tip of {index}")
                c_tip[r, p] += cb.coeffs[r, col]
        return c_tip

    def _widen_phi(self, width: int) -> None:
        """Room for rows of ``width`` terms (once per new width: copies the stored rows, padded)."""
        old_d, old_c = self._phi_dofs, self._phi_coeffs
        self._phi_dofs = GrowableRows((width,), np.int64)
        self._phi_coeffs = GrowableRows((width,), np.float64)
        dofs = np.zeros((old_d.n, width), dtype=np.int64)
        coeffs = np.zeros((old_d.n, width))
        w0 = old_d._tail[0]
        dofs[:, : w0 - 1], coeffs[:, : w0 - 1] = old_d.array[:, :-1], old_c.array[:, :-1]
        dofs[:, -1], coeffs[:, -1] = old_d.array[:, -1], old_c.array[:, -1]
        self._phi_dofs.extend(dofs)
        self._phi_coeffs.extend(coeffs)
        self._phi_cols = None

    def group_of(self, block_index: int) -> TypeGroup:
        return self._position[block_index][0]

    def phi_columns(self):
        """Φ as gathers: ``Φ g = c0 * g[d0] + c1 * g[d1] + ...``; (d0, c0, d1, c1, ...), each (n_rows,), contiguous."""
        if self._phi_cols is None or self._phi_cols[0].size != self.n_rows:
            d, c = self.phi_dofs, self.phi_coeffs
            self._phi_cols = tuple(np.ascontiguousarray(x) for j in range(d.shape[1]) for x in (d[:, j], c[:, j]))
        return self._phi_cols

    def phi_times(self, g: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Φ g, shape (n_rows,), for g of shape (n_dof,) (into ``out`` if given)."""
        cols = self.phi_columns()
        out = np.multiply(g[cols[0]], cols[1], out=out)
        for j in range(2, len(cols), 2):
            out += g[cols[j]] * cols[j + 1]
        return out


class TypeOperators:
    """Operators of one type for one factor: the same for every block of the type.

    Attributes
    ----------
    a_inv : (d, d) A_s⁻¹.
    w : (d, m_r + m_t) A_s⁻¹ [E_rootᵀ E_tipᵀ].
    s_rr, s_tt, s_tr : interface blocks of A_s⁻¹: [root, root], [tip, tip], [tip, root].
    extra : whatever the integrator derived from A_s⁻¹ (its folded right-hand-side operators).
    """

    def __init__(self, group: TypeGroup, a: np.ndarray) -> None:
        self.a_inv = spd_inverse(a)
        cols = np.concatenate([group.root_local, group.tip_local])
        self.w = np.ascontiguousarray(self.a_inv[:, cols])
        self.w_t = np.ascontiguousarray(self.w.T)
        self.s_rr = self.a_inv[np.ix_(group.root_local, group.root_local)]
        self.s_tt = self.a_inv[np.ix_(group.tip_local, group.tip_local)]
        self.s_tr = self.a_inv[np.ix_(group.tip_local, group.root_local)]
        self.extra = None


def spd_inverse(a: np.ndarray) -> np.ndarray:
    """Inverse of a symmetric positive definite matrix via Cholesky, symmetrised."""
    c = la.cho_factor(a, lower=True)
    inv = la.cho_solve(c, np.eye(a.shape[0]))
    return 0.5 * (inv + inv.T)


class BlockSaddleFactor:
    """Incremental block elimination of ``[[A, Φᵀ], [Φ, 0]]`` with A = blkdiag(A_s).

    Parameters
    ----------
    layout : BlockLayout
        The structure's index data (shared with the other factor).
    block_matrix : callable(model) -> ndarray (d, d)
        A_s of a type (symmetric positive definite).
    type_extra : callable(model, TypeOperators) -> object, optional
        Derives per-type data from A_s⁻¹ once (stored as ``ops.extra``).

    Attributes
    ----------
    diag_blocks, off_blocks : lists of read-only ndarrays
        L_jj (m_j x m_j, lower) and B_j = L_j,j-1 (m_j x m_{j-1}; None for j = 1) of
        the Cholesky factor of G, one per constraint block. Appending never touches
        an existing entry.
    """

    def __init__(
        self,
        layout: BlockLayout,
        block_matrix: Callable[[SubstructureModel], np.ndarray],
        type_extra: Callable[[SubstructureModel, TypeOperators], object] | None = None,
    ) -> None:
        self.layout = layout
        self._block_matrix = block_matrix
        self._type_extra = type_extra
        self.type_ops: dict[int, TypeOperators] = {}
        self.diag_blocks: list[np.ndarray] = []
        self.off_blocks: list[np.ndarray | None] = []
        self._kd = 0
        self._band: GrowableRows | None = None  # (n_rows, kd + 1): row c holds L[c + o, c] at o
        self._mu_ext = np.zeros(1)
        self._band_view = None
        self.extend()

    @property
    def n_dof(self) -> int:
        return self.layout.n_dof

    @property
    def n_blocks(self) -> int:
        return len(self.diag_blocks)

    def ops(self, group: TypeGroup) -> TypeOperators:
        ops = self.type_ops.get(id(group.model))
        if ops is None:
            ops = TypeOperators(group, self._block_matrix(group.model))
            if self._type_extra is not None:
                ops.extra = self._type_extra(group.model, ops)
            self.type_ops[id(group.model)] = ops
        return ops

    def extend(self) -> None:
        """Add one block row of L per block the layout has and the factor has not."""
        st = self.layout.structure
        for i in range(self.n_blocks, self.layout.n_blocks):
            cb = st.constraints.blocks[i]
            ops_i = self.ops(self.layout.group_of(i))
            c_r = cb.coeffs[:, -1]
            g_diag = c_r[:, None] * ops_i.s_rr * c_r[None, :]
            b = None
            if i > 0:
                ops_p = self.ops(self.layout.group_of(i - 1))
                c_t = self.layout.tip_coeffs[i]
                c_rp = st.constraints.blocks[i - 1].coeffs[:, -1]
                g_diag = g_diag + c_t @ ops_p.s_tt @ c_t.T
                g_off = (c_t @ ops_p.s_tr) * c_rp[None, :]
                # B = G_off L_prev⁻ᵀ, i.e. L_prev Bᵀ = G_offᵀ.
                b = la.solve_triangular(self.diag_blocks[-1], g_off.T, lower=True).T
                g_diag = g_diag - b @ b.T
            l_diag = la.cholesky(0.5 * (g_diag + g_diag.T), lower=True)
            l_diag.setflags(write=False)
            if b is not None:
                b.setflags(write=False)
            self._pack(cb.row_offset, l_diag, b)  # before listing it: a repack copies the listed rows only
            self.diag_blocks.append(l_diag)
            self.off_blocks.append(b)
        self._mu_ext = np.zeros(self.layout.n_rows + 1)

    def _pack(self, r0: int, l_diag: np.ndarray, b: np.ndarray | None) -> None:
        """Write one block row into the band (LAPACK lower storage, transposed)."""
        m = l_diag.shape[0]
        m_prev = 0 if b is None else b.shape[1]
        need = max(m - 1, m + m_prev - 1)
        if self._band is None or need > self._kd:
            self._repack(max(need, 2 * m - 1))
        band = self._band
        band.extend(np.zeros((m, self._kd + 1)))
        a, c = np.tril_indices(m)
        band.array[r0 + c, a - c] = l_diag[a, c]
        if b is not None:
            a, c = np.indices(b.shape)
            band.array[r0 - m_prev + c, a + m_prev - c] = b
        # Entries of the new row in earlier columns live in those columns' band rows.

    def _repack(self, kd: int) -> None:
        """A wider band (a new interface size): copy the stored blocks, never recompute them."""
        self._kd = kd
        self._band = GrowableRows((kd + 1,), np.float64)
        r0 = 0
        for l_diag, b in zip(self.diag_blocks, self.off_blocks):
            self._pack(r0, l_diag, b)
            r0 += l_diag.shape[0]

    @property
    def band(self) -> np.ndarray:
        """L in LAPACK lower band storage, shape (kd + 1, n_rows): ``band[i - j, j] = L[i, j]``."""
        return self._band.array.T

    def _solve_in_place(self, b: np.ndarray) -> None:
        """b <- G⁻¹ b for a contiguous b (n_rows,): one banded Cholesky solve (LAPACK dpbtrs)."""
        if self._band_view is None or self._band_view.shape[1] != b.size:
            self._band_view = self.band  # F-contiguous: dpbtrs reads it without a copy
        x, info = lapack.dpbtrs(self._band_view, b.reshape(-1, 1), lower=1, overwrite_b=1)
        if info != 0:
            raise RuntimeError(f"dpbtrs failed (info {info})")
        if not np.shares_memory(x, b):
            b[:] = x[:, 0]

    def constrain(self, z: np.ndarray, offset: np.ndarray | None = None):
        """Turn z = A⁻¹ r into the solution x of the saddle-point system, in place.

        Returns ``(x, μ)`` with ``A x + Φᵀ μ = r`` and ``Φ x = -Φ offset``
        (``offset`` None: ``Φ x = 0``). z, offset: (n_dof,).
        """
        g = z if offset is None else z + offset
        mu_ext = self._mu_ext  # the last slot stays 0: what a free tip's rows read
        mu = mu_ext[:-1]
        self.layout.phi_times(g, out=mu)
        self._solve_in_place(mu)
        for grp in self.layout.groups:
            ops = self.type_ops[id(grp.model)]
            loc = grp.multipliers_on_interface(mu_ext)  # (n_g, m_r + m_t): Φᵀ μ on each member's interface
            grp.subtract(z, loc @ ops.w_t)
        return z, mu.copy()
