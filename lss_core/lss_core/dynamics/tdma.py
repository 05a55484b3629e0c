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
``Tᵀ K T``, ``Tᵀ M T``, ``Tᵀ C T``, and no multiplier remains.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from lss_core import defaults
from lss_core.dynamics.joints import joint_matrix
from lss_core.dynamics.mdma_integrator import INPUT_FRAMES
from lss_core.dynamics.plate import PlateSpec, plate_matrices
from lss_core.dynamics.rigid_attach import plate_attachment_state, rigid_attachment_state
from lss_core.dynamics.sparse_integrator import SparseIntegrator
from lss_core.dynamics.substructure import DOF_PER_NODE, SubstructureModel
from lss_core.dynamics.truss import rod_matrices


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
    """Assemble the merged model of substructures ``models`` from scratch."""
    if any(m.kind != "truss" for m in models):
        return _build_tdma_with_panels(models, mass_kind)
    node_map, xyz_parts = [], []
    n_nodes = 0
    x_offset = 0.0
    for s, model in enumerate(models):
        local = np.empty(model.n_nodes, dtype=np.int64)
        own = np.ones(model.n_nodes, dtype=bool)
        if s > 0:
            prev_model, prev_map = models[s - 1], node_map[s - 1]
            root = list(model.frames["root"])
            local[root] = prev_map[list(prev_model.frames["tip"])]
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
    # Every rod of every substructure, from its element formula, in one assembly per
    # distinct material (stage N costs O(N), not N sparse additions of growing matrices).
    by_material: dict[tuple, list] = {}
    for model, local in zip(models, node_map):
        p = model.parameters
        key = (p["youngs_modulus"], p["density"], p["area"], p["damping_beta"])
        by_material.setdefault(key, []).append(local[np.asarray(model.rods)])
    k_full = m_full = c_full = None
    for (youngs, density, area, beta), rods in by_material.items():
        k, m_cons, m_lump = rod_matrices(node_xyz, np.vstack(rods), youngs, density, area)
        m = m_cons if mass_kind == "consistent" else m_lump
        c = beta * k
        k_full = k if k_full is None else k_full + k
        m_full = m if m_full is None else m_full + m
        c_full = c if c_full is None else c_full + c
    fixed = DOF_PER_NODE * node_map[0][list(models[0].frames["root"])][:, None] + np.arange(DOF_PER_NODE)
    keep = np.setdiff1d(np.arange(n_full), fixed.ravel())
    sub = lambda a: a[keep][:, keep].tocsr()
    return TDMAModel(tuple(models), node_map, node_xyz, keep, sub(m_full), sub(c_full), sub(k_full))


def _plate_spec(model: SubstructureModel) -> PlateSpec:
    """A panel's spec from its stored parameters (geometry and material, not its matrices)."""
    p = model.parameters
    return PlateSpec(
        p["size_x"],
        p["size_y"],
        int(p["elements_x"]),
        int(p["elements_y"]),
        p["thickness"],
        p["youngs_modulus"],
        p["poisson_ratio"],
        p["density"],
        p["damping_beta"],
        p["gap"],
        model.frames,
    )


def _build_tdma_with_panels(models: Sequence[SubstructureModel], mass_kind: str) -> TDMAModel:
    """The coupled model of a chain with panels: trusses merged at their joints, panel roots eliminated."""
    node_map, xyz_parts = [], []
    n_nodes, x_offset = 0, 0.0
    for s, model in enumerate(models):
        local = np.empty(model.n_nodes, dtype=np.int64)
        own = np.ones(model.n_nodes, dtype=bool)
        if s > 0 and models[s - 1].kind == model.kind == "truss":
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

    def node_dofs(nodes):
        return (DOF_PER_NODE * np.asarray(nodes)[:, None] + np.arange(DOF_PER_NODE)).ravel()

    # Element matrices of every substructure from geometry and material, scattered to the full DOF.
    k_full = sp.csr_matrix((n_full, n_full))
    m_full, c_full = k_full.copy(), k_full.copy()
    for model, local in zip(models, node_map):
        p = model.parameters
        if model.kind == "truss":
            k, m_cons, m_lump = rod_matrices(
                node_xyz, local[np.asarray(model.rods)], p["youngs_modulus"], p["density"], p["area"]
            )
        else:
            k_loc, mc_loc, ml_loc = plate_matrices(_plate_spec(model))
            scatter = sp.csr_matrix(
                (np.ones(model.n_dof), (node_dofs(local), np.arange(model.n_dof))), shape=(n_full, model.n_dof)
            )
            k, m_cons, m_lump = (scatter @ a @ scatter.T for a in (k_loc, mc_loc, ml_loc))
        k_full = k_full + k
        m_full = m_full + (m_cons if mass_kind == "consistent" else m_lump)
        c_full = c_full + p["damping_beta"] * k
    # Eliminated DOF: the first root frame (fixed) and every root of a joint that is not a merge.
    fixed = node_dofs(node_map[0][list(models[0].frames["root"])])
    slaves, maps = [], []
    for s in range(1, len(models)):
        prev, model = models[s - 1], models[s]
        if prev.kind == model.kind == "truss":
            continue
        prev_xyz = node_xyz[node_map[s - 1]]
        new_xyz = node_xyz[node_map[s]]
        j = joint_matrix(prev, prev_xyz, model, new_xyz)
        slaves.append(node_dofs(node_map[s][list(model.frames["root"])]))
        maps.append((j, node_dofs(node_map[s - 1][list(prev.frames["tip"])])))
    slave_dofs = np.concatenate(slaves) if slaves else np.zeros(0, dtype=np.int64)
    keep = np.setdiff1d(np.arange(n_full), np.concatenate([fixed, slave_dofs]))
    # T: full = T q. A slave row is J times the tip rows of T (tips are kept DOF or, never, slaves).
    t = sp.csr_matrix((np.ones(keep.size), (keep, np.arange(keep.size))), shape=(n_full, keep.size))
    for (j, tip_dofs), root_dofs in zip(maps, slaves):
        t = _slave_rows(t, sp.csr_matrix(j) @ t[tip_dofs], root_dofs, n_full)
    t = t.tocsr()

    def project(a):
        return (t.T @ a @ t).tocsr()

    slave_map = t[slave_dofs] if slave_dofs.size else None
    return TDMAModel(
        tuple(models),
        node_map,
        node_xyz,
        keep,
        project(m_full),
        project(c_full),
        project(k_full),
        slave_dofs,
        slave_map,
    )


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
        if model.kind == "truss":
            q_new, v_new = rigid_attachment_state(
                old.node_xyz[tip_nodes], q_full[tip_full], v_full[tip_full], new_xyz, model.frames["root"]
            )
        else:
            j = joint_matrix(prev_model, old.node_xyz[prev_map], model, new_xyz)
            q_new, v_new = plate_attachment_state(
                new_xyz, model.frames["root"], j @ q_full[tip_full], j @ v_full[tip_full]
            )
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
