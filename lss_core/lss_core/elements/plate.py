"""The plate kind: the solar-array panel of docs/model.md section 8, DOF (w, θx, θy) per node.

``kind: plate``: ``geometry: {size_x (m), size_y (m), thickness (m), gap
(m)}``, ``mesh: {nx, ny}`` ACM elements, ν in (0, 0.5); a frame is a point
or line of the mesh, ``{x: m}`` (the nodes on that line, an edge), ``{y:
m}`` or ``{x: m, y: m}`` (one node); the substructure length is ``size_x +
gap``. The matrices are :func:`~lss_core.dynamics.plate.plate_matrices`.

Joints: plate -> plate by the rigid link of Eq. 1 across the gap, truss ->
plate by the rigid fit to the truss's tip frame
(:mod:`lss_core.dynamics.joints`). A panel is drawn as its mesh lines and
its surface, displaced by (0, 0, w).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import scipy.sparse as sp
from pydantic import Field, field_validator, model_validator

from lss_core.dynamics.joints import panel_link_joint, rigid_fit_joint
from lss_core.dynamics.plate import (
    PLATE_RIGID_BODY_MODES,
    PlateSpec,
    build_plate_model,
    edge_nodes,
    plate_grid,
    plate_matrices,
    plate_rigid_modes,
)
from lss_core.dynamics.rigid_attach import plate_attachment_state
from lss_core.dynamics.substructure import DOF_PER_NODE
from lss_core.elements.base import INTERFACE_TOL, ElementKind, JointRule, SeedForm, TypeDefinition
from lss_core.elements.schema import (
    FRAMES_TEXT,
    DampingSchema,
    FrameName,
    SeedSchema,
    bounded,
    check_root_tip,
    required_frames,
)
from lss_core.errors import InputError
from lss_core.schema import Integer, Real, field_error

#: Largest element aspect ratio (longer side / shorter side) a plate mesh may have.
PLATE_MAX_ASPECT = 10.0


# --------------------------------------------------------------------------
# The seed schema (docs/formats.md is generated from it)


class PlateMaterialSchema(SeedSchema):
    """``material`` of ``kind: plate``: an isotropic plate."""

    youngs_modulus: Real = bounded("youngs_modulus", "Young's modulus E, Pa")
    density: Real = bounded("density", "density rho, kg/m^3")
    poisson_ratio: Real = Field(gt=0.0, lt=0.5, description="Poisson's ratio nu, 0 < nu < 0.5, -")


class PlateGeometrySchema(SeedSchema):
    """``geometry`` of ``kind: plate``: a rectangular panel in the x-y plane (docs/model.md section 8)."""

    size_x: Real = bounded("length", "side a along x (the assembly direction), m")
    size_y: Real = bounded("length", "side b along y, m")
    thickness: Real = bounded("thickness", "plate thickness h, m")
    gap: Real = bounded("gap", "rigid link l_c from the tip edge to the next panel's root edge (Eq. 1), m", 0.0)


class PlateMeshSchema(SeedSchema):
    """``mesh`` of ``kind: plate``: nx x ny four-node ACM rectangles."""

    nx: Integer = Field(ge=1, le=200, description="elements along x, -")
    ny: Integer = Field(ge=1, le=200, description="elements along y, -")


class PlatePointSchema(SeedSchema):
    """A plate frame: the mesh nodes on the line x (an edge), on the line y, or at the point (x, y)."""

    x: Real | None = Field(None, description="x of the nodes, m")
    y: Real | None = Field(None, description="y of the nodes, m")

    @model_validator(mode="after")
    def _some(self) -> PlatePointSchema:
        if self.x is None and self.y is None:
            raise field_error(("x",), None, "give x (an edge), y, or both (one node)")
        return self


class PlateTypeSchema(SeedSchema):
    """``kind: plate``: a solar-array panel; a frame names mesh nodes by coordinates."""

    kind: Literal["plate"] = Field(description="rectangular Kirchhoff plate panel, ACM elements, -")
    description: str | None = Field(None, description="one line for listings, -")
    geometry: PlateGeometrySchema = Field(description="size, thickness and gap")
    mesh: PlateMeshSchema = Field(description="element counts")
    material: PlateMaterialSchema = Field(description="plate material")
    damping: DampingSchema = Field(description="structural damping")
    frames: dict[FrameName, PlatePointSchema] = Field(
        description=f"mesh lines or nodes: {FRAMES_TEXT}; root and tip are edges x = const, -"
    )

    @field_validator("frames")
    @classmethod
    def _frames(cls, frames: dict) -> dict:
        return required_frames(frames)

    @model_validator(mode="after")
    def _mesh_and_frames(self) -> PlateTypeSchema:
        g, m = self.geometry, self.mesh
        dx, dy = g.size_x / m.nx, g.size_y / m.ny
        if max(dx, dy) > PLATE_MAX_ASPECT * min(dx, dy):
            raise field_error(
                ("mesh",),
                {"nx": m.nx, "ny": m.ny},
                f"the mesh does not fit the size {g.size_x:g} x {g.size_y:g} m: its elements are {dx:g} x {dy:g} m, "
                f"an aspect ratio above {PLATE_MAX_ASPECT:g}",
            )
        self._nodes()
        return self

    def _nodes(self) -> dict:
        """Each frame's local node indices; FieldError for a frame that names no node."""
        xyz, _ = plate_grid(self.geometry.size_x, self.geometry.size_y, self.mesh.nx, self.mesh.ny)
        out = {}
        for name, point in self.frames.items():
            nodes = edge_nodes(xyz, point.x, point.y)
            if not nodes:
                raise field_error(
                    ("frames", name),
                    point.model_dump(exclude_none=True),
                    f"names no node of the {self.mesh.nx} x {self.mesh.ny} mesh (node lines at x = k "
                    f"{self.geometry.size_x / self.mesh.nx:g} m, y = k {self.geometry.size_y / self.mesh.ny:g} m)",
                )
            out[name] = nodes
        for name in ("root", "tip"):
            if self.frames[name].x is None or self.frames[name].y is not None:
                raise field_error(
                    ("frames", name), self.frames[name].model_dump(exclude_none=True), "must be an edge {x: m}"
                )
        shown = self.frames["tip"].model_dump(exclude_none=True)
        check_root_tip(out, {"tip": shown})
        return out


# --------------------------------------------------------------------------
# Building a type from its validated schema


def build_plate_type(name: str, t: PlateTypeSchema, source: str, path: str) -> TypeDefinition:
    """The matrices of a validated plate type, and the check that it has 3 rigid-body modes."""
    g, m = t.geometry, t.mesh
    material = {
        "youngs_modulus": t.material.youngs_modulus,
        "density": t.material.density,
        "poisson_ratio": t.material.poisson_ratio,
    }
    spec = PlateSpec(
        size_x=g.size_x,
        size_y=g.size_y,
        elements_x=m.nx,
        elements_y=m.ny,
        thickness=g.thickness,
        youngs_modulus=material["youngs_modulus"],
        poisson_ratio=material["poisson_ratio"],
        density=material["density"],
        damping_beta=t.damping.stiffness_proportional,
        gap=g.gap,
        frames=t._nodes(),
    )
    model = build_plate_model(name, spec)
    # The ACM mesh has no mechanism; what is checked (cheaply, without an eigensolve of a fine mesh)
    # is that the three rigid motions cost no energy.
    rigid = plate_rigid_modes(model.node_xyz)
    residual = np.abs(model.stiffness @ rigid).max()
    if residual > 1e-9 * abs(model.stiffness).max() * max(1.0, np.abs(rigid).max()):
        raise InputError(source, f"{path}.mesh", m.model_dump(), "the free plate's rigid motions carry strain energy")
    modes = PLATE_RIGID_BODY_MODES
    description = t.description or ""
    normalised = {
        "kind": t.kind,
        "description": description,
        "geometry": {"size_x": g.size_x, "size_y": g.size_y, "thickness": g.thickness, "gap": g.gap},
        "mesh": {"nx": m.nx, "ny": m.ny},
        "material": material,
        "damping": {"stiffness_proportional": t.damping.stiffness_proportional},
        "frames": {k: v.model_dump(exclude_none=True) for k, v in t.frames.items()},
    }
    return TypeDefinition(name, t.kind, description, normalised, model, modes)


def _plate_dof(entry: dict):
    """(nx + 1)(ny + 1) nodes."""
    mesh = entry.get("mesh")
    counts = [mesh.get(k) for k in ("nx", "ny")] if isinstance(mesh, dict) else []
    if len(counts) == 2 and all(isinstance(c, int) and not isinstance(c, bool) and c >= 1 for c in counts):
        return (counts[0] + 1) * (counts[1] + 1) * DOF_PER_NODE, "mesh", dict(mesh)
    return None


PLATE = SeedForm("plate", PlateTypeSchema, build_plate_type, _plate_dof)


# --------------------------------------------------------------------------
# The kind


def plate_spec_of(model) -> PlateSpec:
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


class PlateKind(ElementKind):
    """ACM plate panels; a node's DOF are (w, θx, θy)."""

    name = "plate"
    noun = "panel"
    seed_forms = (PLATE,)
    z_component = 0
    database_version = 2
    dof_is_displacement = False

    def attachment_state(self, attach):
        """The plate's rigid motion fitted to the root DOF its joint gives (:func:`~lss_core.dynamics.rigid_attach.plate_attachment_state`)."""
        root_q, root_v = attach.root_values()
        return plate_attachment_state(attach.new_xyz, attach.root_nodes, root_q, root_v)

    def element_matrices(self, node_xyz, parts):
        """Each panel's matrices (:func:`~lss_core.dynamics.plate.plate_matrices`), scattered to its nodes."""
        n_full = DOF_PER_NODE * node_xyz.shape[0]
        out = None
        for model, node_map in parts:
            dofs = (DOF_PER_NODE * np.asarray(node_map)[:, None] + np.arange(DOF_PER_NODE)).ravel()
            scatter = sp.csr_matrix((np.ones(model.n_dof), (dofs, np.arange(model.n_dof))), shape=(n_full, model.n_dof))
            mats = tuple(scatter @ a @ scatter.T for a in plate_matrices(plate_spec_of(model)))
            out = mats if out is None else tuple(x + y for x, y in zip(out, mats))
        return out

    def drawn_lines(self, model):
        """The element edges, each once."""
        el = np.asarray(model.elements, dtype=np.int64)
        edges = np.concatenate([el[:, [0, 1]], el[:, [1, 2]], el[:, [2, 3]], el[:, [3, 0]]])
        return np.unique(np.sort(edges, axis=1), axis=0)

    def drawn_triangles(self, model):
        """Two triangles per element."""
        el = np.asarray(model.elements, dtype=np.int64).reshape(-1, 4)
        return np.concatenate([el[:, [0, 1, 2]], el[:, [0, 2, 3]]]) if el.size else np.zeros((0, 3), dtype=np.int64)

    def drawn_displacement(self, u):
        """(0, 0, w): the deflection, without the rotations."""
        out = np.zeros_like(u)
        out[:, 2] = u[:, 0]
        return out


KIND = PlateKind()


def edges_face(prev_name: str, a, new_name: str, b) -> str | None:
    """Plate -> plate: b's root edge, placed ``a.length`` after a, faces a's tip edge node by node, not overlapping."""
    placed = b.root_xyz + np.array([a.length, 0.0, 0.0])
    scale = max(1.0, float(np.max(np.abs(a.tip_xyz))), a.length)
    if a.tip_xyz.shape != b.root_xyz.shape or np.max(np.abs(placed[:, 1:] - a.tip_xyz[:, 1:])) > (
        INTERFACE_TOL * scale
    ):
        return (
            f"root edge of {new_name} ({len(b.root_xyz)} nodes) does not face the tip edge of "
            f"{prev_name} ({len(a.tip_xyz)} nodes) node by node at the same y"
        )
    if np.min(placed[:, 0] - a.tip_xyz[:, 0]) < -INTERFACE_TOL * scale:
        return f"root edge of {new_name}, placed {a.length:g} m after {prev_name}, overlaps its tip edge"
    return None


def any_edge(prev_name: str, a, new_name: str, b) -> str | None:
    """Truss -> plate: the rigid fit to the truss frame takes any panel edge."""
    return None


JOINTS = (
    JointRule(("plate", "plate"), panel_link_joint, False, edges_face),
    JointRule(("truss", "plate"), rigid_fit_joint, False, any_edge),
)
