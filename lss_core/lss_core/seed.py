"""Parse and validate substructure seed / import YAML files.

A seed file (``msgs_config/config/substructures.yaml``) and the files given to
``lss db import`` share one format::

    schema_version: 1
    substructure_types:
      NAME:
        kind: bay_truss | truss | plate
        description: ...                      # optional
        geometry: {...}                       # depends on kind, see below
        material: {youngs_modulus: Pa, density: kg/m^3, poisson_ratio: -}
        section: {area: m^2}                  # trusses only
        mesh: {nx, ny}                        # plates only
        damping: {stiffness_proportional: s}  # C = beta K
        frames: {root: ..., tip: ..., sensor: ..., actuator: ..., [more]}
    assembly_sequences:
      NAME:
        description: ...                      # optional
        types: [TYPE, TYPE, ...]              # or
        repeat: {type: TYPE, count: N}

``kind: bay_truss`` is the parametric square-section truss of docs/model.md
section 2: ``geometry: {bays, bay_length (m), width (m)}``; a frame is a frame
index 0..bays (expanded to its four corner nodes by
:func:`~lss_core.dynamics.truss.frame_nodes`); the substructure length is
``bays * bay_length``. ``kind: truss`` is an explicit pin-jointed truss:
``geometry: {nodes: [[x, y, z], ...] (m), rods: [[a, b], ...], length (m)}``;
a frame is a list of node indices. ``kind: plate`` is the solar-array panel
of docs/model.md section 8: ``geometry: {size_x (m), size_y (m), thickness
(m), gap (m)}``, ``mesh: {nx, ny}`` ACM elements, ν in (0, 0.5); a frame is
a point or line of the mesh, ``{x: m}`` (the nodes on that line, an edge),
``{y: m}`` or ``{x: m, y: m}`` (one node); the substructure length is
``size_x + gap``.

Every problem raises :class:`~lss_core.errors.InputError` naming the
file, the dotted field path (``substructure_types.NAME.material.density``,
``assembly_sequences.NAME.types[2]``) and the offending value.

Numbers follow YAML 1.2 (``7.0e10`` and ``70e9`` are floats, ``yes``/``no``
are strings, not booleans); duplicate keys are an error.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Annotated, Literal

import numpy as np
from pydantic import AfterValidator, Discriminator, Field, Strict, Tag, ValidationInfo, field_validator, model_validator

from lss_core.dynamics.plate import (
    PLATE_RIGID_BODY_MODES,
    PlateSpec,
    build_plate_model,
    edge_nodes,
    plate_grid,
    plate_rigid_modes,
)
from lss_core.dynamics.substructure import REQUIRED_FRAMES, SubstructureModel
from lss_core.dynamics.truss import TrussSpec, bay_truss_geometry, build_truss_model, frame_nodes, rigid_body_mode_count
from lss_core.errors import InputError
from lss_core.schema import Integer, Real, Schema, field_error, validate
from lss_core.yaml_io import parse_yaml_text, read_yaml  # noqa: F401 - re-exported for callers

#: The seed-file format version this module reads.
SCHEMA_VERSION = 1

#: Substructure kinds understood by :func:`parse_type`.
KINDS = ("bay_truss", "truss", "plate")

#: Zero-energy modes of a free, mechanism-free 3-D substructure.
RIGID_BODY_MODES = 6

#: Largest element aspect ratio (longer side / shorter side) a plate mesh may have.
PLATE_MAX_ASPECT = 10.0

#: Relative tolerance (of the largest coordinate, at least 1 m) for
#: interface-frame positions to coincide when substructures are joined.
INTERFACE_TOL = 1e-9

_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")


# --------------------------------------------------------------------------
# Results


@dataclass(frozen=True)
class TypeDefinition:
    """A validated substructure type.

    Attributes
    ----------
    name, kind, description : str
    spec : dict
        The normalised, JSON-serialisable definition (defaults filled in,
        numbers as float/int); :func:`parse_type` of it gives the same type.
    model : SubstructureModel
        The matrices computed from ``spec``.
    rigid_body_modes : int
        Zero-energy modes of the free stiffness (always 6 once validated).
    """

    name: str
    kind: str
    description: str
    spec: dict
    model: SubstructureModel
    rigid_body_modes: int


@dataclass(frozen=True)
class SequenceDefinition:
    """A validated assembly sequence: substructure types in assembly order."""

    name: str
    description: str
    types: tuple


@dataclass(frozen=True)
class Interface:
    """What joining a type to its neighbours needs (docs/model.md section 3).

    Attributes
    ----------
    root_xyz, tip_xyz : ndarray, shape (n_frame_nodes, 3)
        Local coordinates of the root and tip frame nodes, m.
    length : float
        x offset to the next substructure, m.
    kind : {"truss", "plate"}
        The substructure kind (which joint it takes, docs/model.md sections 3 and 8).
    """

    root_xyz: np.ndarray
    tip_xyz: np.ndarray
    length: float
    kind: str = "truss"

    @classmethod
    def of(cls, node_xyz, frames: Mapping[str, Iterable[int]], length: float, kind: str = "truss") -> Interface:
        xyz = np.asarray(node_xyz, dtype=np.float64)
        kind = "plate" if kind == "plate" else "truss"
        return cls(xyz[list(frames["root"])], xyz[list(frames["tip"])], float(length), kind)

    @classmethod
    def of_model(cls, model: SubstructureModel) -> Interface:
        return cls.of(model.node_xyz, model.frames, model.length, model.kind)


@dataclass(frozen=True)
class SeedFile:
    """A validated seed / import file."""

    source: str
    schema_version: int
    types: dict = field(default_factory=dict)
    sequences: dict = field(default_factory=dict)


# --------------------------------------------------------------------------
# The schema (docs/formats.md is generated from it)


def _check_name(what: str):
    def check(value: str) -> str:
        if not _NAME_RE.match(value):
            raise ValueError(
                f"{what} names must be strings of letters, digits, '_', '.', '-' starting with a letter or '_'"
            )
        return value

    return AfterValidator(check)


TypeName = Annotated[str, Strict(), _check_name("substructure type")]
SequenceName = Annotated[str, Strict(), _check_name("assembly sequence")]
FrameName = Annotated[str, Strict(), _check_name("frame")]


class _SeedSchema(Schema):
    list_allowed_keys = True


class MaterialSchema(_SeedSchema):
    """``material``: the rods' material."""

    youngs_modulus: Real = Field(gt=0, description="Young's modulus E, Pa")
    density: Real = Field(gt=0, description="density rho, kg/m^3")
    poisson_ratio: Real = Field(0.0, gt=-1.0, lt=0.5, description="Poisson's ratio nu (stored, not used by rods), -")


class SectionSchema(_SeedSchema):
    """``section``: the rods' cross-section."""

    area: Real = Field(gt=0, description="cross-section area A, m^2")


class DampingSchema(_SeedSchema):
    """``damping``: stiffness-proportional damping C = beta K."""

    stiffness_proportional: Real = Field(ge=0, description="beta, s")


class BayGeometrySchema(_SeedSchema):
    """``geometry`` of ``kind: bay_truss``: the square-section truss of docs/model.md section 2."""

    bays: Integer = Field(ge=1, description="number of bays, -")
    bay_length: Real = Field(gt=0, description="length of one bay along x, m")
    width: Real = Field(gt=0, description="side of the square cross-section, m")


class TrussGeometrySchema(_SeedSchema):
    """``geometry`` of ``kind: truss``: an explicit pin-jointed truss."""

    nodes: list[tuple[Real, Real, Real]] = Field(min_length=2, description="node coordinates [x, y, z], m")
    rods: list[tuple[Integer, Integer]] = Field(min_length=1, description="rods as pairs [a, b] of node indices, -")
    length: Real = Field(gt=0, description="x offset to the next substructure, m")

    @model_validator(mode="after")
    def _rods(self) -> TrussGeometrySchema:
        n_nodes = len(self.nodes)
        xyz = np.asarray(self.nodes, dtype=np.float64)
        seen: dict[tuple[int, int], int] = {}
        for i, rod in enumerate(self.rods):
            for j, n in enumerate(rod):
                if not 0 <= n < n_nodes:
                    raise field_error(("rods", i, j), n, f"must be {_node_index(n_nodes)} in 0..{n_nodes - 1}")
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


def _required_frames(frames: dict) -> dict:
    for key in REQUIRED_FRAMES:
        if key not in frames:
            raise field_error((key,), None, f"required frame missing; every type needs: {', '.join(REQUIRED_FRAMES)}")
    return frames


_FRAMES_TEXT = "interface and I/O frames; root, tip, sensor and actuator are required, more names are allowed"


class _TypeSchema(_SeedSchema):
    description: str | None = Field(None, description="one line for listings, -")
    material: MaterialSchema = Field(description="rod material")
    section: SectionSchema = Field(description="rod cross-section")
    damping: DampingSchema = Field(description="structural damping")

    @field_validator("frames", check_fields=False)
    @classmethod
    def _frames(cls, frames: dict) -> dict:
        return _required_frames(frames)


class BayTrussTypeSchema(_TypeSchema):
    """``kind: bay_truss``: a frame is a frame index 0..bays (its four corner nodes)."""

    kind: Literal["bay_truss"] = Field(description="parametric square-section truss, -")
    geometry: BayGeometrySchema = Field(description="bays, bay length and width")
    frames: dict[FrameName, Annotated[Integer, Field(ge=0)]] = Field(
        description=f"frame indices 0..bays: {_FRAMES_TEXT}, -"
    )

    @model_validator(mode="after")
    def _frame_range(self) -> BayTrussTypeSchema:
        bays = self.geometry.bays
        for name, f in self.frames.items():
            if f > bays:
                raise field_error(("frames", name), f, f"must be a frame index of the {bays}-bay truss in 0..{bays}")
        _check_root_tip({k: frame_nodes(f) for k, f in self.frames.items()}, self.frames)
        return self


class TrussTypeSchema(_TypeSchema):
    """``kind: truss``: a frame is a list of node indices."""

    kind: Literal["truss"] = Field(description="explicit pin-jointed truss, -")
    geometry: TrussGeometrySchema = Field(description="nodes, rods and length")
    frames: dict[FrameName, Annotated[list[Integer], Field(min_length=1)]] = Field(
        description=f"node-index lists: {_FRAMES_TEXT}, -"
    )

    @model_validator(mode="after")
    def _frame_nodes(self) -> TrussTypeSchema:
        n_nodes = len(self.geometry.nodes)
        for name, nodes in self.frames.items():
            for j, n in enumerate(nodes):
                if not 0 <= n < n_nodes:
                    raise field_error(("frames", name, j), n, f"must be {_node_index(n_nodes)} in 0..{n_nodes - 1}")
            if len(set(nodes)) != len(nodes):
                raise field_error(("frames", name), list(nodes), "a frame lists each node once")
        _check_root_tip({k: tuple(v) for k, v in self.frames.items()}, self.frames)
        return self


class PlateMaterialSchema(_SeedSchema):
    """``material`` of ``kind: plate``: an isotropic plate."""

    youngs_modulus: Real = Field(gt=0, description="Young's modulus E, Pa")
    density: Real = Field(gt=0, description="density rho, kg/m^3")
    poisson_ratio: Real = Field(gt=0.0, lt=0.5, description="Poisson's ratio nu, 0 < nu < 0.5, -")


class PlateGeometrySchema(_SeedSchema):
    """``geometry`` of ``kind: plate``: a rectangular panel in the x-y plane (docs/model.md section 8)."""

    size_x: Real = Field(gt=0, description="side a along x (the assembly direction), m")
    size_y: Real = Field(gt=0, description="side b along y, m")
    thickness: Real = Field(gt=0, description="plate thickness h, m")
    gap: Real = Field(
        0.0, ge=0, description="rigid link l_c from the tip edge to the next panel's root edge (Eq. 1), m"
    )


class PlateMeshSchema(_SeedSchema):
    """``mesh`` of ``kind: plate``: nx x ny four-node ACM rectangles."""

    nx: Integer = Field(ge=1, le=200, description="elements along x, -")
    ny: Integer = Field(ge=1, le=200, description="elements along y, -")


class PlatePointSchema(_SeedSchema):
    """A plate frame: the mesh nodes on the line x (an edge), on the line y, or at the point (x, y)."""

    x: Real | None = Field(None, description="x of the nodes, m")
    y: Real | None = Field(None, description="y of the nodes, m")

    @model_validator(mode="after")
    def _some(self) -> PlatePointSchema:
        if self.x is None and self.y is None:
            raise field_error(("x",), None, "give x (an edge), y, or both (one node)")
        return self


class PlateTypeSchema(_SeedSchema):
    """``kind: plate``: a solar-array panel; a frame names mesh nodes by coordinates."""

    kind: Literal["plate"] = Field(description="rectangular Kirchhoff plate panel, ACM elements, -")
    description: str | None = Field(None, description="one line for listings, -")
    geometry: PlateGeometrySchema = Field(description="size, thickness and gap")
    mesh: PlateMeshSchema = Field(description="element counts")
    material: PlateMaterialSchema = Field(description="plate material")
    damping: DampingSchema = Field(description="structural damping")
    frames: dict[FrameName, PlatePointSchema] = Field(
        description=f"mesh lines or nodes: {_FRAMES_TEXT}; root and tip are edges x = const, -"
    )

    @field_validator("frames")
    @classmethod
    def _frames(cls, frames: dict) -> dict:
        return _required_frames(frames)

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
        _check_root_tip(out, {"tip": shown})
        return out


#: One substructure type: its ``kind`` chooses the geometry and frame forms.
SubstructureTypeSchema = Annotated[BayTrussTypeSchema | TrussTypeSchema | PlateTypeSchema, Field(discriminator="kind")]


def _known_type(value: str, info: ValidationInfo) -> str:
    known = sorted((info.context or {}).get("known_types", ()))
    if value not in known:
        raise ValueError(
            f"unknown substructure type (neither in this file nor in the database); known types: "
            f"{', '.join(known) or '(none)'}"
        )
    return value


KnownType = Annotated[str, Strict(), AfterValidator(_known_type)]


class RepeatSchema(_SeedSchema):
    """``repeat``: one type, several times."""

    type: KnownType = Field(description="substructure type name, -")
    count: Integer = Field(ge=1, description="number of substructures, -")


class TypesSequenceSchema(_SeedSchema):
    """An assembly sequence as an explicit list of types."""

    description: str | None = Field(None, description="one line for listings, -")
    types: list[KnownType] = Field(min_length=1, description="substructure type names in assembly order, -")

    def type_names(self) -> tuple[str, ...]:
        return tuple(self.types)


class RepeatSequenceSchema(_SeedSchema):
    """An assembly sequence as one type repeated."""

    description: str | None = Field(None, description="one line for listings, -")
    repeat: RepeatSchema = Field(description="the type and how many")

    def type_names(self) -> tuple[str, ...]:
        return (self.repeat.type,) * self.repeat.count


def _sequence_form(entry) -> str | None:
    if not isinstance(entry, dict) or ("types" in entry) == ("repeat" in entry):
        return None
    return "types-form" if "types" in entry else "repeat-form"


#: One assembly sequence: exactly one of ``types`` and ``repeat``.
AssemblySequenceSchema = Annotated[
    Annotated[TypesSequenceSchema, Tag("types-form")] | Annotated[RepeatSequenceSchema, Tag("repeat-form")],
    Discriminator(
        _sequence_form,
        custom_error_type="sequence_form",
        custom_error_message="give exactly one of 'types' (a list) or 'repeat' ({type, count})",
    ),
]


class SeedFileSchema(_SeedSchema):
    """A seed / import file."""

    schema_version: Integer = Field(description=f"format version, must be {SCHEMA_VERSION}, -")
    substructure_types: dict[TypeName, SubstructureTypeSchema] | None = Field(
        None, description="substructure types by name"
    )
    assembly_sequences: dict[SequenceName, AssemblySequenceSchema] | None = Field(
        None, description="assembly sequences by name"
    )

    @field_validator("schema_version")
    @classmethod
    def _version(cls, version: int) -> int:
        if version != SCHEMA_VERSION:
            raise ValueError(f"unsupported schema version; this reader supports {SCHEMA_VERSION}")
        return version

    @model_validator(mode="after")
    def _content(self) -> SeedFileSchema:
        if not self.substructure_types and not self.assembly_sequences:
            raise field_error(
                ("substructure_types",),
                self.substructure_types,
                "the file defines no substructure types and no assembly sequences",
            )
        return self


def _node_index(n_nodes: int) -> str:
    return f"the index of one of the {n_nodes} nodes,"


def _check_root_tip(frames: dict, spec: dict) -> None:
    root, tip = frames["root"], frames["tip"]
    shown = spec["tip"] if isinstance(spec["tip"], int) else list(spec["tip"])
    if len(root) != len(tip):
        raise field_error(
            ("frames", "tip"),
            shown,
            f"tip frame has {len(tip)} nodes but root frame has {len(root)}; they are joined node by node "
            "and must have the same node count",
        )
    if set(root) & set(tip):
        raise field_error(("frames", "tip"), shown, "root and tip frames must not share nodes")


# --------------------------------------------------------------------------
# Substructure types


def parse_type(name: str, entry, source: str, prefix: str | None = None) -> TypeDefinition:
    """Validate one substructure type and compute its matrices.

    ``entry`` is the type's mapping from a YAML file or a stored spec (JSON);
    ``prefix`` is its dotted field path (default ``substructure_types.NAME``).
    Raises InputError for any problem, including mechanisms (a free stiffness
    with more than 6 zero-energy modes).
    """
    path = prefix or f"substructure_types.{name}"
    return _build_type(name, validate(SubstructureTypeSchema, entry, source, path), source, path)


def _build_plate_type(name: str, t: PlateTypeSchema, source: str, path: str) -> TypeDefinition:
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
        "kind": "plate",
        "description": description,
        "geometry": {"size_x": g.size_x, "size_y": g.size_y, "thickness": g.thickness, "gap": g.gap},
        "mesh": {"nx": m.nx, "ny": m.ny},
        "material": material,
        "damping": {"stiffness_proportional": t.damping.stiffness_proportional},
        "frames": {k: v.model_dump(exclude_none=True) for k, v in t.frames.items()},
    }
    return TypeDefinition(name, "plate", description, normalised, model, modes)


def _build_type(
    name: str, t: BayTrussTypeSchema | TrussTypeSchema | PlateTypeSchema, source: str, path: str
) -> TypeDefinition:
    """The matrices of a validated type, and the check that it is no mechanism."""
    if t.kind == "plate":
        return _build_plate_type(name, t, source, path)
    material = {
        "youngs_modulus": t.material.youngs_modulus,
        "density": t.material.density,
        "poisson_ratio": t.material.poisson_ratio,
    }
    if t.kind == "bay_truss":
        g = t.geometry
        geometry = {"bays": g.bays, "bay_length": g.bay_length, "width": g.width}
        xyz, rods = bay_truss_geometry(g.bays, g.bay_length, g.width)
        length = g.bays * g.bay_length
        frames_spec = dict(t.frames)
        frames = {k: frame_nodes(f) for k, f in frames_spec.items()}
    else:
        xyz = np.asarray(t.geometry.nodes, dtype=np.float64).reshape(-1, 3)
        rods = np.asarray(t.geometry.rods, dtype=np.int64).reshape(-1, 2)
        length = t.geometry.length
        geometry = {"nodes": xyz.tolist(), "rods": rods.tolist(), "length": length}
        frames_spec = {k: list(v) for k, v in t.frames.items()}
        frames = {k: tuple(v) for k, v in frames_spec.items()}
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
    modes = _check_mechanisms(model, source, f"{path}.geometry.rods" if t.kind == "truss" else path)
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


def _check_mechanisms(model: SubstructureModel, src: str, path: str) -> int:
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


# --------------------------------------------------------------------------
# Assembly sequences


def parse_sequence(
    name: str, entry, source: str, known_types: Iterable[str], prefix: str | None = None
) -> SequenceDefinition:
    """Validate one assembly sequence (``types`` list or ``repeat``).

    Every named type must be in ``known_types`` (the file's plus the
    database's types).
    """
    path = prefix or f"assembly_sequences.{name}"
    seq = validate(AssemblySequenceSchema, entry, source, path, context={"known_types": set(known_types)})
    return SequenceDefinition(name, seq.description or "", seq.type_names())


def interface_mismatch(types: Iterable[str], interfaces: Mapping[str, Interface]):
    """First joint of a sequence whose frames do not meet, else None.

    Substructure k+1 is placed ``interfaces[types[k]].length`` further along x
    than k; its root frame nodes must then coincide, node by node, with k's
    tip frame nodes. Returns ``(k + 1, reason)`` for the first bad joint.
    """
    types = list(types)
    for k in range(len(types) - 1):
        a, b = interfaces[types[k]], interfaces[types[k + 1]]
        if (a.kind, b.kind) == ("truss", "plate"):
            continue  # the rigid fit to the truss frame: any panel edge (docs/model.md section 8)
        if (a.kind, b.kind) == ("plate", "truss"):
            return (
                k + 1,
                f"{types[k + 1]} is a truss and {types[k]} a panel: a truss cannot be attached to a panel's tip",
            )
        if a.kind == "plate":
            placed = b.root_xyz + np.array([a.length, 0.0, 0.0])
            scale = max(1.0, float(np.max(np.abs(a.tip_xyz))), a.length)
            if a.tip_xyz.shape != b.root_xyz.shape or np.max(np.abs(placed[:, 1:] - a.tip_xyz[:, 1:])) > (
                INTERFACE_TOL * scale
            ):
                return k + 1, (
                    f"root edge of {types[k + 1]} ({len(b.root_xyz)} nodes) does not face the tip edge of "
                    f"{types[k]} ({len(a.tip_xyz)} nodes) node by node at the same y"
                )
            if np.min(placed[:, 0] - a.tip_xyz[:, 0]) < -INTERFACE_TOL * scale:
                return (
                    k + 1,
                    f"root edge of {types[k + 1]}, placed {a.length:g} m after {types[k]}, overlaps its tip edge",
                )
            continue
        if a.tip_xyz.shape != b.root_xyz.shape:
            return k + 1, (
                f"root frame of {types[k + 1]} has {len(b.root_xyz)} nodes but tip frame of "
                f"{types[k]} has {len(a.tip_xyz)}"
            )
        placed = b.root_xyz + np.array([a.length, 0.0, 0.0])
        gap = float(np.max(np.linalg.norm(placed - a.tip_xyz, axis=1)))
        scale = max(1.0, float(np.max(np.abs(a.tip_xyz))), a.length)
        if gap > INTERFACE_TOL * scale:
            return k + 1, (
                f"root frame of {types[k + 1]}, placed {a.length:g} m after {types[k]}, does not "
                f"meet the tip frame of {types[k]} (largest gap {gap:.6g} m)"
            )
    return None


# --------------------------------------------------------------------------
# Whole files


def load_seed(path, known_types: Mapping[str, Interface] | None = None) -> SeedFile:
    """Read and validate a seed / import file.

    ``known_types`` are the types already in the database (name -> Interface);
    sequences may name them. Types defined in the file take precedence.
    """
    return parse_seed(read_yaml(path), str(path), known_types)


def parse_seed(data, source: str, known_types: Mapping[str, Interface] | None = None) -> SeedFile:
    """Validate the parsed YAML document ``data`` of file ``source``."""
    if not isinstance(data, dict):
        what = "the file is empty" if data is None else "the document is not a mapping"
        raise InputError(source, "(document)", data, f"{what}; expected a mapping with schema_version, ...")
    file_types = data.get("substructure_types")
    known = set(known_types or {}) | (set(file_types) if isinstance(file_types, dict) else set())
    doc = validate(SeedFileSchema, data, source, context={"known_types": known})
    types = {
        name: _build_type(name, entry, source, f"substructure_types.{name}")
        for name, entry in (doc.substructure_types or {}).items()
    }
    interfaces = dict(known_types or {})
    interfaces.update({n: Interface.of_model(t.model) for n, t in types.items()})
    sequences = {}
    for name, entry in (doc.assembly_sequences or {}).items():
        seq = SequenceDefinition(name, entry.description or "", entry.type_names())
        _check_sequence_interfaces(seq, data["assembly_sequences"][name], interfaces, source)
        sequences[name] = seq
    return SeedFile(source, doc.schema_version, types, sequences)


def _check_sequence_interfaces(seq: SequenceDefinition, entry: dict, interfaces, src: str) -> None:
    bad = interface_mismatch(seq.types, interfaces)
    if bad is None:
        return
    k, reason = bad
    path = f"assembly_sequences.{seq.name}"
    field_path = f"{path}.types[{k}]" if "types" in entry else f"{path}.repeat.type"
    raise InputError(src, field_path, seq.types[k], reason)
