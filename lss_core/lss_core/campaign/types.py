"""Derived substructure types: one per dispersed instance (material dispersions).

Substructures of one type share one model (:meth:`SubstructureDatabase.load_model
<lss_core.database.store.SubstructureDatabase.load_model>`), and the
integrator builds its operators once per model and steps the substructures
that share it as one group. An instance whose E, ρ or damping is dispersed
is a different model: it gets its own type, the stored definition of its
base type with the changed values, named ``<base>-<12 hex digits>`` of the
SHA-256 of that definition (the same values give the same name, so a grid
over ``stages[*]`` makes one derived type that every instance shares). What
that costs against the shared-type path: one type build per derived type
(about 6 ms for truss_bay13) and one operator group per instance, measured in
docs/campaigns.md.

The campaign's workers build derived types in memory from the definition
(:func:`build_models`); for ``lss simulate`` of a case they are imported into
the campaign's database copy (``DIR/substructures.sqlite``) and written next
to the case as a seed-format file (``types.yaml``, for ``lss db import``).
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

from lss_core.campaign.canonical import sha256_of
from lss_core.errors import InputError

#: Hex digits of the definition's SHA-256 in a derived type's name.
NAME_DIGITS = 12
#: The seed format's schema version the import documents are written in.
SEED_SCHEMA_VERSION = 1


def derived_type_name(base: str, spec: dict) -> str:
    """``<base>-<first 12 hex digits of sha256(spec)>``."""
    return f"{base}-{sha256_of(spec)[:NAME_DIGITS]}"


def stored_spec(db, name: str) -> dict:
    """The stored seed-form definition of type ``name`` (``spec_json``); InputError if unknown."""
    row = db.connection.execute("SELECT spec_json FROM substructure_types WHERE name = ?", (name,)).fetchone()
    if row is None:
        known = ", ".join(db.type_names()) or "(none)"
        raise InputError(str(db.path), "substructure_types", name, f"unknown substructure type; known types: {known}")
    return json.loads(row[0])


def import_document(types: dict) -> dict:
    """A seed-format document holding ``types`` (name -> definition), for ``lss db import``."""
    return {"schema_version": SEED_SCHEMA_VERSION, "substructure_types": dict(sorted(types.items()))}


def build_definitions(types: dict, source: str) -> dict:
    """name -> :class:`~lss_core.elements.base.TypeDefinition` of each derived definition (validated, built)."""
    from lss_core.seed import parse_type

    return {name: parse_type(name, spec, source) for name, spec in types.items()}


def copy_database(src: Path, dest: Path) -> None:
    """Copy the SQLite database ``src`` to ``dest`` (SQLite's online backup: consistent while others read)."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(f".{dest.name}.tmp")
    if tmp.exists():
        tmp.unlink()
    source = sqlite3.connect(f"{Path(src).resolve().as_uri()}?mode=ro", uri=True)
    try:
        target = sqlite3.connect(tmp)
        try:
            source.backup(target)
        finally:
            target.close()
    finally:
        source.close()
    tmp.replace(dest)


def campaign_database(src: Path, dest: Path, import_file: Path) -> Path:
    """``dest``: a copy of the database ``src`` with the derived types of ``import_file`` added.

    An existing ``dest`` that already holds every type of the file is kept as it is.
    """
    from lss_core.database import open_database
    from lss_core.yaml_io import read_yaml

    wanted = set(read_yaml(import_file).get("substructure_types") or {})
    if dest.is_file():
        with open_database(dest, create=False) as db:
            if wanted <= set(db.type_names()):
                return dest
    else:
        copy_database(src, dest)
    with open_database(dest, create=False, readonly=False) as db:
        db.import_yaml(import_file)
    return dest
