"""The traditional approach (TDMA): one coupled model, rebuilt every stage.

docs/model.md section 3: node (s, tip, c) and (s+1, root, c) are one node; all
rods of all substructures are assembled from their element formulas (the
interface battens and frame diagonals thus count twice, as in MDMA); the
first root frame's DOF are removed. Nothing is taken from the MDMA blocks:
the matrices are recomputed from geometry and material.

Panels (section 8) are joined through a gap, so their nodes are not merged:
the root-edge DOF of panel s+1 are *eliminated*, expressed through panel s's
tip-edge DOF by the joint's map (``q_root = J q_tip``, Eq. 1, or the
truss-to-panel rigid fit), and the first root edge's DOF are removed (Eq. 4).
With T the expansion from the kept DOF to all DOF, the model is
``Tᵀ K T``, ``Tᵀ M T``, ``Tᵀ C T``, and no multiplier remains. Which joints
merge and how each kind's elements are assembled come from
:mod:`lss_core.elements`; :func:`build_tdma` is the one builder for every kind.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from lss_core import defaults
from lss_core.dynamics.joints import joint_matrix, joint_rule_of
from lss_core.dynamics.mdma_integrator import INPUT_FRAMES
from lss_core.dynamics.sparse_integrator import SparseIntegrator
from lss_core.dynamics.substructure import DOF_PER_NODE, SubstructureModel
from lss_core.elements.base import Attachment
from lss_core.elements.registry import element_kind


@dataclass
class TDMAModel:
    """The merged, coupled model of a stage.

    Attributes
    ----------
    node_map : list of ndarray
        Per substructure, the global node index of each local node.
    node_xyz : ndarray (n_nodes, 3), m
    free_dofs : ndarray
        Full DOF indices kept (the fixed root frame and the eliminated panel
        root edges removed); the model's DOF i is full DOF ``free_dofs[i]``.
    mass, damping, stiffness : csr_matrix (n, n)
    slave_dofs : ndarray
        Full DOF indices eliminated by a panel joint (none for trusses).
    slave_map : csr_matrix (n_slaves, n)
        Their values from the kept DOF: ``full[slave_dofs] = slave_map @ q``.
    """

    models: tuple
    node_map: list
    node_xyz: np.ndarray
    free_dofs: np.ndarray
    mass: sp.csr_matrix
    damping: sp.csr_matrix
    stiffness: sp.csr_matrix
    slave_dofs: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    slave_map: sp.csr_matrix | None = None

    @property
    def n_dof(self) -> int:
        return int(self.free_dofs.size)

    def expand(self, q: np.ndarray) -> np.ndarray:
        """All DOF (3 n_nodes,) from the kept ones q (n,): fixed DOF 0, eliminated ones from their joint."""
        full = np.zeros(DOF_PER_NODE * self.node_xyz.shape[0])
        full[self.free_dofs] = q
        if self.slave_dofs.size:
            full[self.slave_dofs] = self.slave_map @ q
        return full

    def _reduced(self, full_dofs: np.ndarray) -> np.ndarray:
        pos = np.full(DOF_PER_NODE * self.node_xyz.shape[0], -1, dtype=np.int64)
        pos[self.free_dofs] = np.arange(self.free_dofs.size)
        out = pos[full_dofs]
        if np.any(out < 0):
            raise ValueError("frame lies on the fixed root frame")
        return out

    def frame_z_dof_lists(self, frame: str) -> list:
        """Reduced z DOF (a truss's z, a plate's w) of a frame's nodes, one array per substructure."""
        return [
            self._reduced(DOF_PER_NODE * nm[list(m.frames[frame])] + m.z_component)
            for m, nm in zip(self.models, self.node_map)
        ]

    def frame_z_dofs(self, frame: str) -> np.ndarray:
        """Reduced z DOF of a frame's nodes per substructure, (N, n_frame_nodes) (frames of one size)."""
        return np.vstack(self.frame_z_dof_lists(frame))

    def frame_force_matrix(self) -> sp.csr_matrix:
        """B mapping ravelled (N, len(INPUT_FRAMES)) frame forces to F, (n, 2N)."""
        rows, cols, vals = [], [], []
        n_in = len(INPUT_FRAMES)
        for j, frame in enumerate(INPUT_FRAMES):
            for s, dofs in enumerate(self.frame_z_dof_lists(frame)):
                rows.append(dofs)
                cols.append(np.full(dofs.size, s * n_in + j))
                vals.append(np.full(dofs.size, 1.0 / dofs.size))
        return sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(self.n_dof, n_in * len(self.models)),
        )


def build_tdma(models: Sequence[SubstructureModel], mass_kind: str = defaults.MASS) -> TDMAModel:
    """Assemble the merged model of substructures ``models`` from scratch (any kinds).

    Each joint is its kinds' rule (:func:`lss_core.elements.joint_rule`): a
    rule that merges nodes numbers the new root frame as the previous tip
    frame; any other keeps the new nodes and eliminates the root DOF through
    J. Each kind assembles its elements from geometry and material
    (:meth:`ElementKind.element_matrices <lss_core.elements.base.ElementKind.element_matrices>`),
    C = β K per substructure. When no joint eliminates DOF the chain is one
    mesh: substructures of one kind and batch key (a truss's material) are
    assembled by one call, so stage N costs O(N), and the model is the
    submatrix of the kept DOF. Otherwise each substructure is assembled on its
    own and the model is projected by T. (The order of these sums decides the
    round-off of the entries at merged nodes: TDMA results stay bit-for-bit
    reproducible only with it.)
    """
    rules = [joint_rule_of(models[s - 1], models[s]) for s in range(1, len(models))]
    node_map, xyz_parts = [], []
    n_nodes, x_offset = 0, 0.0
    for s, model in enumerate(models):
        local = np.empty(model.n_nodes, dtype=np.int64)
        own = np.ones(model.n_nodes, dtype=bool)
        if s > 0 and rules[s - 1].merges_nodes:
            root = list(model.frames["root"])
            local[root] = node_map[s - 1][list(models[s - 1].frames["tip"])]
            own[root] = False
        local[own] = n_nodes + np.arange(own.sum())
        n_nodes += int(own.sum())
        xyz = np.array(model.node_xyz, dtype=np.float64)
        xyz[:, 0] += x_offset
        xyz_parts.append(xyz[own])
        node_map.append(local)
        x_offset += model.length
    node_xyz = np.vstack(xyz_parts)
    n_full = DOF_PER_NODE * n_nodes
    one_mesh = all(rule.merges_nodes for rule in rules)

    # The element matrices from geometry and material, batch by batch (see the docstring).
    batches: dict = {}
    for s, model in enumerate(models):
        kind = element_kind(model.kind)
        key = kind.batch_key(model) if one_mesh else None
        batches.setdefault((kind.name, key) if key is not None else s, (kind, []))[1].append(s)
    k_full = m_full = c_full = None
    for kind, members in batches.values():
        k, m_cons, m_lump = kind.element_matrices(node_xyz, [(models[s], node_map[s]) for s in members])
        m = m_cons if mass_kind == "consistent" else m_lump
        c = models[members[0]].parameters["damping_beta"] * k
        k_full = k if k_full is None else k_full + k
        m_full = m if m_full is None else m_full + m
        c_full = c if c_full is None else c_full + c

    # Eliminated DOF: the first root frame (fixed) and every root of a joint that does not merge.
    fixed = _node_dofs(node_map[0][list(models[0].frames["root"])])
    slaves, maps = [], []
    for s in range(1, len(models)):
        if rules[s - 1].merges_nodes:
            continue
        prev, model = models[s - 1], models[s]
        j = joint_matrix(prev, node_xyz[node_map[s - 1]], model, node_xyz[node_map[s]])
        slaves.append(_node_dofs(node_map[s][list(model.frames["root"])]))
        maps.append((j, _node_dofs(node_map[s - 1][list(prev.frames["tip"])])))
    if not slaves:
        keep = np.setdiff1d(np.arange(n_full), fixed)
        sub = lambda a: a[keep][:, keep].tocsr()
        return TDMAModel(tuple(models), node_map, node_xyz, keep, sub(m_full), sub(c_full), sub(k_full))
    slave_dofs = np.concatenate(slaves)
    keep = np.setdiff1d(np.arange(n_full), np.concatenate([fixed, slave_dofs]))
    # T: full = T q. A slave row is J times the tip rows of T (tips are kept DOF or, never, slaves).
    t = sp.csr_matrix((np.ones(keep.size), (keep, np.arange(keep.size))), shape=(n_full, keep.size))
    for (j, tip_dofs), root_dofs in zip(maps, slaves):
        t = _slave_rows(t, sp.csr_matrix(j) @ t[tip_dofs], root_dofs, n_full)
    t = t.tocsr()

    def project(a):
        return (t.T @ a @ t).tocsr()

    return TDMAModel(
        tuple(models),
        node_map,
        node_xyz,
        keep,
        project(m_full),
        project(c_full),
        project(k_full),
        slave_dofs,
        t[slave_dofs],
    )


def _node_dofs(nodes) -> np.ndarray:
    """The DOF of ``nodes``, node-major, (3 n,)."""
    return (DOF_PER_NODE * np.asarray(nodes)[:, None] + np.arange(DOF_PER_NODE)).ravel()


def _slave_rows(t: sp.csr_matrix, rows: sp.csr_matrix, root_dofs: np.ndarray, n_full: int) -> sp.csr_matrix:
    """T with ``rows`` (len(root_dofs), n) added at the rows ``root_dofs`` (which were empty)."""
    coo = rows.tocoo()
    return t + sp.csr_matrix((coo.data, (root_dofs[coo.row], coo.col)), shape=(n_full, t.shape[1]))


class TDMAIntegrator(SparseIntegrator):
    """Generalized-α on the TDMA model; :meth:`append` rebuilds it from scratch."""

    def __init__(
        self, models: Sequence[SubstructureModel], h=defaults.H, rho_inf=defaults.RHO_INF, mass_kind=defaults.MASS
    ):
        self.mass_kind = mass_kind
        self.model = build_tdma(models, mass_kind)
        super().__init__(
            self.model.mass, self.model.damping, self.model.stiffness, self.model.frame_force_matrix(), None, h, rho_inf
        )

    def append(self, model: SubstructureModel) -> None:
        """Rebuild the coupled model with ``model`` attached; then :meth:`initialize`."""
        old = self.model
        new = build_tdma([*list(old.models), model], self.mass_kind)
        prev_model, prev_map = old.models[-1], old.node_map[-1]
        tip_nodes = prev_map[list(prev_model.frames["tip"])]
        tip_full = (DOF_PER_NODE * tip_nodes[:, None] + np.arange(DOF_PER_NODE)).ravel()
        q_old, v_old = old.expand(self.q), old.expand(self.v)
        q_full = np.zeros(DOF_PER_NODE * new.node_xyz.shape[0])
        v_full = np.zeros_like(q_full)
        # Node numbering of the old substructures is kept by the rebuild (they come first, in order).
        q_full[: q_old.size], v_full[: v_old.size] = q_old, v_old
        new_xyz = new.node_xyz[new.node_map[-1]]

        def root_values():
            j = joint_matrix(prev_model, old.node_xyz[prev_map], model, new_xyz)
            return j @ q_full[tip_full], j @ v_full[tip_full]

        attach = Attachment(
            new_xyz=new_xyz,
            root_nodes=model.frames["root"],
            tip_xyz=old.node_xyz[tip_nodes],
            tip_q=q_full[tip_full],
            tip_v=v_full[tip_full],
            root_values=root_values,
        )
        q_new, v_new = element_kind(model.kind).attachment_state(attach)
        new_full = (DOF_PER_NODE * new.node_map[-1][:, None] + np.arange(DOF_PER_NODE)).ravel()
        q_full[new_full] = q_new.ravel()
        v_full[new_full] = v_new.ravel()
        self.model = new
        self.mass, self.damping, self.stiffness = new.mass, new.damping, new.stiffness
        self.input_matrix = new.frame_force_matrix()
        self.constraints = sp.csr_matrix((0, new.n_dof))
        self.lam = np.zeros(0)
        self.q, self.v = q_full[new.free_dofs], v_full[new.free_dofs]
        self._factor()

    def frame_z_dofs(self, frame: str) -> np.ndarray:
        return self.model.frame_z_dofs(frame)

    def frame_z_dof_lists(self, frame: str) -> list:
        return self.model.frame_z_dof_lists(frame)

    def constraint_residuals(self):
        """Merged nodes satisfy the interface conditions exactly: (0, 0)."""
        return 0.0, 0.0
