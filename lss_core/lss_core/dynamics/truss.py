"""Pin-jointed rod trusses: geometry of the bay pattern and matrix assembly.

docs/model.md section 2. Rod element with nodes a, b, unit vector e, length L::

    k = (E A / L) [[e eᵀ, -e eᵀ], [-e eᵀ, e eᵀ]]
    m = (ρ A L / 6) [[2 I, I], [I, 2 I]]      consistent
    m = (ρ A L / 2) I6                        lumped
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from lss_core.dynamics.substructure import DOF_PER_NODE, SubstructureModel, model_hash

#: Corner (y, z) positions of a square frame of unit half-width, c = 0..3.
_CORNER_SIGNS = np.array([(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)])


@dataclass(frozen=True)
class TrussSpec:
    """Everything a truss substructure's matrices are computed from (SI units).

    Attributes
    ----------
    node_xyz : ndarray, shape (n_nodes, 3), m
    rods : ndarray of int, shape (n_rods, 2)
    youngs_modulus : float, Pa
    density : float, kg/m³
    area : float, rod cross-section, m²
    damping_beta : float, s; C̄ = β K̄
    frames : mapping name -> tuple of local node indices
    length : float, m; x offset between consecutive substructures
    poisson_ratio : float; stored, unused by rods
    """

    node_xyz: np.ndarray
    rods: np.ndarray
    youngs_modulus: float
    density: float
    area: float
    damping_beta: float
    frames: Mapping[str, tuple]
    length: float
    poisson_ratio: float = 0.0


def bay_truss_geometry(bays: int, bay_length: float, width: float):
    """Nodes and rods of the square-section bay truss of docs/model.md section 2.

    Frame f (0..bays) holds corners c = 0..3 at x = bay_length·f; local node
    n = 4 f + c. Returns ``(node_xyz (4(bays+1), 3), rods (n_rods, 2))`` with
    the rods ordered longerons, battens, side-face diagonals, frame diagonals.
    """
    frames = np.arange(bays + 1)
    half = 0.5 * width
    xyz = np.zeros((4 * (bays + 1), 3))
    xyz[:, 0] = np.repeat(bay_length * frames, 4)
    xyz[:, 1:] = np.tile(half * _CORNER_SIGNS, (bays + 1, 1))

    def node(f, c):
        return 4 * f + c

    f_bay = np.repeat(np.arange(bays), 4)
    c_bay = np.tile(np.arange(4), bays)
    f_all = np.repeat(frames, 4)
    c_all = np.tile(np.arange(4), bays + 1)
    longerons = np.column_stack([node(f_bay, c_bay), node(f_bay + 1, c_bay)])
    battens = np.column_stack([node(f_all, c_all), node(f_all, (c_all + 1) % 4)])
    side_diagonals = np.column_stack([node(f_bay, c_bay), node(f_bay + 1, (c_bay + 1) % 4)])
    frame_diagonals = np.column_stack([node(frames, 0), node(frames, 2)])
    rods = np.vstack([longerons, battens, side_diagonals, frame_diagonals]).astype(np.int64)
    return xyz, rods


def frame_nodes(frame: int) -> tuple:
    """Local node indices of frame ``frame`` of a bay truss (corners 0..3)."""
    return tuple(4 * frame + c for c in range(4))


def rod_matrices(node_xyz, rods, youngs_modulus, density, area):
    """Assemble the stiffness and both mass matrices of a rod truss.

    Returns ``(K, M_consistent, M_lumped)``, CSR, shape (3 n_nodes, 3 n_nodes),
    in N/m and kg. Vectorised over elements.
    """
    node_xyz = np.asarray(node_xyz, dtype=np.float64)
    rods = np.asarray(rods, dtype=np.int64)
    n_dof = DOF_PER_NODE * node_xyz.shape[0]
    d = node_xyz[rods[:, 1]] - node_xyz[rods[:, 0]]
    length = np.linalg.norm(d, axis=1)
    if np.any(length <= 0.0):
        bad = int(np.flatnonzero(length <= 0.0)[0])
        raise ValueError(f"rod {bad} {rods[bad].tolist()} has zero length")
    e = d / length[:, None]
    eet = e[:, :, None] * e[:, None, :]  # (n_rods, 3, 3)
    k_el = (youngs_modulus * area / length)[:, None, None] * eet
    k_block = _rod_block(k_el, -k_el)
    eye = np.broadcast_to(np.eye(3), eet.shape)
    mc = (density * area * length / 6.0)[:, None, None]
    m_cons = _rod_block(2.0 * mc * eye, mc * eye)
    ml = (density * area * length / 2.0)[:, None, None]
    m_lump = _rod_block(ml * eye, 0.0 * eye)

    dofs = (DOF_PER_NODE * rods[:, :, None] + np.arange(DOF_PER_NODE)).reshape(-1, 6)
    rows = np.repeat(dofs, 6, axis=1).ravel()
    cols = np.tile(dofs, (1, 6)).ravel()

    def assemble(blocks):
        mat = sp.coo_matrix((blocks.ravel(), (rows, cols)), shape=(n_dof, n_dof)).tocsr()
        mat.sum_duplicates()
        mat.eliminate_zeros()
        mat.sort_indices()
        return mat

    return assemble(k_block), assemble(m_cons), assemble(m_lump)


def _rod_block(diag, off):
    """Element 6x6 blocks [[diag, off], [off, diag]] for arrays (n, 3, 3)."""
    n = diag.shape[0]
    out = np.empty((n, 6, 6))
    out[:, :3, :3] = diag
    out[:, 3:, 3:] = diag
    out[:, :3, 3:] = off
    out[:, 3:, :3] = off
    return out


def build_truss_model(type_name: str, spec: TrussSpec) -> SubstructureModel:
    """Compute a truss substructure's matrices from its spec."""
    k, m_cons, m_lump = rod_matrices(spec.node_xyz, spec.rods, spec.youngs_modulus, spec.density, spec.area)
    c = (spec.damping_beta * k).tocsr()
    mass = {"consistent": m_cons, "lumped": m_lump}
    frames = {name: tuple(int(n) for n in nodes) for name, nodes in spec.frames.items()}
    node_xyz = np.array(spec.node_xyz, dtype=np.float64)
    rods = np.array(spec.rods, dtype=np.int64)
    node_xyz.setflags(write=False)
    rods.setflags(write=False)
    parameters = {
        "youngs_modulus": float(spec.youngs_modulus),
        "density": float(spec.density),
        "area": float(spec.area),
        "damping_beta": float(spec.damping_beta),
        "poisson_ratio": float(spec.poisson_ratio),
    }
    return SubstructureModel(
        type_name=type_name,
        node_xyz=node_xyz,
        rods=rods,
        frames=frames,
        length=float(spec.length),
        mass=mass,
        stiffness=k,
        damping=c,
        parameters=parameters,
        content_hash=model_hash(node_xyz, rods, frames, spec.length, mass, k, c),
    )


def truss_bay13_spec() -> TrussSpec:
    """The paper's Table 1 truss (docs/model.md section 2), for tests and defaults.

    The database's seed YAML is the source of truth for runs; this mirrors
    it so core tests can run without a database.
    """
    xyz, rods = bay_truss_geometry(13, 1.5, 1.5)
    return TrussSpec(
        node_xyz=xyz,
        rods=rods,
        youngs_modulus=70e9,
        density=2700.0,
        area=1e-4,
        damping_beta=0.002,
        frames={"root": frame_nodes(0), "tip": frame_nodes(13), "sensor": frame_nodes(7), "actuator": frame_nodes(7)},
        length=19.5,
        poisson_ratio=0.27,
    )


def rigid_body_mode_count(stiffness, rel_tol: float = 1e-9) -> int:
    """Number of zero-energy modes of a free stiffness matrix (dense eigvalsh)."""
    w = np.linalg.eigvalsh(np.asarray(sp.csr_matrix(stiffness).todense()))
    scale = max(abs(w).max(), 1e-300)
    return int(np.sum(np.abs(w) <= rel_tol * scale))
