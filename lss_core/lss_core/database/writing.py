"""Writing the database: creating it from the seed, atomically, and importing seed-format files.

:func:`create_database` validates the seed, builds the database in a
temporary file next to it and renames it into place; :func:`import_file`
(:meth:`SubstructureDatabase.import_yaml
<lss_core.database.store.SubstructureDatabase.import_yaml>`) adds or replaces
types and sequences in one transaction, after validating the whole file
against the database's types.
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import tempfile
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from lss_core.database.encoding import DATA_DTYPE, INDEX_DTYPE, encode_matrix, mass_kg, model_matrices
from lss_core.database.paths import default_database_path, default_seed_path
from lss_core.database.preflight import check_seed_size, check_writable
from lss_core.database.schema import (
    APPLICATION_ID,
    DATABASE_SCHEMA_VERSION,
    MATRIX_COLUMNS,
    SCHEMA_SQL,
    DatabaseError,
    connect,
    sequence_types,
    transaction,
    type_columns,
)
from lss_core.durable_files import fsync_directory
from lss_core.elements.base import Interface, TypeDefinition
from lss_core.elements.registry import element_kind
from lss_core.errors import InputError
from lss_core.seed import SeedFile, interface_mismatch, parse_seed, read_yaml


@dataclass
class ImportReport:
    """What :meth:`SubstructureDatabase.import_yaml` did, by name."""

    source: str
    types_added: list = field(default_factory=list)
    types_replaced: list = field(default_factory=list)
    types_unchanged: list = field(default_factory=list)
    sequences_added: list = field(default_factory=list)
    sequences_replaced: list = field(default_factory=list)
    sequences_unchanged: list = field(default_factory=list)

    def as_dict(self) -> dict:
        return asdict(self)


def create_database(path=None, seed=None, force: bool = False) -> Path:
    """Create the database at ``path`` from the seed file ``seed``.

    Validates the seed first, builds the database in a temporary file in the
    same directory and renames it into place, so ``path`` is either absent,
    the old database or the complete new one. Without ``force`` an existing
    database is an error; with it, it is atomically replaced.
    """
    path = Path(path) if path is not None else default_database_path()
    seed = Path(seed) if seed is not None else default_seed_path()
    if path.is_dir():
        raise DatabaseError(path, "(file)", str(path), "is a directory: give the path of the database file")
    if path.exists() and not force:
        raise DatabaseError(path, "(file)", str(path), "the database already exists; use --force to re-create it")
    if not build_database_file(path, seed, replace=force):
        raise DatabaseError(path, "(file)", str(path), "the database was created by another process meanwhile")
    return path


def build_database_file(path: Path, seed: Path, replace: bool) -> bool:
    """Build from ``seed`` into a temp file and move it to ``path``.

    Returns False if ``replace`` is false and ``path`` appeared meanwhile
    (the other process's database is kept).
    """
    data = read_yaml(seed)
    check_seed_size(data, str(seed))
    parsed = parse_seed(data, str(seed))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
    except OSError as exc:
        raise DatabaseError(path, "(file)", str(path), f"cannot create the database: {exc}") from exc
    try:
        _write_new_database(Path(tmp), parsed, seed)
        os.chmod(tmp, 0o644)
        return _move_into_place(Path(tmp), path, replace)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _write_new_database(tmp: Path, parsed: SeedFile, seed: Path) -> None:
    """Schema, meta and the seed's content into the empty file ``tmp``; fsynced."""
    con = connect(tmp, "rw")
    try:
        con.execute("PRAGMA journal_mode = MEMORY")
        with transaction(con):
            for statement in SCHEMA_SQL.split(";"):
                if statement.strip():
                    con.execute(statement)
            con.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            con.execute(f"PRAGMA user_version = {DATABASE_SCHEMA_VERSION}")
            meta = {
                "schema_version": str(DATABASE_SCHEMA_VERSION),
                "created": _now(),
                "created_by": "lss_core.database",
                "seed": str(seed),
                "seed_sha256": _file_sha256(seed),
            }
            con.executemany("INSERT INTO meta(key, value) VALUES (?, ?)", meta.items())
            write_content(con, parsed, str(seed), ImportReport(str(seed)))
    finally:
        con.close()
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())


def _move_into_place(tmp: Path, path: Path, replace: bool) -> bool:
    if replace:
        os.replace(tmp, path)
    else:
        try:
            os.link(tmp, path)  # atomic, never clobbers
        except FileExistsError:
            return False
        except OSError:  # no hard links on this file system
            if path.exists():
                return False
            os.replace(tmp, path)
    fsync_directory(path.parent)
    return True


def write_content(con: sqlite3.Connection, parsed: SeedFile, source: str, report: ImportReport) -> ImportReport:
    """Insert or replace the file's types and sequences (inside a transaction)."""
    created = _now()
    for _name, definition in parsed.types.items():
        _write_type(con, definition, source, created, report)
    for _name, seq in parsed.sequences.items():
        _write_sequence(con, seq, source, created, report)
    return report


def _write_type(con, definition: TypeDefinition, source: str, created: str, report: ImportReport) -> None:
    model = definition.model
    spec_json = json.dumps(definition.spec, sort_keys=True)
    old = con.execute(
        "SELECT content_hash, spec_json FROM substructure_types WHERE name = ?", (definition.name,)
    ).fetchone()
    if old is not None and tuple(old) == (model.content_hash, spec_json):
        report.types_unchanged.append(definition.name)
        return
    row = {
        "name": definition.name,
        "kind": definition.kind,
        "description": definition.description,
        "spec_json": spec_json,
        "parameters_json": json.dumps(dict(model.parameters), sort_keys=True),
        "n_nodes": model.n_nodes,
        "n_rods": int(model.rods.shape[0]),
        "node_xyz": np.ascontiguousarray(model.node_xyz, dtype=DATA_DTYPE).tobytes(),
        "rods": np.ascontiguousarray(model.rods, dtype=INDEX_DTYPE).tobytes(),
        "n_elements": int(model.elements.shape[0]),
        "elements": np.ascontiguousarray(model.elements, dtype=INDEX_DTYPE).tobytes(),
        "frames_json": json.dumps({k: [int(n) for n in v] for k, v in model.frames.items()}),
        "length": float(model.length),
        "mass_kg": mass_kg(model),
        "content_hash": model.content_hash,
        "source": source,
        "created": created,
    }
    columns = type_columns(con)
    if "elements" not in columns and element_kind(model.kind).database_version > 1:
        raise InputError(
            source,
            f"substructure_types.{definition.name}.kind",
            definition.kind,
            "this database has schema version 1, which holds trusses only; re-create it with "
            "`lss db init --force` (it is then seeded with the panel types too) and import again",
        )
    updates = ", ".join(f"{c} = excluded.{c}" for c in columns[1:])
    con.execute(
        f"INSERT INTO substructure_types ({', '.join(columns)}) VALUES ({', '.join('?' * len(columns))}) "
        f"ON CONFLICT(name) DO UPDATE SET {updates}",
        tuple(row[c] for c in columns),
    )
    con.execute("DELETE FROM type_matrices WHERE type_name = ?", (definition.name,))
    for matrix_name, mat in model_matrices(model).items():
        cols = {"type_name": definition.name, "matrix": matrix_name, **encode_matrix(mat)}
        con.execute(
            f"INSERT INTO type_matrices ({', '.join(MATRIX_COLUMNS)}) VALUES ({', '.join('?' * len(cols))})",
            tuple(cols[c] for c in MATRIX_COLUMNS),
        )
    (report.types_replaced if old is not None else report.types_added).append(definition.name)


def _write_sequence(con, seq, source: str, created: str, report: ImportReport) -> None:
    old = con.execute("SELECT description FROM assembly_sequences WHERE name = ?", (seq.name,)).fetchone()
    if old is not None:
        old_types = sequence_types(con, seq.name)
        if old["description"] == seq.description and old_types == list(seq.types):
            report.sequences_unchanged.append(seq.name)
            return
    con.execute(
        "INSERT INTO assembly_sequences (name, description, source, created) VALUES (?, ?, ?, ?) "
        "ON CONFLICT(name) DO UPDATE SET description = excluded.description, source = excluded.source, "
        "created = excluded.created",
        (seq.name, seq.description, source, created),
    )
    con.execute("DELETE FROM sequence_entries WHERE sequence_name = ?", (seq.name,))
    con.executemany(
        "INSERT INTO sequence_entries (sequence_name, position, type_name) VALUES (?, ?, ?)",
        [(seq.name, i, t) for i, t in enumerate(seq.types)],
    )
    (report.sequences_replaced if old is not None else report.sequences_added).append(seq.name)


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _file_sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def import_file(db, path) -> ImportReport:
    """Add or replace the types and sequences of a seed-format YAML file in the open database ``db``.

    One transaction: the file is validated completely (against the
    database's types, under the write lock) before anything is written,
    and any error rolls back, leaving the database exactly as it was.
    """
    if db.readonly:
        raise DatabaseError(db.path, "(file)", str(db.path), "opened read-only; open with readonly=False to import")
    check_writable(db.path)
    data = read_yaml(path)
    check_seed_size(data, str(path))
    try:
        with transaction(db.connection) as con:
            known = db.interfaces()
            parsed = parse_seed(data, str(path), known)
            _check_stored_sequences(db, parsed, known)
            return write_content(con, parsed, str(path), ImportReport(str(path)))
    except sqlite3.OperationalError as exc:
        if "readonly" not in str(exc) and "read-only" not in str(exc):
            raise
        raise DatabaseError(
            db.path, "(file)", str(db.path), f"cannot be written ({exc}); nothing was imported"
        ) from None


def _check_stored_sequences(db, parsed: SeedFile, known: dict) -> None:
    """Stored sequences the file does not replace must still fit its new types."""
    final = dict(known)
    final.update({n: Interface.of_model(t.model) for n, t in parsed.types.items()})
    for seq in db.list_sequences():
        if seq.name in parsed.sequences or not set(seq.types) & set(parsed.types):
            continue
        bad = interface_mismatch(seq.types, final)
        if bad is not None:
            k, reason = bad
            culprit = seq.types[k] if seq.types[k] in parsed.types else seq.types[k - 1]
            raise InputError(
                parsed.source,
                f"substructure_types.{culprit}.frames",
                parsed.types[culprit].spec["frames"],
                f"{reason}; this breaks sequence {seq.name!r} stored in {db.path}",
            )
