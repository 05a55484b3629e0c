"""The MDMA model of a growing structure: substructure blocks and constraints.

docs/model.md sections 1, 3 and 8 (Eq. 1, 2, 4, 5, 9-12). Appending
substructure i+1 appends one block to M, C, K (the type's immutable
matrices, shared, never copied) and one row per root-frame DOF to Φ (12 for
a truss, 15 for a ``panel_2x1``); no existing block or row is recomputed.
The joint rows come from :func:`lss_core.dynamics.joints.joint_matrix`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from lss_core import defaults
from lss_core.dynamics.joints import joint_matrix, joint_rows, joint_rule_of
from lss_core.dynamics.substructure import SubstructureModel


@dataclass(frozen=True)
class SubstructureBlock:
    """One assembled substructure: a reference to its type model and where it sits.

    Attributes
    ----------
    index : int
        1-based substructure number s.
    model : SubstructureModel
        The type's model (shared with every other block of the same type).
    dof_offset : int
        First global DOF of this block in q.
    x_offset : float
        Global x position of the local origin, m.
    """

    index: int
    model: SubstructureModel
    dof_offset: int
    x_offset: float

    @property
    def dofs(self) -> slice:
        return slice(self.dof_offset, self.dof_offset + self.model.n_dof)

    def global_frame_dofs(self, frame: str, component: int | None = None) -> np.ndarray:
        return self.dof_offset + self.model.frame_dofs(frame, component)

    def frame_z_dofs(self, frame: str) -> np.ndarray:
        """Global DOF of the z displacement (a truss's z, a plate's w) of a frame's nodes, (n_frame_nodes,)."""
        return self.global_frame_dofs(frame, self.model.z_component)

    def global_node_xyz(self) -> np.ndarray:
        """Undeformed node coordinates in the global frame, shape (n_nodes, 3), m."""
        xyz = np.array(self.model.node_xyz, dtype=np.float64)
        xyz[:, 0] += self.x_offset
        return xyz


@dataclass(frozen=True)
class ConstraintBlock:
    """The rows of Φ added by one stage: one per DOF of the new root frame.

    Row r enforces ``sum_j coeffs[r, j] * q[dofs[r, j]] = 0`` and ends on
    root DOF r. The boundary block (Eq. 5, Eq. 4) has one term per row, a
    joint whose nodes merge (the truss joint, Eq. 2) two:
    ``u(s, tip) - u(s+1, root) = 0``; a panel joint (Eq. 1) up to three, a
    truss-to-panel joint 13 (:mod:`lss_core.dynamics.joints`; shorter rows
    padded with zero terms).

    Attributes
    ----------
    row_offset : int
        First row of this block in Φ (and in λ).
    dofs : ndarray of int, shape (n_rows, n_terms)
    coeffs : ndarray of float, shape (n_rows, n_terms)
    kind : str
        ``"boundary"`` or ``"connection"``.
    substructures : tuple of int
        1-based substructures the rows couple.
    """

    row_offset: int
    dofs: np.ndarray
    coeffs: np.ndarray
    kind: str
    substructures: tuple

    @property
    def n_rows(self) -> int:
        return int(self.dofs.shape[0])


class ConstraintSet:
    """Φ of Eq. 12 as a list of appended row blocks (sparse: ±1 at the boundary and the truss
    joints, a joint's J and -1 elsewhere)."""

    def __init__(self) -> None:
        self.blocks: list[ConstraintBlock] = []
        self._n_rows = 0  # kept, not summed: an append must not cost O(N)

    @property
    def n_rows(self) -> int:
        return self._n_rows

    def append(self, block: ConstraintBlock) -> None:
        if block.row_offset != self.n_rows:
            raise ValueError("constraint blocks must be appended in row order")
        self.blocks.append(block)
        self._n_rows += block.n_rows

    def matrix(self, n_dof: int) -> sp.csr_matrix:
        """Φ, CSR, shape (n_rows, n_dof)."""
        if not self.blocks:
            return sp.csr_matrix((0, n_dof))
        rows = np.concatenate(
            [np.repeat(np.arange(b.row_offset, b.row_offset + b.n_rows), b.dofs.shape[1]) for b in self.blocks]
        )
        cols = np.concatenate([b.dofs.ravel() for b in self.blocks])
        vals = np.concatenate([b.coeffs.ravel() for b in self.blocks])
        return sp.csr_matrix((vals, (rows, cols)), shape=(self.n_rows, n_dof))

    def null_space_basis(self, n_dof: int) -> sp.csr_matrix:
        """Sparse T with Φ T = 0 and full column rank, by slave elimination.

        Each row's last term is its slave DOF, expressed through the row's
        other (master) DOF: ``q_s = -Σ_j (c_j / c_s) q_j``; a boundary row's
        slave is simply 0. Shape (n_dof, n_dof - n_rows). Requires every
        slave to be distinct and never a master (true for the chain of
        docs/model.md section 3).
        """
        slaves = np.concatenate([b.dofs[:, -1] for b in self.blocks]) if self.blocks else np.zeros(0, dtype=np.int64)
        masters = np.concatenate([b.dofs[:, :-1].ravel() for b in self.blocks]) if self.blocks else slaves
        if np.unique(slaves).size != slaves.size or np.intersect1d(slaves, masters).size:
            raise ValueError("constraints are not in slave-elimination form")
        free = np.setdiff1d(np.arange(n_dof), slaves)
        col_of = np.full(n_dof, -1, dtype=np.int64)
        col_of[free] = np.arange(free.size)
        rows, cols, vals = [free], [np.arange(free.size)], [np.ones(free.size)]
        for b in self.blocks:
            if b.dofs.shape[1] < 2:
                continue
            ratio = -b.coeffs[:, :-1] / b.coeffs[:, -1:]
            rows.append(np.repeat(b.dofs[:, -1], b.dofs.shape[1] - 1))
            cols.append(col_of[b.dofs[:, :-1].ravel()])
            vals.append(ratio.ravel())
        return sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_dof, free.size)
        )


class MDMAStructure:
    """The assembled structure of docs/model.md Eq. 12, grown one substructure at a time.

    ``M = blkdiag(M̄1 … M̄N)`` (likewise C, K) is never formed while
    integrating: the integrator works block by block. :meth:`mass_matrix`
    and friends assemble the global sparse matrices on demand, for modal
    analysis and checks.

    Parameters
    ----------
    mass_kind : {"consistent", "lumped"}
        Which stored mass matrix the blocks use.
    """

    def __init__(self, mass_kind: str = defaults.MASS) -> None:
        self.mass_kind = mass_kind
        self.blocks: list[SubstructureBlock] = []
        self.constraints = ConstraintSet()
        self._n_dof = 0  # kept, not summed: an append must not cost O(N)

    # -- growth ---------------------------------------------------------------
    @property
    def n_substructures(self) -> int:
        return len(self.blocks)

    @property
    def n_dof(self) -> int:
        return self._n_dof

    @property
    def n_multipliers(self) -> int:
        return self.constraints.n_rows

    def append(self, model: SubstructureModel) -> SubstructureBlock:
        """Append a substructure at the free tip; returns its block.

        The first substructure's root frame is the fixed end (Eq. 5, or the
        clamped edge of Eq. 4); each later one's root frame is connected to
        the previous tip frame, node by node in the order the frames list
        their nodes (Eq. 2 between trusses, Eq. 1 between panels, the rigid
        fit from a truss to a panel). The two halves are :meth:`add_block`
        and :meth:`add_interface_rows`.
        """
        return self.add_interface_rows(self.add_block(model))

    def add_block(self, model: SubstructureModel) -> SubstructureBlock:
        """The block half of :meth:`append`: a reference to the type's matrices at the next DOF offset.

        Call :meth:`add_interface_rows` with the block right after it.
        """
        model.mass_matrix(self.mass_kind)  # fail early on a missing mass kind
        index = len(self.blocks) + 1
        if self.blocks:
            prev = self.blocks[-1]
            x_offset = prev.x_offset + prev.model.length
            xyz = np.array(model.node_xyz, dtype=np.float64)
            xyz[:, 0] += x_offset
            joint_matrix(prev.model, prev.global_node_xyz(), model, xyz)  # refuses frames that do not meet
        else:
            x_offset = 0.0
        block = SubstructureBlock(index=index, model=model, dof_offset=self.n_dof, x_offset=x_offset)
        self.blocks.append(block)
        self._n_dof += model.n_dof
        return block

    def add_interface_rows(self, block: SubstructureBlock) -> SubstructureBlock:
        """The constraint half of :meth:`append`: the boundary rows (first block) or the joint's."""
        index = block.index
        if self.blocks[-1] is not block or len(self.constraints.blocks) != index - 1:
            raise ValueError("interface rows must follow their block")
        root = block.global_frame_dofs("root").reshape(-1)
        if index == 1:
            dofs = root[:, None]
            coeffs = np.ones_like(dofs, dtype=np.float64)
            kind, subs = "boundary", (1,)
        else:
            prev = self.blocks[-2]
            tip = prev.global_frame_dofs("tip").reshape(-1)
            if joint_rule_of(prev.model, block.model).merges_nodes:  # J = I: the rows q_tip - q_root = 0
                dofs = np.column_stack([tip, root])
                coeffs = np.tile([1.0, -1.0], (dofs.shape[0], 1))
            else:
                j = joint_matrix(prev.model, prev.global_node_xyz(), block.model, block.global_node_xyz())
                dofs, coeffs = joint_rows(j, tip, root)
            kind, subs = "connection", (index - 1, index)
        dofs.setflags(write=False)
        coeffs.setflags(write=False)
        self.constraints.append(
            ConstraintBlock(row_offset=self.constraints.n_rows, dofs=dofs, coeffs=coeffs, kind=kind, substructures=subs)
        )
        return block

    # -- global matrices, on demand ------------------------------------------
    def _blkdiag(self, pick) -> sp.csr_matrix:
        return sp.block_diag([pick(b.model) for b in self.blocks], format="csr")

    def mass_matrix(self) -> sp.csr_matrix:
        """Global M, shape (n_dof, n_dof), kg."""
        return self._blkdiag(lambda m: m.mass_matrix(self.mass_kind))

    def stiffness_matrix(self) -> sp.csr_matrix:
        """Global K, shape (n_dof, n_dof), N/m."""
        return self._blkdiag(lambda m: m.stiffness)

    def damping_matrix(self) -> sp.csr_matrix:
        """Global C, shape (n_dof, n_dof), N·s/m."""
        return self._blkdiag(lambda m: m.damping)

    def constraint_matrix(self) -> sp.csr_matrix:
        """Φ, shape (n_multipliers, n_dof)."""
        return self.constraints.matrix(self.n_dof)

    def constraint_null_space(self) -> sp.csr_matrix:
        """T with Φ T = 0, shape (n_dof, n_dof - n_multipliers)."""
        return self.constraints.null_space_basis(self.n_dof)

    # -- inputs and outputs (docs/model.md section 4) -----------------------------
    def frame_z_dofs(self, frame: str) -> np.ndarray:
        """Global z DOF of a frame's nodes for every substructure, shape (N, n_frame_nodes).

        The z DOF is a truss node's z, a plate node's w. Needs the same node
        count in every substructure's frame (see :meth:`frame_z_dof_lists`).
        """
        return np.vstack([b.frame_z_dofs(frame) for b in self.blocks])

    def frame_z_dof_lists(self, frame: str) -> list:
        """As :meth:`frame_z_dofs`, one array per substructure (frames of any size)."""
        return [b.frame_z_dofs(frame) for b in self.blocks]

    def frame_force_matrix(self, frame: str) -> sp.csr_matrix:
        """Maps total z forces on each substructure's frame (N,) to F (n_dof,).

        Each total force is split equally over the frame's nodes (docs/model.md
        sections 4 and 8). Shape (n_dof, N).
        """
        lists = self.frame_z_dof_lists(frame)
        rows = np.concatenate(lists)
        cols = np.repeat(np.arange(len(lists)), [d.size for d in lists])
        vals = np.concatenate([np.full(d.size, 1.0 / d.size) for d in lists])
        return sp.csr_matrix((vals, (rows, cols)), shape=(self.n_dof, len(lists)))

    def global_node_xyz(self) -> np.ndarray:
        """Undeformed coordinates of every node, shape (n_dof/3, 3), m."""
        return np.vstack([b.global_node_xyz() for b in self.blocks])


def build_structure(models: Sequence[SubstructureModel], mass_kind: str = defaults.MASS) -> MDMAStructure:
    """An MDMA structure with the given substructures appended in order."""
    structure = MDMAStructure(mass_kind)
    for model in models:
        structure.append(model)
    return structure
