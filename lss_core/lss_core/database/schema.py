"""The SQLite file of the substructure database: its schema, version, connections and errors.

Schema (version :data:`DATABASE_SCHEMA_VERSION`, in ``PRAGMA user_version``
and ``meta.schema_version``; ``PRAGMA application_id`` = :data:`APPLICATION_ID`):
the tables of :data:`SCHEMA_SQL`, described in :mod:`lss_core.database`.
Readers use read-only connections (SQLite URI ``mode=ro``); every write is one
``BEGIN IMMEDIATE`` ... ``COMMIT`` transaction (:func:`transaction`), rolled
back on any error.
"""

from __future__ import annotations

import sqlite3
from contextlib import contextmanager
from pathlib import Path

from lss_core.errors import InputError

#: Version of the SQLite schema this package writes. Version 2 added the plate
#: elements (``n_elements``, ``elements``) and allows ``n_rods = 0``.
DATABASE_SCHEMA_VERSION = 2
#: Versions it reads: a version-1 database holds trusses only (plates cannot be imported into it).
READABLE_SCHEMA_VERSIONS = (1, 2)

#: ``PRAGMA application_id`` of an lss substructure database ("LSSD").
APPLICATION_ID = 0x4C535344

#: Stored matrices of each type, and the SubstructureModel attribute they fill.
MATRIX_NAMES = ("mass_consistent", "mass_lumped", "stiffness", "damping")

SCHEMA_SQL = """
CREATE TABLE meta (
    key   TEXT PRIMARY KEY,
    value TEXT NOT NULL
);
CREATE TABLE substructure_types (
    name            TEXT PRIMARY KEY,
    kind            TEXT NOT NULL,
    description     TEXT NOT NULL,
    spec_json       TEXT NOT NULL,
    parameters_json TEXT NOT NULL,
    n_nodes         INTEGER NOT NULL CHECK (n_nodes > 0),
    n_rods          INTEGER NOT NULL CHECK (n_rods >= 0),
    node_xyz        BLOB NOT NULL,
    rods            BLOB NOT NULL,
    n_elements      INTEGER NOT NULL DEFAULT 0 CHECK (n_elements >= 0),
    elements        BLOB NOT NULL DEFAULT x'',
    frames_json     TEXT NOT NULL,
    length          REAL NOT NULL,
    mass_kg         REAL NOT NULL,
    content_hash    TEXT NOT NULL,
    source          TEXT NOT NULL,
    created         TEXT NOT NULL
);
CREATE TABLE type_matrices (
    type_name   TEXT NOT NULL REFERENCES substructure_types(name) ON DELETE CASCADE,
    matrix      TEXT NOT NULL CHECK (matrix IN ('mass_consistent', 'mass_lumped', 'stiffness', 'damping')),
    n_rows      INTEGER NOT NULL,
    n_cols      INTEGER NOT NULL,
    nnz         INTEGER NOT NULL,
    dtype       TEXT NOT NULL,
    index_dtype TEXT NOT NULL,
    indptr      BLOB NOT NULL,
    indices     BLOB NOT NULL,
    data        BLOB NOT NULL,
    sha256      TEXT NOT NULL,
    PRIMARY KEY (type_name, matrix)
);
CREATE TABLE assembly_sequences (
    name        TEXT PRIMARY KEY,
    description TEXT NOT NULL,
    source      TEXT NOT NULL,
    created     TEXT NOT NULL
);
CREATE TABLE sequence_entries (
    sequence_name TEXT NOT NULL REFERENCES assembly_sequences(name) ON DELETE CASCADE,
    position      INTEGER NOT NULL CHECK (position >= 0),
    type_name     TEXT NOT NULL REFERENCES substructure_types(name),
    PRIMARY KEY (sequence_name, position)
);
"""

TYPE_COLUMNS = (
    "name",
    "kind",
    "description",
    "spec_json",
    "parameters_json",
    "n_nodes",
    "n_rods",
    "node_xyz",
    "rods",
    "n_elements",
    "elements",
    "frames_json",
    "length",
    "mass_kg",
    "content_hash",
    "source",
    "created",
)
MATRIX_COLUMNS = (
    "type_name",
    "matrix",
    "n_rows",
    "n_cols",
    "nnz",
    "dtype",
    "index_dtype",
    "indptr",
    "indices",
    "data",
    "sha256",
)


class DatabaseError(InputError):
    """A problem with the database file itself (source = the database path)."""


class DatabaseIntegrityError(DatabaseError):
    """Stored content does not match its SHA-256: the database is corrupted."""


def connect(path: Path, mode: str) -> sqlite3.Connection:
    """Autocommit connection (transactions are explicit) with mode ``ro`` or ``rw``."""
    uri = f"{Path(path).resolve().as_uri()}?mode={mode}"
    con = sqlite3.connect(uri, uri=True, isolation_level=None, timeout=30.0)
    con.row_factory = sqlite3.Row
    con.execute("PRAGMA foreign_keys = ON")
    return con


@contextmanager
def transaction(con: sqlite3.Connection):
    """``BEGIN IMMEDIATE`` ... ``COMMIT``; ``ROLLBACK`` on any exception."""
    con.execute("BEGIN IMMEDIATE")
    try:
        yield con
        con.execute("COMMIT")
    except BaseException:
        if con.in_transaction:
            con.execute("ROLLBACK")
        raise


def type_columns(con) -> tuple:
    """The columns of ``substructure_types`` this database has (version 1: no plate elements)."""
    have = {r[1] for r in con.execute("PRAGMA table_info(substructure_types)")}
    return tuple(c for c in TYPE_COLUMNS if c in have)


def sequence_types(con, name: str) -> list:
    rows = con.execute(
        "SELECT type_name FROM sequence_entries WHERE sequence_name = ? ORDER BY position", (name,)
    ).fetchall()
    return [r[0] for r in rows]
