"""Incremental block elimination of the MDMA saddle-point matrix.

The iteration matrix of a step (and the consistent-acceleration matrix) is::

    [[A, Φᵀ], [Φ, 0]],   A = blkdiag(A_1 … A_N)  (SPD, d_s x d_s per block)

and is solved by block elimination: ``z = A⁻¹ r``, ``G μ = Φ z``,
``x = z - A⁻¹ Φᵀ μ`` with the Schur complement ``G = Φ A⁻¹ Φᵀ``.

Structure used (docs/model.md section 3): constraint block j (the rows the
j-th append added, 12 for the 4-node frames) touches substructure j-1's tip
frame and substructure j's root frame only, so G is block tridiagonal::

    G_jj     = D_t,j A_{j-1}⁻¹[tip, tip] D_t,j + D_r,j A_j⁻¹[root, root] D_r,j
    G_j,j-1  = D_t,j A_{j-1}⁻¹[tip, root] D_r,j-1

(D the diagonal of the rows' ±1 coefficients). Its Cholesky factor is block
bidiagonal, and appending substructure N+1 adds exactly one block row::

    B_{N+1}     = G_{N+1,N} L_NN⁻ᵀ
    L_{N+1,N+1} = chol(G_{N+1,N+1} - B_{N+1} B_{N+1}ᵀ)

computed from the new rows alone; no earlier row of L changes (G's earlier
rows do not change either: A is block diagonal). L is kept twice: as the
list of its immutable 12 x 12 blocks (what the growth tests check by
identity) and packed in LAPACK lower band storage (bandwidth 2·12 - 1), where
one ``dpbtrs`` call solves G μ = b for the whole structure.

What is stored once per substructure *type* (shared by every block of it):
``A_s⁻¹`` (d x d), ``W_s = A_s⁻¹ [E_rootᵀ E_tipᵀ]`` (d x 24) and the 24 x 24
interface block ``[E_root; E_tip] W_s``. What is stored per block is only
index data: which 24 multipliers touch it and their signs.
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
        self._views = None
        return pos

    def set_tip_rows(self, pos: int, tip_rows, tip_signs) -> None:
        m_r = self.root_local.size
        self._rows.array[pos, m_r:] = tip_rows
        self._signs.array[pos, m_r:] = tip_signs

    def _view(self):
        # The per-step accessors, built once per growth (a step makes no Python-level rebuilds).
        if self._views is None:
            n, d = self._members.n, self.model.n_dof
            sl = None
            if self._contiguous:
                first = int(self._dof_index.array[0, 0])
                sl = slice(first, first + n * d)
            self._views = (self._members.array, self._dof_index.array, self._rows.array, self._signs.array, sl, (n, d))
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
    ``Σ_j coeffs[r, j] g[dofs[r, j]]``, at most two terms). Shared by the
    factors of one integrator.
    """

    def __init__(self, structure: MDMAStructure) -> None:
        self.structure = structure
        self.groups: list[TypeGroup] = []
        self._group_of: dict[int, TypeGroup] = {}
        self._position: list[tuple[TypeGroup, int]] = []
        self._phi_dofs = GrowableRows((2,), np.int64)
        self._phi_coeffs = GrowableRows((2,), np.float64)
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
            if i > 0:
                prev_grp, prev_pos = self._position[i - 1]
                prev = st.blocks[i - 1]
                if not np.array_equal(cb.dofs[:, 0], prev.dof_offset + prev_grp.tip_local):
                    raise ValueError(f"constraint rows of substructure {i + 1} do not start on the tip of {i}")
                prev_grp.set_tip_rows(prev_pos, rows, cb.coeffs[:, 0])
            pos = grp.add(i, blk.dof_offset, rows, cb.coeffs[:, -1])
            self._position.append((grp, pos))
            dofs = np.zeros((cb.n_rows, 2), dtype=np.int64)
            coeffs = np.zeros((cb.n_rows, 2))
            dofs[:, : cb.dofs.shape[1]] = cb.dofs
            coeffs[:, : cb.dofs.shape[1]] = cb.coeffs
            self._phi_dofs.extend(dofs)
            self._phi_coeffs.extend(coeffs)
            self.n_dof = blk.dof_offset + blk.model.n_dof
        return new

    def group_of(self, block_index: int) -> TypeGroup:
        return self._position[block_index][0]

    def phi_columns(self):
        """Φ as two gathers: ``Φ g = c0 * g[d0] + c1 * g[d1]``; (d0, c0, d1, c1), each (n_rows,), contiguous."""
        if self._phi_cols is None or self._phi_cols[0].size != self.n_rows:
            d, c = self.phi_dofs, self.phi_coeffs
            self._phi_cols = tuple(np.ascontiguousarray(x) for x in (d[:, 0], c[:, 0], d[:, 1], c[:, 1]))
        return self._phi_cols

    def phi_times(self, g: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Φ g, shape (n_rows,), for g of shape (n_dof,) (into ``out`` if given)."""
        d0, c0, d1, c1 = self.phi_columns()
        out = np.multiply(g[d0], c0, out=out)
        out += g[d1] * c1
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
                c_t = cb.coeffs[:, 0]
                c_rp = st.constraints.blocks[i - 1].coeffs[:, -1]
                g_diag = g_diag + c_t[:, None] * ops_p.s_tt * c_t[None, :]
                g_off = c_t[:, None] * ops_p.s_tr * c_rp[None, :]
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

    def solve_schur(self, rhs: np.ndarray) -> np.ndarray:
        """μ with G μ = rhs, (n_rows,): one banded Cholesky solve."""
        mu = np.array(rhs, dtype=np.float64)
        self._solve_in_place(mu)
        return mu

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
            loc = mu_ext[grp.rows]
            loc *= grp.signs  # (n_g, 24): the multipliers acting on each member
            grp.subtract(z, loc @ ops.w_t)
        return z, mu.copy()
