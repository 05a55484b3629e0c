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

Each ``kind:`` is a seed form of an element kind (:mod:`lss_core.elements`),
which says its geometry, frames and checks: ``bay_truss`` and ``truss`` in
:mod:`lss_core.elements.truss`, ``plate`` in :mod:`lss_core.elements.plate`.
The schema of a file is the union of the registered forms' schemas.

Every problem raises :class:`~lss_core.errors.InputError` naming the
file, the dotted field path (``substructure_types.NAME.material.density``,
``assembly_sequences.NAME.types[2]``) and the offending value.

Numbers follow YAML 1.2 (``7.0e10`` and ``70e9`` are floats, ``yes``/``no``
are strings, not booleans); duplicate keys are an error.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Annotated, Union

from pydantic import AfterValidator, Discriminator, Field, Strict, Tag, ValidationInfo, field_validator, model_validator

from lss_core.elements.base import INTERFACE_TOL, Interface, TypeDefinition  # noqa: F401 - re-exported for callers
from lss_core.elements.plate import PLATE_MAX_ASPECT  # noqa: F401 - re-exported for callers
from lss_core.elements.registry import joint_rule, kind_of, no_joint_reason, seed_form, seed_forms
from lss_core.elements.schema import SeedSchema, check_name
from lss_core.elements.truss import RIGID_BODY_MODES  # noqa: F401 - re-exported for callers
from lss_core.errors import InputError
from lss_core.schema import Integer, field_error, validate
from lss_core.yaml_io import parse_yaml_text, read_yaml  # noqa: F401 - re-exported for callers

#: The seed-file format version this module reads.
SCHEMA_VERSION = 1


# --------------------------------------------------------------------------
# Results


@dataclass(frozen=True)
class SequenceDefinition:
    """A validated assembly sequence: substructure types in assembly order."""

    name: str
    description: str
    types: tuple


@dataclass(frozen=True)
class SeedFile:
    """A validated seed / import file."""

    source: str
    schema_version: int
    types: dict = field(default_factory=dict)
    sequences: dict = field(default_factory=dict)


# --------------------------------------------------------------------------
# The schema (docs/formats.md is generated from it)


TypeName = Annotated[str, Strict(), check_name("substructure type")]
SequenceName = Annotated[str, Strict(), check_name("assembly sequence")]


def _known_type(value: str, info: ValidationInfo) -> str:
    known = sorted((info.context or {}).get("known_types", ()))
    if value not in known:
        raise ValueError(
            f"unknown substructure type (neither in this file nor in the database); known types: "
            f"{', '.join(known) or '(none)'}"
        )
    return value


KnownType = Annotated[str, Strict(), AfterValidator(_known_type)]


class RepeatSchema(SeedSchema):
    """``repeat``: one type, several times."""

    type: KnownType = Field(description="substructure type name, -")
    count: Integer = Field(ge=1, description="number of substructures, -")


class TypesSequenceSchema(SeedSchema):
    """An assembly sequence as an explicit list of types."""

    description: str | None = Field(None, description="one line for listings, -")
    types: list[KnownType] = Field(min_length=1, description="substructure type names in assembly order, -")

    def type_names(self) -> tuple[str, ...]:
        return tuple(self.types)


class RepeatSequenceSchema(SeedSchema):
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


@lru_cache(maxsize=8)
def _schemas(type_schemas: tuple) -> tuple:
    """(the union of the type schemas, the file schema) for the seed forms' schemas ``type_schemas``."""
    type_schema = Annotated[Union[type_schemas], Field(discriminator="kind")]  # noqa: UP007 - a union of a tuple

    class SeedFileSchema(SeedSchema):
        """A seed / import file."""

        schema_version: Integer = Field(description=f"format version, must be {SCHEMA_VERSION}, -")
        substructure_types: dict[TypeName, type_schema] | None = Field(None, description="substructure types by name")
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

    return type_schema, SeedFileSchema


def current_schemas() -> tuple:
    """(union of type schemas, file schema) of the element kinds registered now."""
    return _schemas(tuple(form.schema for form in seed_forms()))


#: One substructure type (its ``kind`` chooses the geometry and frame forms) and the whole file,
#: for the built-in kinds: docs/formats.md is generated from them. Parsing uses :func:`current_schemas`.
SubstructureTypeSchema, SeedFileSchema = current_schemas()


# --------------------------------------------------------------------------
# Substructure types


def parse_type(name: str, entry, source: str, prefix: str | None = None) -> TypeDefinition:
    """Validate one substructure type and compute its matrices.

    ``entry`` is the type's mapping from a YAML file or a stored spec (JSON);
    ``prefix`` is its dotted field path (default ``substructure_types.NAME``).
    Raises InputError for any problem, including mechanisms (a free truss
    stiffness with more than 6 zero-energy modes).
    """
    path = prefix or f"substructure_types.{name}"
    return _build_type(name, validate(current_schemas()[0], entry, source, path), source, path)


def _build_type(name: str, t, source: str, path: str) -> TypeDefinition:
    """The matrices of a validated type (its seed form's build), with the checks that need them."""
    return seed_form(t.kind).build(name, t, source, path)


# --------------------------------------------------------------------------
# Assembly sequences


def interface_mismatch(types: Iterable[str], interfaces: Mapping[str, Interface]):
    """First joint of a sequence whose frames do not meet, else None.

    Substructure k+1 is placed ``interfaces[types[k]].length`` further along x
    than k; the joint rule of the two kinds (:mod:`lss_core.elements`) says
    whether their frames meet (a truss's root frame must coincide with the
    previous tip frame node by node, a panel's root edge face the previous
    panel's tip edge), and a pair of kinds without a rule cannot be joined.
    Returns ``(k + 1, reason)`` for the first bad joint.
    """
    types = list(types)
    for k in range(len(types) - 1):
        a, b = interfaces[types[k]], interfaces[types[k + 1]]
        rule = joint_rule(a.kind, b.kind)
        if rule is None:
            noun_a, noun_b = kind_of(a.kind).noun, kind_of(b.kind).noun
            reason = f"{types[k + 1]} is a {noun_b} and {types[k]} a {noun_a}: {no_joint_reason(a.kind, b.kind)}"
        else:
            reason = rule.mismatch(types[k], a, types[k + 1], b)
        if reason is not None:
            return k + 1, reason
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
    doc = validate(current_schemas()[1], data, source, context={"known_types": known})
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
