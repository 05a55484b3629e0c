"""The traditional approach (TDMA): one merged-node model, rebuilt every stage.

docs/model.md section 3: node (s, tip, c) and (s+1, root, c) are one node; all
rods of all substructures are assembled from their element formulas (the
interface battens and frame diagonals thus count twice, as in MDMA); the
first root frame's DOF are removed. Nothing is taken from the MDMA blocks:
the matrices are recomputed from geometry and material.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from lss_core import defaults
from lss_core.dynamics.mdma_integrator import INPUT_FRAMES
from lss_core.dynamics.rigid_attach import rigid_attachment_state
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
        Full DOF indices kept (the fixed root frame removed); the model's DOF
        i is full DOF ``free_dofs[i]``.
    mass, damping, stiffness : csr_matrix (n, n)
    """

    models: tuple
    node_map: list
    node_xyz: np.ndarray
    free_dofs: np.ndarray
    mass: sp.csr_matrix
    damping: sp.csr_matrix
    stiffness: sp.csr_matrix

    @property
    def n_dof(self) -> int:
        return int(self.free_dofs.size)

    def _reduced(self, full_dofs: np.ndarray) -> np.ndarray:
        pos = np.full(DOF_PER_NODE * self.node_xyz.shape[0], -1, dtype=np.int64)
        pos[self.free_dofs] = np.arange(self.free_dofs.size)
        out = pos[full_dofs]
        if np.any(out < 0):
            raise ValueError("frame lies on the fixed root frame")
        return out

    def frame_z_dofs(self, frame: str) -> np.ndarray:
        """Reduced z DOF of a frame's nodes per substructure, (N, n_frame_nodes)."""
        full = [DOF_PER_NODE * nm[list(m.frames[frame])] + 2 for m, nm in zip(self.models, self.node_map)]
        return self._reduced(np.vstack(full))

    def frame_force_matrix(self) -> sp.csr_matrix:
        """B mapping ravelled (N, len(INPUT_FRAMES)) frame forces to F, (n, 2N)."""
        rows, cols, vals = [], [], []
        n_in = len(INPUT_FRAMES)
        for j, frame in enumerate(INPUT_FRAMES):
            dofs = self.frame_z_dofs(frame)
            k = dofs.shape[1]
            rows.append(dofs.ravel())
            cols.append(np.repeat(np.arange(dofs.shape[0]) * n_in + j, k))
            vals.append(np.full(dofs.size, 1.0 / k))
        return sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(self.n_dof, n_in * len(self.models)),
        )


def build_tdma(models: Sequence[SubstructureModel], mass_kind: str = defaults.MASS) -> TDMAModel:
    """Assemble the merged model of substructures ``models`` from scratch."""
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
        """Rebuild the merged model with ``model`` attached; then :meth:`initialize`."""
        old = self.model
        new = build_tdma([*list(old.models), model], self.mass_kind)
        prev_model, prev_map = old.models[-1], old.node_map[-1]
        tip_nodes = prev_map[list(prev_model.frames["tip"])]
        tip_full = (DOF_PER_NODE * tip_nodes[:, None] + np.arange(DOF_PER_NODE)).ravel()
        q_full = np.zeros(DOF_PER_NODE * new.node_xyz.shape[0])
        v_full = np.zeros_like(q_full)
        q_full[old.free_dofs] = self.q
        v_full[old.free_dofs] = self.v
        new_xyz = new.node_xyz[new.node_map[-1]]
        q_new, v_new = rigid_attachment_state(
            old.node_xyz[tip_nodes], q_full[tip_full], v_full[tip_full], new_xyz, model.frames["root"]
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

    def constraint_residuals(self):
        """Merged nodes satisfy the interface conditions exactly: (0, 0)."""
        return 0.0, 0.0
