"""The truss kind: pin-jointed rods, DOF (x, y, z) per node (docs/model.md sections 2 and 3).

Two seed forms build it. ``kind: bay_truss`` is the parametric
square-section truss of section 2: ``geometry: {bays, bay_length (m), width
(m)}``; a frame is a frame index 0..bays (expanded to its four corner nodes
by :func:`~lss_core.dynamics.truss.frame_nodes`); the substructure length is
``bays * bay_length``. ``kind: truss`` is an explicit pin-jointed truss:
``geometry: {nodes: [[x, y, z], ...] (m), rods: [[a, b], ...], length (m)}``;
a frame is a list of node indices. Either must have exactly six rigid-body
modes when free.

The joint truss -> truss (Eq. 2) is the identity, corner by corner: the
root frame of the next truss lies on the tip frame of the previous one.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from lss_core.dynamics.joints import merged_joint
from lss_core.dynamics.modal import rod_strain_energy_x2
from lss_core.dynamics.rigid_attach import rigid_attachment_state
from lss_core.dynamics.substructure import DOF_PER_NODE, SubstructureModel
from lss_core.dynamics.truss import (
    TrussSpec,
    bay_truss_geometry,
    build_truss_model,
    frame_nodes,
    rigid_body_mode_count,
    rod_matrices,
)
from lss_core.elements.base import INTERFACE_TOL, ElementKind, JointRule, SeedForm, TypeDefinition
from lss_core.elements.schema import (
    FRAMES_TEXT,
    DampingSchema,
    FrameName,
    SeedSchema,
    bounded,
    check_root_tip,
    node_index_text,
    required_frames,
)
from lss_core.errors import InputError
from lss_core.schema import Integer, Real, field_error

#: Zero-energy modes of a free, mechanism-free 3-D substructure.
RIGID_BODY_MODES = 6


# --------------------------------------------------------------------------
# The seed schema (docs/formats.md is generated from it)


class MaterialSchema(SeedSchema):
    """``material``: the rods' material."""

    youngs_modulus: Real = bounded("youngs_modulus", "Young's modulus E, Pa")
    density: Real = bounded("density", "density rho, kg/m^3")
    poisson_ratio: Real = Field(0.0, gt=-1.0, lt=0.5, description="Poisson's ratio nu (stored, not used by rods), -")


class SectionSchema(SeedSchema):
    """``section``: the rods' cross-section."""

    area: Real = bounded("area", "cross-section area A, m^2")


class BayGeometrySchema(SeedSchema):
    """``geometry`` of ``kind: bay_truss``: the square-section truss of docs/model.md section 2."""

    bays: Integer = Field(ge=1, description="number of bays, -")
    bay_length: Real = bounded("length", "length of one bay along x, m")
    width: Real = bounded("length", "side of the square cross-section, m")


class TrussGeometrySchema(SeedSchema):
    """``geometry`` of ``kind: truss``: an explicit pin-jointed truss."""

    nodes: list[tuple[Real, Real, Real]] = Field(min_length=2, description="node coordinates [x, y, z], m")
    rods: list[tuple[Integer, Integer]] = Field(min_length=1, description="rods as pairs [a, b] of node indices, -")
    length: Real = bounded("length", "x offset to the next substructure, m")

    @model_validator(mode="after")
    def _rods(self) -> TrussGeometrySchema:
        n_nodes = len(self.nodes)
        xyz = np.asarray(self.nodes, dtype=np.float64)
        seen: dict[tuple[int, int], int] = {}
        for i, rod in enumerate(self.rods):
            for j, n in enumerate(rod):
                if not 0 <= n < n_nodes:
                    raise field_error(("rods", i, j), n, f"must be {node_index_text(n_nodes)} in 0..{n_nodes - 1}")
            a, b = rod
            if a == b:
                raise field_error(("rods", i), list(rod), "a rod must join two different nodes")
            key = (min(a, b), max(a, b))
            if key in seen:
                raise field_error(("rods", i), list(rod), f"duplicate rod: same nodes as rods[{seen[key]}]")
            if np.linalg.norm(xyz[b] - xyz[a]) <= 0.0:
                raise field_error(("rods", i), list(rod), "rod has zero length: its nodes coincide")
            seen[key] = i
        return self


class _TypeSchema(SeedSchema):
    description: str | None = Field(None, description="one line for listings, -")
    material: MaterialSchema = Field(description="rod material")
    section: SectionSchema = Field(description="rod cross-section")
    damping: DampingSchema = Field(description="structural damping")

    @field_validator("frames", check_fields=False)
    @classmethod
    def _frames(cls, frames: dict) -> dict:
        return required_frames(frames)


class BayTrussTypeSchema(_TypeSchema):
    """``kind: bay_truss``: a frame is a frame index 0..bays (its four corner nodes)."""

    kind: Literal["bay_truss"] = Field(description="parametric square-section truss, -")
    geometry: BayGeometrySchema = Field(description="bays, bay length and width")
    frames: dict[FrameName, Annotated[Integer, Field(ge=0)]] = Field(
        description=f"frame indices 0..bays: {FRAMES_TEXT}, -"
    )

    @model_validator(mode="after")
    def _frame_range(self) -> BayTrussTypeSchema:
        bays = self.geometry.bays
        for name, f in self.frames.items():
            if f > bays:
                raise field_error(("frames", name), f, f"must be a frame index of the {bays}-bay truss in 0..{bays}")
        check_root_tip({k: frame_nodes(f) for k, f in self.frames.items()}, self.frames)
        return self


class TrussTypeSchema(_TypeSchema):
    """``kind: truss``: a frame is a list of node indices."""

    kind: Literal["truss"] = Field(description="explicit pin-jointed truss, -")
    geometry: TrussGeometrySchema = Field(description="nodes, rods and length")
    frames: dict[FrameName, Annotated[list[Integer], Field(min_length=1)]] = Field(
        description=f"node-index lists: {FRAMES_TEXT}, -"
    )

    @model_validator(mode="after")
    def _frame_nodes(self) -> TrussTypeSchema:
        n_nodes = len(self.geometry.nodes)
        for name, nodes in self.frames.items():
            for j, n in enumerate(nodes):
                if not 0 <= n < n_nodes:
                    raise field_error(("frames", name, j), n, f"must be {node_index_text(n_nodes)} in 0..{n_nodes - 1}")
            if len(set(nodes)) != len(nodes):
                raise field_error(("frames", name), list(nodes), "a frame lists each node once")
        check_root_tip({k: tuple(v) for k, v in self.frames.items()}, self.frames)
        return self


# --------------------------------------------------------------------------
# Building a type from its validated schema


def build_bay_truss(name: str, t: BayTrussTypeSchema, source: str, path: str) -> TypeDefinition:
    """The matrices of a validated ``kind: bay_truss`` type, and the check that it is no mechanism."""
    g = t.geometry
    xyz, rods = bay_truss_geometry(g.bays, g.bay_length, g.width)
    geometry = {"bays": g.bays, "bay_length": g.bay_length, "width": g.width}
    frames_spec = dict(t.frames)
    frames = {k: frame_nodes(f) for k, f in frames_spec.items()}
    return _build(name, t, xyz, rods, g.bays * g.bay_length, geometry, frames_spec, frames, source, path)


def build_explicit_truss(name: str, t: TrussTypeSchema, source: str, path: str) -> TypeDefinition:
    """The matrices of a validated ``kind: truss`` type; a mechanism is reported on its rods."""
    xyz = np.asarray(t.geometry.nodes, dtype=np.float64).reshape(-1, 3)
    rods = np.asarray(t.geometry.rods, dtype=np.int64).reshape(-1, 2)
    length = t.geometry.length
    geometry = {"nodes": xyz.tolist(), "rods": rods.tolist(), "length": length}
    frames_spec = {k: list(v) for k, v in t.frames.items()}
    frames = {k: tuple(v) for k, v in frames_spec.items()}
    return _build(name, t, xyz, rods, length, geometry, frames_spec, frames, source, f"{path}.geometry.rods")


def _build(name, t, xyz, rods, length, geometry, frames_spec, frames, source, mechanism_path) -> TypeDefinition:
    material = {
        "youngs_modulus": t.material.youngs_modulus,
        "density": t.material.density,
        "poisson_ratio": t.material.poisson_ratio,
    }
    spec = TrussSpec(
        node_xyz=xyz,
        rods=rods,
        youngs_modulus=material["youngs_modulus"],
        density=material["density"],
        area=t.section.area,
        damping_beta=t.damping.stiffness_proportional,
        frames=frames,
        length=length,
        poisson_ratio=material["poisson_ratio"],
    )
    model = build_truss_model(name, spec)
    modes = check_mechanisms(model, source, mechanism_path)
    description = t.description or ""
    normalised = {
        "kind": t.kind,
        "description": description,
        "geometry": geometry,
        "material": material,
        "section": {"area": t.section.area},
        "damping": {"stiffness_proportional": t.damping.stiffness_proportional},
        "frames": frames_spec,
    }
    return TypeDefinition(name, t.kind, description, normalised, model, modes)


def check_mechanisms(model: SubstructureModel, src: str, path: str) -> int:
    """The free stiffness's zero-energy modes (6); InputError naming ``path`` for a mechanism."""
    modes = rigid_body_mode_count(model.stiffness)
    if modes != RIGID_BODY_MODES:
        connected = np.zeros(model.n_nodes, dtype=bool)
        connected[np.asarray(model.rods).ravel()] = True
        loose = np.flatnonzero(~connected).tolist()
        hint = f"; nodes in no rod: {loose}" if loose else ""
        raise InputError(
            src,
            path,
            modes,
            f"the free truss has {modes} zero-energy modes, a substructure must have exactly "
            f"{RIGID_BODY_MODES} (rigid-body motion): add rods to remove the mechanisms{hint}",
        )
    return modes


def _positive_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 1


def _bay_truss_dof(entry: dict):
    """A ``bay_truss`` with B bays has 4 (B + 1) nodes."""
    bays = entry["geometry"].get("bays")
    return (4 * (bays + 1) * DOF_PER_NODE, "geometry.bays", bays) if _positive_int(bays) else None


def _truss_dof(entry: dict):
    nodes = entry["geometry"].get("nodes")
    return (len(nodes) * DOF_PER_NODE, "geometry.nodes", f"{len(nodes)} nodes") if isinstance(nodes, list) else None


BAY_TRUSS = SeedForm("bay_truss", BayTrussTypeSchema, build_bay_truss, _bay_truss_dof)
EXPLICIT_TRUSS = SeedForm("truss", TrussTypeSchema, build_explicit_truss, _truss_dof)


# --------------------------------------------------------------------------
# The kind


class TrussKind(ElementKind):
    """Pin-jointed rods; a node's DOF are its (x, y, z) displacement."""

    name = "truss"
    noun = "truss"
    seed_forms = (BAY_TRUSS, EXPLICIT_TRUSS)
    z_component = 2

    def attachment_state(self, attach):
        """Rigidly moved with the previous tip frame (:func:`~lss_core.dynamics.rigid_attach.rigid_attachment_state`)."""
        return rigid_attachment_state(attach.tip_xyz, attach.tip_q, attach.tip_v, attach.new_xyz, attach.root_nodes)

    def batch_key(self, model):
        """Trusses of one material are assembled together (their rods stacked)."""
        p = model.parameters
        return (p["youngs_modulus"], p["density"], p["area"], p["damping_beta"])

    def element_matrices(self, node_xyz, parts):
        """Every rod of ``parts`` (one material: see :meth:`batch_key`) by :func:`~lss_core.dynamics.truss.rod_matrices`."""
        p = parts[0][0].parameters
        rods = np.vstack([node_map[np.asarray(model.rods)] for model, node_map in parts])
        return rod_matrices(node_xyz, rods, p["youngs_modulus"], p["density"], p["area"])

    def has_strain_energy(self, model) -> bool:
        return {"youngs_modulus", "area"} <= set(model.parameters)

    def strain_energy_x2(self, model, node_xyz, node_map, u):
        """Σ over rods of (EA/L) (e·(u_b - u_a))² (:func:`~lss_core.dynamics.modal.rod_strain_energy_x2`)."""
        p = model.parameters
        rods = np.asarray(model.rods) if node_map is None else node_map[np.asarray(model.rods)]
        return rod_strain_energy_x2(node_xyz, rods, p["youngs_modulus"] * p["area"], u)

    def drawn_lines(self, model):
        """The rods."""
        return np.asarray(model.rods, dtype=np.int64)


KIND = TrussKind()


def frames_meet(prev_name: str, a, new_name: str, b) -> str | None:
    """Truss -> truss: b's root frame, placed ``a.length`` after a, must lie on a's tip frame node by node."""
    if a.tip_xyz.shape != b.root_xyz.shape:
        return f"root frame of {new_name} has {len(b.root_xyz)} nodes but tip frame of {prev_name} has {len(a.tip_xyz)}"
    placed = b.root_xyz + np.array([a.length, 0.0, 0.0])
    gap = float(np.max(np.linalg.norm(placed - a.tip_xyz, axis=1)))
    scale = max(1.0, float(np.max(np.abs(a.tip_xyz))), a.length)
    if gap > INTERFACE_TOL * scale:
        return (
            f"root frame of {new_name}, placed {a.length:g} m after {prev_name}, does not "
            f"meet the tip frame of {prev_name} (largest gap {gap:.6g} m)"
        )
    return None


JOINTS = (JointRule(("truss", "truss"), merged_joint, True, frames_meet),)
