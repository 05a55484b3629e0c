"""The model of one substructure type, as stored in the substructure database.

A :class:`SubstructureModel` is immutable once built: MDMA appends copies of
its blocks and never changes them (docs/model.md section 1). Its ``kind``
names an element kind of :mod:`lss_core.elements`: ``"truss"`` (pin-jointed
rods, DOF (x, y, z) per node, section 2) or ``"plate"`` (ACM plate
elements, DOF (w, θx, θy) per node, section 8); every kind has 3 DOF per
node.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from lss_core import defaults
from lss_core.elements.registry import element_kind

#: Frame names every substructure type must define (docs/model.md sections 2-4).
REQUIRED_FRAMES = ("root", "tip", "sensor", "actuator")

#: DOF per node: (x, y, z) translations of a truss node, (w, θx, θy) of a plate node.
DOF_PER_NODE = 3


@dataclass(frozen=True)
class SubstructureModel:
    """One substructure type: geometry, elements, frames and its matrices.

    Attributes
    ----------
    type_name : str
        Name of the type in the database, e.g. ``"truss_bay13"``.
    node_xyz : ndarray, shape (n_nodes, 3)
        Node coordinates in the local frame, m.
    rods : ndarray of int, shape (n_rods, 2)
        Local node indices of each pin-jointed rod (none for a plate).
    frames : mapping str -> tuple of int
        Interface frames; each is a tuple of local node indices. ``root`` and
        ``tip`` are the connection frames (same node count, matched by
        position in the tuple), ``sensor``/``actuator`` the colocated
        measurement and actuation frame.
    length : float
        Offset along global x between consecutive substructures, m.
    mass : mapping str -> csr_matrix, shape (n_dof, n_dof)
        ``"consistent"`` and ``"lumped"`` mass matrices, kg.
    stiffness : csr_matrix, shape (n_dof, n_dof)
        Stiffness matrix K̄, N/m.
    damping : csr_matrix, shape (n_dof, n_dof)
        Damping matrix C̄, N·s/m.
    parameters : mapping
        The physical parameters the matrices came from (E, ρ, A, β, ...), SI.
    content_hash : str
        SHA-256 over geometry, elements, frames and matrices (hex), see
        :func:`model_hash`.
    kind : str
        The element kind (:func:`lss_core.elements.element_kind`): what the nodes' 3 DOF are.
    elements : ndarray of int, shape (n_elements, 4)
        A plate's four-node elements, corners counter-clockwise (none for a truss).
    """

    type_name: str
    node_xyz: np.ndarray
    rods: np.ndarray
    frames: Mapping[str, tuple]
    length: float
    mass: Mapping[str, sp.csr_matrix]
    stiffness: sp.csr_matrix
    damping: sp.csr_matrix
    parameters: Mapping[str, float] = field(default_factory=dict)
    content_hash: str = ""
    kind: str = "truss"
    elements: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), dtype=np.int64))

    @property
    def z_component(self) -> int:
        """The node DOF (0, 1, 2) that is the displacement along global z: 2 for a truss, 0 (w) for a plate."""
        return element_kind(self.kind).z_component

    @property
    def n_nodes(self) -> int:
        return int(self.node_xyz.shape[0])

    @property
    def n_dof(self) -> int:
        return DOF_PER_NODE * self.n_nodes

    def frame_dofs(self, frame: str, component: int | None = None) -> np.ndarray:
        """Local DOF indices of a frame's nodes.

        With ``component`` (a node DOF 0, 1, 2: x, y, z of a truss, w, θx, θy of a
        plate) the result has shape (n_frame_nodes,); without, shape
        (n_frame_nodes, 3) in node DOF order.
        """
        nodes = np.asarray(self.frames[frame], dtype=np.int64)
        dofs = DOF_PER_NODE * nodes[:, None] + np.arange(DOF_PER_NODE)[None, :]
        return dofs[:, component] if component is not None else dofs

    def mass_matrix(self, kind: str = defaults.MASS) -> sp.csr_matrix:
        if kind not in self.mass:
            raise ValueError(f"mass matrix kind {kind!r} not one of {sorted(self.mass)}")
        return self.mass[kind]


def _update_array(h, arr: np.ndarray) -> None:
    arr = np.ascontiguousarray(arr)
    h.update(str(arr.dtype).encode() + str(arr.shape).encode())
    h.update(arr.tobytes())


def model_hash(node_xyz, rods, frames, length, mass, stiffness, damping, elements=None) -> str:
    """SHA-256 (hex) of a model's content, independent of how it was stored.

    ``elements`` (a plate's) enter the hash only when there are any, so a
    model without elements (a truss) hashes geometry, frames and matrices alone.
    """
    import hashlib

    h = hashlib.sha256()
    _update_array(h, np.asarray(node_xyz, dtype=np.float64))
    _update_array(h, np.asarray(rods, dtype=np.int64))
    if elements is not None and np.asarray(elements).size:
        h.update(b"elements")
        _update_array(h, np.asarray(elements, dtype=np.int64))
    for name in sorted(frames):
        h.update(name.encode())
        _update_array(h, np.asarray(frames[name], dtype=np.int64))
    h.update(repr(float(length)).encode())
    mats = [("mass_" + k, mass[k]) for k in sorted(mass)] + [
        ("stiffness", stiffness),
        ("damping", damping),
    ]
    for name, mat in mats:
        csr = sp.csr_matrix(mat)
        csr.sort_indices()
        h.update(name.encode())
        _update_array(h, np.asarray(csr.shape, dtype=np.int64))
        _update_array(h, csr.indptr.astype(np.int64))
        _update_array(h, csr.indices.astype(np.int64))
        _update_array(h, csr.data.astype(np.float64))
    return h.hexdigest()
