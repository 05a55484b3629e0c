"""Rectangular Kirchhoff plate panels: the ACM element and panel matrix assembly.

docs/model.md section 8. A panel of a x b (m) in the local x-y plane is
meshed with nx x ny four-node ACM (Adini-Clough-Melosh) rectangles. Each
node carries three DOF in the order (w, θx, θy) with θx = +∂w/∂y and
θy = -∂w/∂x (w along +z, right-hand rotations about +x and +y). The
element's deflection is the 12-term polynomial

    1, x, y, x², xy, y², x³, x²y, xy², y³, x³y, xy³

fitted to the 12 nodal DOF. Stiffness from the Kirchhoff bending energy
with D = E h³ / (12 (1 - ν²)); consistent mass ρ h ∫ Nᵀ N dA
(translational only, no rotary inertia). Both are integrated exactly with
a 5 x 5 Gauss rule (the integrands are at most of degree 6 per direction).

Node numbering: node n = i (ny + 1) + j sits at (x, y) = (i a/nx, j b/ny),
i = 0..nx, j = 0..ny, so the edge x = 0 is nodes 0..ny and the edge x = a
the last ny + 1 nodes, both in ascending y. Local DOF 3 n + {0: w, 1: θx,
2: θy}.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse as sp

from lss_core.dynamics.substructure import DOF_PER_NODE, SubstructureModel, model_hash

#: Exponents (p, q) of the ACM polynomial terms ξ^p η^q, in the order of the module docstring.
ACM_TERMS = ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2), (3, 0), (2, 1), (1, 2), (0, 3), (3, 1), (1, 3))

#: Corners of the element in unit coordinates (ξ, η), counter-clockwise from (0, 0).
ELEMENT_CORNERS = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))

#: Gauss points per direction: exact for polynomials of degree 9, above the degree-6 mass integrand.
GAUSS_POINTS = 5

#: Free-plate zero-energy modes: w translation and the two rotations.
PLATE_RIGID_BODY_MODES = 3


@dataclass(frozen=True)
class PlateSpec:
    """Everything a panel's matrices are computed from (SI units).

    Attributes
    ----------
    size_x, size_y : float, m; the panel's side a along x (the assembly direction) and b along y
    elements_x, elements_y : int; the mesh nx x ny
    thickness : float, m
    youngs_modulus : float, Pa
    poisson_ratio : float, 0 < ν < 0.5
    density : float, kg/m³
    damping_beta : float, s; C̄ = β K̄
    gap : float, m; the rigid link l_c between this panel's tip edge and the next root edge (Eq. 1)
    frames : mapping name -> tuple of local node indices
    """

    size_x: float
    size_y: float
    elements_x: int
    elements_y: int
    thickness: float
    youngs_modulus: float
    poisson_ratio: float
    density: float
    damping_beta: float
    gap: float
    frames: Mapping[str, tuple]

    @property
    def flexural_rigidity(self) -> float:
        """D = E h³ / (12 (1 - ν²)), N·m."""
        return self.youngs_modulus * self.thickness**3 / (12.0 * (1.0 - self.poisson_ratio**2))


def plate_grid(size_x: float, size_y: float, nx: int, ny: int):
    """Nodes and elements of an nx x ny rectangular mesh.

    Returns ``(node_xyz ((nx+1)(ny+1), 3) m, elements (nx ny, 4))``; each
    element lists its corners counter-clockwise from its (min x, min y) corner.
    """
    i, j = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="ij")
    xyz = np.zeros(((nx + 1) * (ny + 1), 3))
    xyz[:, 0] = (i * (size_x / nx)).ravel()
    xyz[:, 1] = (j * (size_y / ny)).ravel()
    ei, ej = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    n0 = (ei * (ny + 1) + ej).ravel()
    elements = np.column_stack([n0, n0 + ny + 1, n0 + ny + 2, n0 + 1]).astype(np.int64)
    return xyz, elements


def _terms(xi, eta, dxi: int = 0, deta: int = 0) -> np.ndarray:
    """Derivative d^dxi/dξ d^deta/dη of every ACM term at points; shape (n_points, 12)."""
    xi, eta = np.atleast_1d(xi).astype(float), np.atleast_1d(eta).astype(float)
    out = np.zeros((xi.size, len(ACM_TERMS)))
    for k, (p, q) in enumerate(ACM_TERMS):
        if p < dxi or q < deta:
            continue
        cp = np.prod(np.arange(p, p - dxi, -1)) if dxi else 1.0
        cq = np.prod(np.arange(q, q - deta, -1)) if deta else 1.0
        out[:, k] = cp * cq * xi ** (p - dxi) * eta ** (q - deta)
    return out


def _shape_coefficients(dx: float, dy: float) -> np.ndarray:
    """Polynomial coefficients of the 12 shape functions, (12 terms, 12 DOF).

    Column c holds the polynomial whose DOF c is 1 and the others 0, with the
    nodal DOF (w, ∂w/∂y, -∂w/∂x) and ∂/∂x = (1/dx) ∂/∂ξ, ∂/∂y = (1/dy) ∂/∂η.
    """
    xi = np.array([c[0] for c in ELEMENT_CORNERS])
    eta = np.array([c[1] for c in ELEMENT_CORNERS])
    dofs = np.empty((12, 12))
    dofs[0::3] = _terms(xi, eta)
    dofs[1::3] = _terms(xi, eta, deta=1) / dy
    dofs[2::3] = -_terms(xi, eta, dxi=1) / dx
    return np.linalg.inv(dofs)


@lru_cache(maxsize=32)
def acm_element(dx: float, dy: float, flexural_rigidity: float, poisson_ratio: float, areal_density: float):
    """Stiffness (N/m, N, N·m entries) and consistent mass (kg) of one dx x dy ACM element.

    Returns ``(k, m)``, each (12, 12), DOF order (w, θx, θy) per corner, corners
    counter-clockwise from (0, 0). ``areal_density`` is ρ h, kg/m².
    """
    g, wg = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    g, wg = 0.5 * (g + 1.0), 0.5 * wg
    xi, eta = (a.ravel() for a in np.meshgrid(g, g, indexing="ij"))
    weight = np.outer(wg, wg).ravel() * dx * dy
    coef = _shape_coefficients(dx, dy)
    n = _terms(xi, eta) @ coef  # (n_gauss, 12)
    w_xx = _terms(xi, eta, dxi=2) @ coef / dx**2
    w_yy = _terms(xi, eta, deta=2) @ coef / dy**2
    w_xy = _terms(xi, eta, dxi=1, deta=1) @ coef / (dx * dy)
    curv = np.stack([w_xx, w_yy, 2.0 * w_xy], axis=1)  # (n_gauss, 3, 12)
    nu = poisson_ratio
    d_mat = flexural_rigidity * np.array([[1.0, nu, 0.0], [nu, 1.0, 0.0], [0.0, 0.0, 0.5 * (1.0 - nu)]])
    k = np.einsum("g,gai,ab,gbj->ij", weight, curv, d_mat, curv)
    m = areal_density * np.einsum("g,gi,gj->ij", weight, n, n)
    return 0.5 * (k + k.T), 0.5 * (m + m.T)


def plate_matrices(spec: PlateSpec):
    """Assemble a panel's stiffness and mass matrices.

    Returns ``(K, M_consistent, M_lumped)``, CSR, shape (3 n_nodes, 3 n_nodes).
    ``M_lumped`` is the HRZ lumping of the consistent matrix (its diagonal,
    scaled so the w entries sum to the panel mass; the rotations scaled alike),
    diagonal and positive definite.
    """
    nx, ny = spec.elements_x, spec.elements_y
    xyz, elements = plate_grid(spec.size_x, spec.size_y, nx, ny)
    k_el, m_el = acm_element(
        spec.size_x / nx,
        spec.size_y / ny,
        spec.flexural_rigidity,
        spec.poisson_ratio,
        spec.density * spec.thickness,
    )
    n_dof = DOF_PER_NODE * xyz.shape[0]
    dofs = (DOF_PER_NODE * elements[:, :, None] + np.arange(DOF_PER_NODE)).reshape(-1, 12)
    rows = np.repeat(dofs, 12, axis=1).ravel()
    cols = np.tile(dofs, (1, 12)).ravel()

    def assemble(block):
        data = np.broadcast_to(block.ravel(), (elements.shape[0], 144)).ravel()
        mat = sp.coo_matrix((data, (rows, cols)), shape=(n_dof, n_dof)).tocsr()
        mat.sum_duplicates()
        mat.eliminate_zeros()
        mat.sort_indices()
        return mat

    k, m = assemble(k_el), assemble(m_el)
    diag = m.diagonal()
    total = spec.density * spec.thickness * spec.size_x * spec.size_y
    lumped = sp.diags(diag * (total / diag[0::3].sum())).tocsr()
    return k, m, lumped


def build_plate_model(type_name: str, spec: PlateSpec) -> SubstructureModel:
    """Compute a panel's matrices from its spec (C̄ = β K̄)."""
    k, m_cons, m_lump = plate_matrices(spec)
    c = (spec.damping_beta * k).tocsr()
    mass = {"consistent": m_cons, "lumped": m_lump}
    xyz, elements = plate_grid(spec.size_x, spec.size_y, spec.elements_x, spec.elements_y)
    frames = {name: tuple(int(n) for n in nodes) for name, nodes in spec.frames.items()}
    rods = np.zeros((0, 2), dtype=np.int64)
    for arr in (xyz, elements, rods):
        arr.setflags(write=False)
    length = float(spec.size_x + spec.gap)
    parameters = {
        "youngs_modulus": float(spec.youngs_modulus),
        "density": float(spec.density),
        "poisson_ratio": float(spec.poisson_ratio),
        "thickness": float(spec.thickness),
        "damping_beta": float(spec.damping_beta),
        "flexural_rigidity": float(spec.flexural_rigidity),
        "size_x": float(spec.size_x),
        "size_y": float(spec.size_y),
        "elements_x": int(spec.elements_x),
        "elements_y": int(spec.elements_y),
        "gap": float(spec.gap),
    }
    return SubstructureModel(
        type_name=type_name,
        node_xyz=xyz,
        rods=rods,
        frames=frames,
        length=length,
        mass=mass,
        stiffness=k,
        damping=c,
        parameters=parameters,
        content_hash=model_hash(xyz, rods, frames, length, mass, k, c, elements),
        kind="plate",
        elements=elements,
    )


def edge_nodes(node_xyz, x: float | None = None, y: float | None = None, tol: float = 1e-9) -> tuple:
    """Local indices of the nodes on the line x = const (and/or y = const), ascending.

    ``tol`` is relative to the panel's largest coordinate (at least 1 m).
    """
    xyz = np.asarray(node_xyz, dtype=np.float64)
    scale = max(1.0, float(np.abs(xyz).max()))
    hit = np.ones(xyz.shape[0], dtype=bool)
    if x is not None:
        hit &= np.abs(xyz[:, 0] - x) <= tol * scale
    if y is not None:
        hit &= np.abs(xyz[:, 1] - y) <= tol * scale
    return tuple(int(n) for n in np.flatnonzero(hit))


def panel_spec(
    size_x: float = 2.0,
    size_y: float = 1.0,
    elements_x: int = 8,
    elements_y: int = 4,
    thickness: float = 0.01,
    youngs_modulus: float = 70e9,
    poisson_ratio: float = 0.3,
    density: float = 2700.0,
    damping_beta: float = 0.002,
    gap: float = 0.02,
) -> PlateSpec:
    """A panel with the standard frames; the defaults are ``panel_2x1`` (docs/model.md section 8).

    root: the edge x = 0; tip: the edge x = a; sensor and actuator: the
    centre node (a/2, b/2) (even element counts put a node there).
    """
    xyz, _ = plate_grid(size_x, size_y, elements_x, elements_y)
    centre = edge_nodes(xyz, 0.5 * size_x, 0.5 * size_y)
    frames = {
        "root": edge_nodes(xyz, x=0.0),
        "tip": edge_nodes(xyz, x=size_x),
        "sensor": centre,
        "actuator": centre,
    }
    return PlateSpec(
        size_x,
        size_y,
        elements_x,
        elements_y,
        thickness,
        youngs_modulus,
        poisson_ratio,
        density,
        damping_beta,
        gap,
        frames,
    )


def plate_rigid_modes(node_xyz) -> np.ndarray:
    """The 3 rigid motions of a plate's nodes, (3 n_nodes, 3): w = 1; rotation about x; about y.

    Rotation θ about x: w = θ y, θx = θ; about y: w = -θ x, θy = θ (the DOF signs of section 8).
    """
    xyz = np.asarray(node_xyz, dtype=np.float64)
    r = np.zeros((xyz.shape[0], 3, 3))
    r[:, 0, 0] = 1.0
    r[:, 0, 1], r[:, 1, 1] = xyz[:, 1], 1.0
    r[:, 0, 2], r[:, 2, 2] = -xyz[:, 0], 1.0
    return r.reshape(-1, 3)
