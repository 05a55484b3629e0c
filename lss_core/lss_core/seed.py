"""Parse and validate substructure seed / import YAML files.

A seed file (``msgs_config/config/substructures.yaml``) and the files given to
``lss db import`` share one format::

    schema_version: 1
    substructure_types:
      NAME:
        kind: bay_truss | truss
        description: ...                      # optional
        geometry: {...}                       # depends on kind, see below
        material: {youngs_modulus: Pa, density: kg/m^3, poisson_ratio: -}
        section: {area: m^2}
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
a frame is a list of node indices.

Every problem raises :class:`~lss_core.errors.InputError` naming the
file, the dotted field path (``substructure_types.NAME.material.density``,
``assembly_sequences.NAME.types[2]``) and the offending value.

Numbers follow YAML 1.2 (``7.0e10`` and ``70e9`` are floats, ``yes``/``no``
are strings, not booleans); duplicate keys are an error.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from lss_core.dynamics.substructure import REQUIRED_FRAMES, SubstructureModel
from lss_core.dynamics.truss import TrussSpec, bay_truss_geometry, build_truss_model, frame_nodes, rigid_body_mode_count
from lss_core.errors import InputError
from lss_core.yaml_io import parse_yaml_text, read_yaml  # noqa: F401 - re-exported for callers

#: The seed-file format version this module reads.
SCHEMA_VERSION = 1

#: Substructure kinds understood by :func:`parse_type`.
KINDS = ("bay_truss", "truss")

#: Zero-energy modes of a free, mechanism-free 3-D substructure.
RIGID_BODY_MODES = 6

#: Relative tolerance (of the largest coordinate, at least 1 m) for
#: interface-frame positions to coincide when substructures are joined.
INTERFACE_TOL = 1e-9

_TOP_FIELDS = ("schema_version", "substructure_types", "assembly_sequences")
_TYPE_FIELDS = ("kind", "description", "geometry", "material", "section", "damping", "frames")
_GEOMETRY_FIELDS = {"bay_truss": ("bays", "bay_length", "width"), "truss": ("nodes", "rods", "length")}
_MATERIAL_FIELDS = ("youngs_modulus", "density", "poisson_ratio")
_SECTION_FIELDS = ("area",)
_DAMPING_FIELDS = ("stiffness_proportional",)
_SEQUENCE_FIELDS = ("description", "types", "repeat")
_REPEAT_FIELDS = ("type", "count")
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
    """

    root_xyz: np.ndarray
    tip_xyz: np.ndarray
    length: float

    @classmethod
    def of(cls, node_xyz, frames: Mapping[str, Iterable[int]], length: float) -> Interface:
        xyz = np.asarray(node_xyz, dtype=np.float64)
        return cls(xyz[list(frames["root"])], xyz[list(frames["tip"])], float(length))


@dataclass(frozen=True)
class SeedFile:
    """A validated seed / import file."""

    source: str
    schema_version: int
    types: dict = field(default_factory=dict)
    sequences: dict = field(default_factory=dict)


# --------------------------------------------------------------------------
# Field helpers


def _join(path: str, key) -> str:
    return f"{path}.{key}" if path else str(key)


def _fields(value, src: str, path: str, allowed: tuple, required: tuple = ()) -> dict:
    """Check that ``value`` is a mapping with only ``allowed`` and all ``required`` keys."""
    listed = ", ".join(allowed)
    if not isinstance(value, dict):
        raise InputError(src, path or "(document)", value, f"must be a mapping with fields: {listed}")
    for key in value:
        if key not in allowed:
            raise InputError(src, _join(path, key), value[key], f"unknown field; allowed fields here: {listed}")
    for key in required:
        if key not in value:
            raise InputError(src, _join(path, key), None, f"required field missing; fields here: {listed}")
    return value


def _name(key, src: str, path: str, what: str) -> str:
    if not isinstance(key, str) or not _NAME_RE.match(key):
        raise InputError(
            src,
            _join(path, key),
            key,
            f"{what} names must be strings of letters, digits, '_', '.', '-' starting with a letter or '_'",
        )
    return key


def _real(
    value, src: str, path: str, *, lower: float | None = None, strict: bool = True, upper: float | None = None
) -> float:
    """A finite number (int or float, not bool), optionally bounded; returns float.

    ``lower`` with ``strict`` requires ``value > lower``, without ``value >= lower``;
    ``upper`` requires ``value < upper``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(src, path, value, f"must be a number, got {type(value).__name__}")
    x = float(value)
    if not math.isfinite(x):
        raise InputError(src, path, value, "must be a finite number")
    if lower is not None and (x <= lower if strict else x < lower):
        raise InputError(src, path, value, f"must be {'>' if strict else '>='} {lower:g}")
    if upper is not None and x >= upper:
        raise InputError(src, path, value, f"must be < {upper:g}")
    return x


def _integer(value, src: str, path: str, lo: int | None = None, hi: int | None = None, what: str = "an integer") -> int:
    """An int (not bool) in ``lo..hi`` inclusive; ``what`` names it in the reason."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InputError(src, path, value, f"must be {what}, got {type(value).__name__}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        span = f"in {lo}..{hi}" if hi is not None else f">= {lo}"
        raise InputError(src, path, value, f"must be {what} {span}")
    return int(value)


def _list(value, src: str, path: str, what: str, min_len: int = 1) -> list:
    if not isinstance(value, list):
        raise InputError(src, path, value, f"must be a list of {what}")
    if len(value) < min_len:
        raise InputError(src, path, value, f"must be a list of at least {min_len} {what}")
    return value


def _text(value, src: str, path: str) -> str:
    if value is None:
        return ""
    if not isinstance(value, str):
        raise InputError(src, path, value, f"must be a string, got {type(value).__name__}")
    return value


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
    entry = _fields(entry, source, path, _TYPE_FIELDS, ("kind", "geometry", "material", "section", "damping", "frames"))
    kind = entry["kind"]
    if kind not in KINDS:
        raise InputError(source, f"{path}.kind", kind, f"must be one of: {', '.join(KINDS)}")
    description = _text(entry.get("description"), source, f"{path}.description")
    material = _parse_material(entry["material"], source, f"{path}.material")
    section = _parse_section(entry["section"], source, f"{path}.section")
    damping = _parse_damping(entry["damping"], source, f"{path}.damping")
    if kind == "bay_truss":
        geometry, xyz, rods, length = _parse_bay_geometry(entry["geometry"], source, f"{path}.geometry")
        frames_spec, frames = _parse_bay_frames(entry["frames"], geometry["bays"], source, f"{path}.frames")
    else:
        geometry, xyz, rods, length = _parse_truss_geometry(entry["geometry"], source, f"{path}.geometry")
        frames_spec, frames = _parse_node_frames(entry["frames"], len(xyz), source, f"{path}.frames")
    _check_root_tip(frames, frames_spec, source, f"{path}.frames")
    spec = TrussSpec(
        node_xyz=xyz,
        rods=rods,
        youngs_modulus=material["youngs_modulus"],
        density=material["density"],
        area=section["area"],
        damping_beta=damping["stiffness_proportional"],
        frames=frames,
        length=length,
        poisson_ratio=material["poisson_ratio"],
    )
    model = build_truss_model(name, spec)
    modes = _check_mechanisms(model, source, f"{path}.geometry.rods" if kind == "truss" else path)
    normalised = {
        "kind": kind,
        "description": description,
        "geometry": geometry,
        "material": material,
        "section": section,
        "damping": damping,
        "frames": frames_spec,
    }
    return TypeDefinition(name, kind, description, normalised, model, modes)


def _parse_material(value, src: str, path: str) -> dict:
    m = _fields(value, src, path, _MATERIAL_FIELDS, ("youngs_modulus", "density"))
    return {
        "youngs_modulus": _real(m["youngs_modulus"], src, f"{path}.youngs_modulus", lower=0.0),
        "density": _real(m["density"], src, f"{path}.density", lower=0.0),
        "poisson_ratio": _real(m.get("poisson_ratio", 0.0), src, f"{path}.poisson_ratio", lower=-1.0, upper=0.5),
    }


def _parse_section(value, src: str, path: str) -> dict:
    s = _fields(value, src, path, _SECTION_FIELDS, _SECTION_FIELDS)
    return {"area": _real(s["area"], src, f"{path}.area", lower=0.0)}


def _parse_damping(value, src: str, path: str) -> dict:
    d = _fields(value, src, path, _DAMPING_FIELDS, _DAMPING_FIELDS)
    beta = _real(d["stiffness_proportional"], src, f"{path}.stiffness_proportional", lower=0.0, strict=False)
    return {"stiffness_proportional": beta}


def _parse_bay_geometry(value, src: str, path: str):
    """``{bays, bay_length, width}`` -> (normalised dict, node_xyz, rods, length m)."""
    g = _fields(value, src, path, _GEOMETRY_FIELDS["bay_truss"], _GEOMETRY_FIELDS["bay_truss"])
    geometry = {
        "bays": _integer(g["bays"], src, f"{path}.bays", lo=1),
        "bay_length": _real(g["bay_length"], src, f"{path}.bay_length", lower=0.0),
        "width": _real(g["width"], src, f"{path}.width", lower=0.0),
    }
    xyz, rods = bay_truss_geometry(geometry["bays"], geometry["bay_length"], geometry["width"])
    return geometry, xyz, rods, geometry["bays"] * geometry["bay_length"]


def _parse_truss_geometry(value, src: str, path: str):
    """``{nodes, rods, length}`` -> (normalised dict, node_xyz, rods, length m)."""
    g = _fields(value, src, path, _GEOMETRY_FIELDS["truss"], _GEOMETRY_FIELDS["truss"])
    xyz = _parse_nodes(g["nodes"], src, f"{path}.nodes")
    rods = _parse_rods(g["rods"], xyz, src, f"{path}.rods")
    length = _real(g["length"], src, f"{path}.length", lower=0.0)
    geometry = {"nodes": xyz.tolist(), "rods": rods.tolist(), "length": length}
    return geometry, xyz, rods, length


def _parse_nodes(value, src: str, path: str) -> np.ndarray:
    nodes = _list(value, src, path, "[x, y, z] node coordinates (m)", min_len=2)
    out = np.empty((len(nodes), 3))
    for i, node in enumerate(nodes):
        here = f"{path}[{i}]"
        if not isinstance(node, list) or len(node) != 3:
            raise InputError(src, here, node, "must be a list [x, y, z] of three numbers (m)")
        out[i] = [_real(x, src, f"{here}[{j}]") for j, x in enumerate(node)]
    return out


def _parse_rods(value, xyz: np.ndarray, src: str, path: str) -> np.ndarray:
    rods = _list(value, src, path, "[a, b] node-index pairs")
    n_nodes = len(xyz)
    seen = {}
    out = np.empty((len(rods), 2), dtype=np.int64)
    for i, rod in enumerate(rods):
        here = f"{path}[{i}]"
        if not isinstance(rod, list) or len(rod) != 2:
            raise InputError(src, here, rod, "must be a pair [a, b] of node indices")
        a, b = (_integer(n, src, f"{here}[{j}]", 0, n_nodes - 1, _node_index(n_nodes)) for j, n in enumerate(rod))
        if a == b:
            raise InputError(src, here, rod, "a rod must join two different nodes")
        key = (min(a, b), max(a, b))
        if key in seen:
            raise InputError(src, here, rod, f"duplicate rod: same nodes as {path}[{seen[key]}]")
        if np.linalg.norm(xyz[b] - xyz[a]) <= 0.0:
            raise InputError(src, here, rod, "rod has zero length: its nodes coincide")
        seen[key] = i
        out[i] = (a, b)
    return out


def _node_index(n_nodes: int) -> str:
    return f"the index of one of the {n_nodes} nodes,"


def _frame_fields(value, src: str, path: str) -> dict:
    """Frames mapping: the required names plus any extra well-formed names."""
    listed = ", ".join(REQUIRED_FRAMES)
    if not isinstance(value, dict):
        raise InputError(src, path, value, f"must be a mapping of frame names ({listed}, ...) to frames")
    for key in value:
        _name(key, src, path, "frame")
    for key in REQUIRED_FRAMES:
        if key not in value:
            raise InputError(src, _join(path, key), None, f"required frame missing; every type needs: {listed}")
    return value


def _parse_bay_frames(value, bays: int, src: str, path: str):
    """Frame indices 0..bays -> (normalised {name: index}, {name: node tuple})."""
    frames = _frame_fields(value, src, path)
    what = f"a frame index of the {bays}-bay truss"
    spec = {name: _integer(f, src, f"{path}.{name}", 0, bays, what) for name, f in frames.items()}
    return spec, {name: frame_nodes(f) for name, f in spec.items()}


def _parse_node_frames(value, n_nodes: int, src: str, path: str):
    """Node-index lists -> (normalised {name: [nodes]}, {name: node tuple})."""
    frames = _frame_fields(value, src, path)
    spec = {}
    for name, nodes in frames.items():
        here = f"{path}.{name}"
        _list(nodes, src, here, "node indices")
        idx = [_integer(n, src, f"{here}[{j}]", 0, n_nodes - 1, _node_index(n_nodes)) for j, n in enumerate(nodes)]
        if len(set(idx)) != len(idx):
            raise InputError(src, here, nodes, "a frame lists each node once")
        spec[name] = idx
    return spec, {name: tuple(nodes) for name, nodes in spec.items()}


def _check_root_tip(frames: dict, spec: dict, src: str, path: str) -> None:
    root, tip = frames["root"], frames["tip"]
    if len(root) != len(tip):
        raise InputError(
            src,
            f"{path}.tip",
            spec["tip"],
            f"tip frame has {len(tip)} nodes but root frame has {len(root)}; they are joined node by node "
            "and must have the same node count",
        )
    if set(root) & set(tip):
        raise InputError(src, f"{path}.tip", spec["tip"], "root and tip frames must not share nodes")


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
    entry = _fields(entry, source, path, _SEQUENCE_FIELDS)
    description = _text(entry.get("description"), source, f"{path}.description")
    if ("types" in entry) == ("repeat" in entry):
        raise InputError(source, path, entry, "give exactly one of 'types' (a list) or 'repeat' ({type, count})")
    known = sorted(set(known_types))
    if "types" in entry:
        names = _list(entry["types"], source, f"{path}.types", "substructure type names")
        types = tuple(_known_type(t, known, source, f"{path}.types[{i}]") for i, t in enumerate(names))
    else:
        rep = _fields(entry["repeat"], source, f"{path}.repeat", _REPEAT_FIELDS, _REPEAT_FIELDS)
        t = _known_type(rep["type"], known, source, f"{path}.repeat.type")
        types = (t,) * _integer(rep["count"], source, f"{path}.repeat.count", lo=1)
    return SequenceDefinition(name, description, types)


def _known_type(value, known: list, src: str, path: str) -> str:
    if not isinstance(value, str) or value not in known:
        raise InputError(
            src,
            path,
            value,
            f"unknown substructure type (neither in this file nor in the database); known types: "
            f"{', '.join(known) or '(none)'}",
        )
    return value


def interface_mismatch(types: Iterable[str], interfaces: Mapping[str, Interface]):
    """First joint of a sequence whose frames do not meet, else None.

    Substructure k+1 is placed ``interfaces[types[k]].length`` further along x
    than k; its root frame nodes must then coincide, node by node, with k's
    tip frame nodes. Returns ``(k + 1, reason)`` for the first bad joint.
    """
    types = list(types)
    for k in range(len(types) - 1):
        a, b = interfaces[types[k]], interfaces[types[k + 1]]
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
    if data is None:
        raise InputError(source, "(document)", None, "the file is empty; expected a mapping with schema_version, ...")
    top = _fields(data, source, "", _TOP_FIELDS, ("schema_version",))
    version = top["schema_version"]
    if isinstance(version, bool) or not isinstance(version, int) or version != SCHEMA_VERSION:
        raise InputError(
            source, "schema_version", version, f"unsupported schema version; this reader supports {SCHEMA_VERSION}"
        )
    if not top.get("substructure_types") and not top.get("assembly_sequences"):
        raise InputError(
            source,
            "substructure_types",
            top.get("substructure_types"),
            "the file defines no substructure types and no assembly sequences",
        )
    types = {
        name: parse_type(name, entry, source)
        for name, entry in _section(top, "substructure_types", source, "substructure type").items()
    }
    interfaces = dict(known_types or {})
    interfaces.update({n: Interface.of(t.model.node_xyz, t.model.frames, t.model.length) for n, t in types.items()})
    sequences = {}
    for name, entry in _section(top, "assembly_sequences", source, "assembly sequence").items():
        seq = parse_sequence(name, entry, source, interfaces)
        _check_sequence_interfaces(seq, entry, interfaces, source)
        sequences[name] = seq
    return SeedFile(source, int(version), types, sequences)


def _section(top: dict, key: str, src: str, what: str) -> dict:
    value = top.get(key, {})
    if not isinstance(value, dict):
        raise InputError(src, key, value, f"must be a mapping of {what} names to definitions")
    for name in value:
        _name(name, src, key, what)
    return value


def _check_sequence_interfaces(seq: SequenceDefinition, entry: dict, interfaces, src: str) -> None:
    bad = interface_mismatch(seq.types, interfaces)
    if bad is None:
        return
    k, reason = bad
    path = f"assembly_sequences.{seq.name}"
    field_path = f"{path}.types[{k}]" if "types" in entry else f"{path}.repeat.type"
    raise InputError(src, field_path, seq.types[k], reason)
