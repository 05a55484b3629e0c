"""The substructure database: substructure types and assembly sequences in SQLite.

docs/model.md section 1: each substructure's model comes from a database and is
never changed after it is added. A type's assembled matrices are stored (not
recomputed) and verified against their SHA-256 whenever they are loaded.

Paths
-----
- database: ``$LSS_DATABASE`` if set, else
  ``${XDG_DATA_HOME:-~/.local/share}/lss/substructures.sqlite``
  (:func:`default_database_path`);
- seed: ``$LSS_SEED`` if set, else the repository's
  ``msgs_config/config/substructures.yaml`` (editable install), else
  ``<sys.prefix>/share/lss_msgs/config/substructures.yaml``
  (:func:`default_seed_path`).

:func:`open_database` creates a missing database from the seed, atomically
(built in a temporary file next to it, then renamed into place). Readers use
read-only connections (SQLite URI ``mode=ro``); every write is one
``BEGIN IMMEDIATE`` ... ``COMMIT`` transaction, rolled back on any error.

Schema (version :data:`DATABASE_SCHEMA_VERSION`, in ``PRAGMA user_version``
and ``meta.schema_version``; ``PRAGMA application_id`` = :data:`APPLICATION_ID`):

- ``meta(key, value)``: schema_version, created (ISO 8601 UTC), created_by,
  seed (path) and seed_sha256;
- ``substructure_types``: name, kind, description, spec_json (the validated
  definition, :attr:`~lss_core.seed.TypeDefinition.spec`),
  parameters_json (E Pa, ρ kg/m³, A m², β s, ν; a plate's h m, D N·m, size,
  mesh and gap), n_nodes, n_rods (0 for a plate),
  node_xyz (BLOB float64 ``<f8``, shape (n_nodes, 3), m), rods (BLOB int64
  ``<i8``, shape (n_rods, 2)), n_elements and elements (a plate's four-node
  elements, BLOB int64 ``<i8``, shape (n_elements, 4); schema version 2),
  frames_json ({name: [node, ...]}),
  length (m), mass_kg, content_hash (:func:`~lss_core.dynamics.substructure.model_hash`),
  source (file imported from), created;
- ``type_matrices``: one row per type and matrix ``mass_consistent``,
  ``mass_lumped`` (kg), ``stiffness`` (N/m), ``damping`` (N·s/m): CSR arrays
  indptr / indices (``<i8``) and data (``<f8``) as BLOBs, n_rows, n_cols,
  nnz, dtype, index_dtype and sha256 (:func:`matrix_sha256`);
- ``assembly_sequences(name, description, source, created)`` and
  ``sequence_entries(sequence_name, position, type_name)``, position 0-based.
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import tempfile
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from lss_core.config_paths import config_dir
from lss_core.durable_files import fsync_directory
from lss_core.dynamics.substructure import DOF_PER_NODE, SubstructureModel, model_hash
from lss_core.dynamics.truss import rigid_body_mode_count
from lss_core.elements.registry import element_kind, kind_of, seed_form
from lss_core.errors import InputError
from lss_core.resources import available_memory, format_bytes
from lss_core.seed import (
    Interface,
    SeedFile,
    TypeDefinition,
    interface_mismatch,
    parse_seed,
    parse_type,
    read_yaml,
)

#: Version of the SQLite schema this module writes. Version 2 added the plate
#: elements (``n_elements``, ``elements``) and allows ``n_rods = 0``.
DATABASE_SCHEMA_VERSION = 2
#: Versions it reads: a version-1 database holds trusses only (plates cannot be imported into it).
READABLE_SCHEMA_VERSIONS = (1, 2)

#: ``PRAGMA application_id`` of an lss substructure database ("LSSD").
APPLICATION_ID = 0x4C535344

#: Stored matrices of each type, and the SubstructureModel attribute they fill.
MATRIX_NAMES = ("mass_consistent", "mass_lumped", "stiffness", "damping")

_DATA_DTYPE = "<f8"
_INDEX_DTYPE = "<i8"

#: Relative tolerance (of the largest entry) when check() compares the stored
#: matrices with ones rebuilt from the stored spec.
REBUILD_RTOL = 1e-12

_SCHEMA_SQL = """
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

_TYPE_COLUMNS = (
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
_MATRIX_COLUMNS = (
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


# --------------------------------------------------------------------------
# Errors and results


class DatabaseError(InputError):
    """A problem with the database file itself (source = the database path)."""


class DatabaseIntegrityError(DatabaseError):
    """Stored content does not match its SHA-256: the database is corrupted."""


@dataclass(frozen=True)
class TypeSummary:
    """One row of :meth:`SubstructureDatabase.list_types` (mass in kg, length in m)."""

    name: str
    kind: str
    n_nodes: int
    n_dof: int
    n_rods: int
    mass_kg: float
    length: float
    content_hash: str
    description: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class SequenceSummary:
    """One row of :meth:`SubstructureDatabase.list_sequences`."""

    name: str
    description: str
    types: tuple

    def as_dict(self) -> dict:
        return {"name": self.name, "description": self.description, "types": list(self.types)}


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


@dataclass
class CheckReport:
    """Result of :meth:`SubstructureDatabase.check`: ``ok`` when ``problems`` is empty."""

    path: str
    problems: list = field(default_factory=list)
    types_checked: int = 0
    sequences_checked: int = 0

    @property
    def ok(self) -> bool:
        return not self.problems

    def as_dict(self) -> dict:
        return {**asdict(self), "ok": self.ok}


# --------------------------------------------------------------------------
# Paths


def default_database_path() -> Path:
    """``$LSS_DATABASE``, else ``${XDG_DATA_HOME:-~/.local/share}/lss/substructures.sqlite``."""
    env = os.environ.get("LSS_DATABASE")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_DATA_HOME")
    base = Path(xdg) if xdg and os.path.isabs(xdg) else Path.home() / ".local" / "share"
    return base / "lss" / "substructures.sqlite"


def default_seed_path() -> Path:
    """``$LSS_SEED``, else ``substructures.yaml`` in the configuration directory.

    The configuration directory is :func:`lss_core.config_paths.config_dir`
    (the source tree's ``msgs_config/config`` or the installed
    ``share/lss_msgs/config``).
    """
    env = os.environ.get("LSS_SEED")
    if env:
        return Path(env).expanduser()
    return config_dir() / "substructures.yaml"


# --------------------------------------------------------------------------
# Matrix and array encoding


def matrix_sha256(
    n_rows: int, n_cols: int, dtype: str, index_dtype: str, indptr: bytes, indices: bytes, data: bytes
) -> str:
    """SHA-256 (hex) of a stored CSR matrix: ``"rows,cols;dtype;index_dtype;"`` then the three BLOBs."""
    h = hashlib.sha256(f"{n_rows},{n_cols};{dtype};{index_dtype};".encode())
    for blob in (indptr, indices, data):
        h.update(bytes(blob))
    return h.hexdigest()


def encode_matrix(mat) -> dict:
    """CSR columns of ``type_matrices`` (without type_name / matrix) for a sparse matrix."""
    csr = sp.csr_matrix(mat, copy=True)
    csr.sum_duplicates()
    csr.sort_indices()
    cols = {
        "n_rows": int(csr.shape[0]),
        "n_cols": int(csr.shape[1]),
        "nnz": int(csr.nnz),
        "dtype": _DATA_DTYPE,
        "index_dtype": _INDEX_DTYPE,
        "indptr": np.ascontiguousarray(csr.indptr, dtype=_INDEX_DTYPE).tobytes(),
        "indices": np.ascontiguousarray(csr.indices, dtype=_INDEX_DTYPE).tobytes(),
        "data": np.ascontiguousarray(csr.data, dtype=_DATA_DTYPE).tobytes(),
    }
    cols["sha256"] = matrix_sha256(
        *(cols[k] for k in ("n_rows", "n_cols", "dtype", "index_dtype", "indptr", "indices", "data"))
    )
    return cols


def _decode_matrix(row: sqlite3.Row) -> tuple:
    """Stored matrix row -> (csr_matrix, computed sha256); ValueError if malformed."""
    if row["dtype"] != _DATA_DTYPE or row["index_dtype"] != _INDEX_DTYPE:
        raise ValueError(f"unsupported dtypes {row['dtype']!r} / {row['index_dtype']!r}")
    digest = matrix_sha256(
        row["n_rows"], row["n_cols"], row["dtype"], row["index_dtype"], row["indptr"], row["indices"], row["data"]
    )
    indptr = _array(row["indptr"], _INDEX_DTYPE, (row["n_rows"] + 1,))
    indices = _array(row["indices"], _INDEX_DTYPE, (row["nnz"],))
    data = _array(row["data"], _DATA_DTYPE, (row["nnz"],))
    mat = sp.csr_matrix((data, indices, indptr), shape=(row["n_rows"], row["n_cols"]))
    mat.check_format(full_check=True)
    return mat, digest


def _array(blob: bytes, dtype: str, shape: tuple) -> np.ndarray:
    """A writable copy of a stored BLOB, reshaped; ValueError on a size mismatch."""
    dt = np.dtype(dtype)
    if blob is None or len(blob) != dt.itemsize * int(np.prod(shape)):
        size = None if blob is None else len(blob)
        raise ValueError(f"BLOB of {size} bytes does not hold {dtype} of shape {shape}")
    return np.frombuffer(blob, dtype=dt).reshape(shape).astype(dt.newbyteorder("="), copy=True)


def _mass_kg(model: SubstructureModel) -> float:
    """Total mass, kg: the kinetic-energy mass of a unit translation along z (rᵀ M r, consistent M)."""
    r = np.zeros(model.n_dof)
    r[model.z_component :: DOF_PER_NODE] = 1.0
    return float(r @ (model.mass["consistent"] @ r))


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _file_sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# --------------------------------------------------------------------------
# Size and writability checks (before any work starts)

#: Dense DOF x DOF float64 matrices built per substructure type while it is parsed and stored
#: (mass consistent and lumped, stiffness, damping and their encoded copies).
DENSE_MATRICES_PER_TYPE = 6
#: Bytes per entry of an assembly sequence while it is expanded and stored (name, row, index).
BYTES_PER_SEQUENCE_ENTRY = 200


def _type_dof(entry) -> tuple[int, str, object] | None:
    """(DOF, field path, value) a raw type entry would have, from its size field; None if not yet checkable."""
    if not isinstance(entry, dict) or not isinstance(entry.get("geometry"), dict):
        return None
    form = seed_form(entry.get("kind"))
    return None if form is None else form.estimate_dof(entry)


def estimate_seed_memory(data) -> list:
    """(bytes, field path, value, what) of each type and sequence of a raw seed document, largest first."""
    items = []
    types = data.get("substructure_types") if isinstance(data, dict) else None
    for name, entry in (types or {}).items() if isinstance(types, dict) else ():
        dof = _type_dof(entry)
        if dof is not None:
            n, field_name, value = dof
            need = DENSE_MATRICES_PER_TYPE * 8 * n * n
            what = f"{n:,} DOF: {DENSE_MATRICES_PER_TYPE} dense {n:,} x {n:,} float64 matrices"
            items.append((need, f"substructure_types.{name}.{field_name}", value, what))
    sequences = data.get("assembly_sequences") if isinstance(data, dict) else None
    for name, entry in (sequences or {}).items() if isinstance(sequences, dict) else ():
        repeat = entry.get("repeat") if isinstance(entry, dict) else None
        count = repeat.get("count") if isinstance(repeat, dict) else None
        if isinstance(count, int) and not isinstance(count, bool) and count > 0:
            items.append(
                (
                    count * BYTES_PER_SEQUENCE_ENTRY,
                    f"assembly_sequences.{name}.repeat.count",
                    count,
                    f"{count:,} entries",
                )
            )
    return sorted(items, key=lambda item: -item[0])


def check_seed_size(data, source: str, available: int | None = None) -> int:
    """Refuse (InputError) a seed/import document whose models would not fit in memory; returns the estimate.

    Estimated from the raw document before anything is built: each type's DOF come from its seed
    form (:attr:`SeedForm.estimate_dof <lss_core.elements.base.SeedForm.estimate_dof>`; a
    ``bay_truss`` with B bays has 4(B+1) nodes and 12(B+1) DOF, a ``truss`` 3 DOF per node), and
    each type's :data:`DENSE_MATRICES_PER_TYPE` dense matrices take 8 DOF² bytes each.
    """
    items = estimate_seed_memory(data)
    total = sum(item[0] for item in items)
    available = available_memory() if available is None else available
    if items and available is not None and total > available:
        need, field_path, value, what = items[0]
        raise InputError(
            source,
            field_path,
            value,
            f"the import would need about {format_bytes(total)} of memory ({what}, {format_bytes(need)}) "
            f"but {format_bytes(available)} is available",
        )
    return total


def _check_writable(path: Path) -> None:
    """Refuse (DatabaseError) a database file, or its directory (journal), that cannot be written."""
    for where, what in ((path, "the database file"), (path.parent, "its directory (for the journal)")):
        if not os.access(where, os.W_OK):
            reason = "is on a read-only file system" if _read_only_fs(where) else "is not writable"
            raise DatabaseError(path, "(file)", str(path), f"{what} {reason}; nothing was imported")


def _read_only_fs(path: Path) -> bool:
    try:
        return bool(os.statvfs(path).f_flag & os.ST_RDONLY)
    except OSError:
        return False


# --------------------------------------------------------------------------
# Creation


def create_database(path=None, seed=None, force: bool = False) -> Path:
    """Create the database at ``path`` from the seed file ``seed``.

    Validates the seed first, builds the database in a temporary file in the
    same directory and renames it into place, so ``path`` is either absent,
    the old database or the complete new one. Without ``force`` an existing
    database is an error; with it, it is atomically replaced.
    """
    path = Path(path) if path is not None else default_database_path()
    seed = Path(seed) if seed is not None else default_seed_path()
    if path.exists() and not force:
        raise DatabaseError(path, "(file)", str(path), "the database already exists; use --force to re-create it")
    if not _build_database_file(path, seed, replace=force):
        raise DatabaseError(path, "(file)", str(path), "the database was created by another process meanwhile")
    return path


def _build_database_file(path: Path, seed: Path, replace: bool) -> bool:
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
    con = _connect(tmp, "rw")
    try:
        con.execute("PRAGMA journal_mode = MEMORY")
        with _transaction(con):
            for statement in _SCHEMA_SQL.split(";"):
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
            _write_content(con, parsed, str(seed), ImportReport(str(seed)))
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


def open_database(path=None, create: bool = True, readonly: bool = True, seed=None) -> SubstructureDatabase:
    """Open the substructure database, creating it from the seed if it is missing.

    Parameters
    ----------
    path : path-like, optional
        Database file; default :func:`default_database_path`.
    create : bool
        Create a missing database from ``seed`` (default :func:`default_seed_path`).
    readonly : bool
        Read-only connection (SQLite ``mode=ro``); writes raise.
    """
    path = Path(path) if path is not None else default_database_path()
    if not path.exists():
        if not create:
            raise DatabaseError(path, "(file)", str(path), "no database here; create it with `lss db init`")
        _build_database_file(path, Path(seed) if seed is not None else default_seed_path(), replace=False)
    return SubstructureDatabase(path, readonly=readonly)


# --------------------------------------------------------------------------
# Connections and transactions


def _connect(path: Path, mode: str) -> sqlite3.Connection:
    """Autocommit connection (transactions are explicit) with mode ``ro`` or ``rw``."""
    uri = f"{Path(path).resolve().as_uri()}?mode={mode}"
    con = sqlite3.connect(uri, uri=True, isolation_level=None, timeout=30.0)
    con.row_factory = sqlite3.Row
    con.execute("PRAGMA foreign_keys = ON")
    return con


@contextmanager
def _transaction(con: sqlite3.Connection):
    """``BEGIN IMMEDIATE`` ... ``COMMIT``; ``ROLLBACK`` on any exception."""
    con.execute("BEGIN IMMEDIATE")
    try:
        yield con
        con.execute("COMMIT")
    except BaseException:
        if con.in_transaction:
            con.execute("ROLLBACK")
        raise


def _write_content(con: sqlite3.Connection, parsed: SeedFile, source: str, report: ImportReport) -> ImportReport:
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
        "node_xyz": np.ascontiguousarray(model.node_xyz, dtype=_DATA_DTYPE).tobytes(),
        "rods": np.ascontiguousarray(model.rods, dtype=_INDEX_DTYPE).tobytes(),
        "n_elements": int(model.elements.shape[0]),
        "elements": np.ascontiguousarray(model.elements, dtype=_INDEX_DTYPE).tobytes(),
        "frames_json": json.dumps({k: [int(n) for n in v] for k, v in model.frames.items()}),
        "length": float(model.length),
        "mass_kg": _mass_kg(model),
        "content_hash": model.content_hash,
        "source": source,
        "created": created,
    }
    columns = _type_columns(con)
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
    for matrix_name, mat in _model_matrices(model).items():
        cols = {"type_name": definition.name, "matrix": matrix_name, **encode_matrix(mat)}
        con.execute(
            f"INSERT INTO type_matrices ({', '.join(_MATRIX_COLUMNS)}) VALUES ({', '.join('?' * len(cols))})",
            tuple(cols[c] for c in _MATRIX_COLUMNS),
        )
    (report.types_replaced if old is not None else report.types_added).append(definition.name)


def _type_columns(con) -> tuple:
    """The columns of ``substructure_types`` this database has (version 1: no plate elements)."""
    have = {r[1] for r in con.execute("PRAGMA table_info(substructure_types)")}
    return tuple(c for c in _TYPE_COLUMNS if c in have)


def _write_sequence(con, seq, source: str, created: str, report: ImportReport) -> None:
    old = con.execute("SELECT description FROM assembly_sequences WHERE name = ?", (seq.name,)).fetchone()
    if old is not None:
        old_types = _sequence_types(con, seq.name)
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


def _sequence_types(con, name: str) -> list:
    rows = con.execute(
        "SELECT type_name FROM sequence_entries WHERE sequence_name = ? ORDER BY position", (name,)
    ).fetchall()
    return [r[0] for r in rows]


def _model_matrices(model: SubstructureModel) -> dict:
    return {
        "mass_consistent": model.mass["consistent"],
        "mass_lumped": model.mass["lumped"],
        "stiffness": model.stiffness,
        "damping": model.damping,
    }


# --------------------------------------------------------------------------
# The database


class SubstructureDatabase:
    """An open substructure database (use :func:`open_database` to get one).

    Parameters
    ----------
    path : path-like
        An existing database file.
    readonly : bool
        Open with SQLite ``mode=ro``: any write raises ``sqlite3.OperationalError``
        and :meth:`import_yaml` raises :class:`DatabaseError`.
    """

    def __init__(self, path, readonly: bool = True):
        self.path = Path(path)
        self.readonly = bool(readonly)
        self._models: dict[str, SubstructureModel] = {}  # type name -> the model loaded (see load_model)
        if not self.path.is_file():
            raise DatabaseError(self.path, "(file)", str(self.path), "no database file here")
        self.connection = _connect(self.path, "ro" if self.readonly else "rw")
        try:
            self.schema_version = self._check_schema()
        except BaseException:
            self.connection.close()
            raise

    # -- housekeeping ------------------------------------------------------

    def close(self) -> None:
        self.connection.close()

    def __enter__(self) -> SubstructureDatabase:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _error(self, field_path: str, value, reason: str, cls=InputError):
        return cls(str(self.path), field_path, value, reason)

    def _check_schema(self) -> int:
        try:
            app_id = self.connection.execute("PRAGMA application_id").fetchone()[0]
            version = self.connection.execute("PRAGMA user_version").fetchone()[0]
        except sqlite3.DatabaseError as exc:
            raise self._error("(file)", str(self.path), f"not an SQLite database: {exc}", DatabaseError) from exc
        if app_id != APPLICATION_ID:
            raise self._error(
                "application_id",
                hex(app_id),
                f"not an lss substructure database (expected {hex(APPLICATION_ID)})",
                DatabaseError,
            )
        if version > DATABASE_SCHEMA_VERSION:
            raise self._error(
                "schema_version",
                version,
                f"written by a newer sim_node; this one reads schema version {DATABASE_SCHEMA_VERSION}: "
                "upgrade sim_node or re-create the database with `lss db init --force`",
                DatabaseError,
            )
        if version not in READABLE_SCHEMA_VERSIONS:
            raise self._error(
                "schema_version",
                version,
                f"unknown schema version (this sim_node reads {DATABASE_SCHEMA_VERSION}): "
                "re-create the database with `lss db init --force`",
                DatabaseError,
            )
        return version

    def meta(self) -> dict:
        """The ``meta`` table as a dict of strings."""
        return {r["key"]: r["value"] for r in self.connection.execute("SELECT key, value FROM meta")}

    # -- types ---------------------------------------------------------------

    def type_names(self) -> list:
        return [r[0] for r in self.connection.execute("SELECT name FROM substructure_types ORDER BY name")]

    def list_types(self) -> list:
        """Summaries of all types, by name: :class:`TypeSummary` (mass kg, length m)."""
        rows = self.connection.execute(
            "SELECT name, kind, n_nodes, n_rods, mass_kg, length, content_hash, description "
            "FROM substructure_types ORDER BY name"
        )
        return [
            TypeSummary(
                r["name"],
                r["kind"],
                r["n_nodes"],
                DOF_PER_NODE * r["n_nodes"],
                r["n_rods"],
                r["mass_kg"],
                r["length"],
                r["content_hash"],
                r["description"],
            )
            for r in rows
        ]

    def _type_row(self, name: str) -> sqlite3.Row:
        row = self.connection.execute("SELECT * FROM substructure_types WHERE name = ?", (name,)).fetchone()
        if row is None:
            known = ", ".join(self.type_names()) or "(none)"
            raise self._error("substructure_types", name, f"unknown substructure type; known types: {known}")
        return row

    def load_model(self, name: str) -> SubstructureModel:
        """The stored model of type ``name``, from the stored arrays (not recomputed).

        Every matrix is checked against its sha256 and the whole model against
        its content hash; a mismatch raises :class:`DatabaseIntegrityError`.
        Loading a type again returns the same (read-only) object while its
        stored content hash is unchanged: substructures of one type share one
        model, so the integrator builds its operators once per type and steps
        them as one group (a model per load would make a group per substructure).
        """
        row = self._type_row(name)
        cached = self._models.get(name)
        if cached is not None and cached.content_hash == row["content_hash"]:
            return cached
        model = self._model_from_row(row)
        self._models[name] = model
        return model

    def _model_from_row(self, row: sqlite3.Row) -> SubstructureModel:
        name = row["name"]
        where = f"substructure_types.{name}"
        try:
            xyz = _array(row["node_xyz"], _DATA_DTYPE, (row["n_nodes"], 3))
            rods = _array(row["rods"], _INDEX_DTYPE, (row["n_rods"], 2))
            n_el = row["n_elements"] if "n_elements" in row.keys() else 0  # noqa: SIM118 - a Row iterates values
            elements = _array(row["elements"], _INDEX_DTYPE, (n_el, 4)) if n_el else np.zeros((0, 4), np.int64)
            frames = {k: tuple(int(n) for n in v) for k, v in json.loads(row["frames_json"]).items()}
            parameters = json.loads(row["parameters_json"])
        except (ValueError, TypeError) as exc:
            raise self._error(where, name, f"malformed stored geometry: {exc}", DatabaseIntegrityError) from exc
        try:
            kind = kind_of(row["kind"])
        except KeyError:
            raise self._error(
                f"{where}.kind", row["kind"], "no element kind of this name is registered", DatabaseIntegrityError
            ) from None
        mats = self._load_matrices(name)
        for arr in (xyz, rods, elements):
            arr.setflags(write=False)
        mass = {"consistent": mats["mass_consistent"], "lumped": mats["mass_lumped"]}
        digest = model_hash(xyz, rods, frames, row["length"], mass, mats["stiffness"], mats["damping"], elements)
        if digest != row["content_hash"]:
            raise self._error(
                f"{where}.content_hash",
                digest,
                f"the stored arrays do not match the stored content hash {row['content_hash']}: the database "
                "is corrupted; run `lss db check`, re-import the type or re-create the database",
                DatabaseIntegrityError,
            )
        return SubstructureModel(
            type_name=name,
            node_xyz=xyz,
            rods=rods,
            frames=frames,
            length=float(row["length"]),
            mass=mass,
            stiffness=mats["stiffness"],
            damping=mats["damping"],
            parameters=parameters,
            content_hash=digest,
            kind=kind.name,
            elements=elements,
        )

    def _load_matrices(self, name: str) -> dict:
        """All four stored matrices of a type, each verified against its sha256."""
        rows = {
            r["matrix"]: r for r in self.connection.execute("SELECT * FROM type_matrices WHERE type_name = ?", (name,))
        }
        out = {}
        for matrix in MATRIX_NAMES:
            where = f"substructure_types.{name}.matrices.{matrix}"
            if matrix not in rows:
                raise self._error(where, None, "matrix missing from the database", DatabaseIntegrityError)
            try:
                mat, digest = _decode_matrix(rows[matrix])
            except (ValueError, TypeError) as exc:
                raise self._error(where, name, f"malformed stored matrix: {exc}", DatabaseIntegrityError) from exc
            if digest != rows[matrix]["sha256"]:
                raise self._error(
                    where,
                    digest,
                    f"the stored data does not match its sha256 {rows[matrix]['sha256']}: the database is "
                    "corrupted; run `lss db check`, re-import the type or re-create the database",
                    DatabaseIntegrityError,
                )
            out[matrix] = mat
        return out

    def interfaces(self) -> dict:
        """Root/tip frame geometry and length of every stored type (name -> Interface)."""
        rows = self.connection.execute(
            "SELECT name, kind, n_nodes, node_xyz, frames_json, length FROM substructure_types"
        )
        out = {}
        for r in rows:
            try:
                xyz = _array(r["node_xyz"], _DATA_DTYPE, (r["n_nodes"], 3))
                out[r["name"]] = Interface.of(xyz, json.loads(r["frames_json"]), r["length"], r["kind"])
            except (ValueError, TypeError, KeyError, IndexError) as exc:
                raise self._error(
                    f"substructure_types.{r['name']}",
                    r["name"],
                    f"malformed stored geometry or frames: {exc}",
                    DatabaseIntegrityError,
                ) from exc
        return out

    def show(self, name: str) -> dict:
        """Everything about type ``name`` for display (JSON-serialisable).

        Keys: name, kind, description, source, created, parameters (SI),
        geometry, frames ({name: {"spec", "nodes"}}), n_nodes, n_dof, n_rods,
        length_m, mass_kg, rigid_body_modes (of the stored stiffness),
        content_hash, matrices ({name: {shape, nnz, sha256}}), sequences
        ([{name, count}] of the sequences that use the type).
        """
        row = self._type_row(name)
        model = self._model_from_row(row)
        spec = json.loads(row["spec_json"])
        matrices = {
            r["matrix"]: {"shape": [r["n_rows"], r["n_cols"]], "nnz": r["nnz"], "sha256": r["sha256"]}
            for r in self.connection.execute(
                "SELECT matrix, n_rows, n_cols, nnz, sha256 FROM type_matrices WHERE type_name = ? ORDER BY matrix",
                (name,),
            )
        }
        sequences = [
            {"name": r[0], "count": r[1]}
            for r in self.connection.execute(
                "SELECT sequence_name, COUNT(*) FROM sequence_entries WHERE type_name = ? "
                "GROUP BY sequence_name ORDER BY sequence_name",
                (name,),
            )
        ]
        return {
            "name": name,
            "kind": row["kind"],
            "description": row["description"],
            "source": row["source"],
            "created": row["created"],
            "parameters": dict(model.parameters),
            "geometry": spec["geometry"],
            "frames": {k: {"spec": spec["frames"][k], "nodes": list(v)} for k, v in model.frames.items()},
            "n_nodes": model.n_nodes,
            "n_dof": model.n_dof,
            "n_rods": int(model.rods.shape[0]),
            "n_elements": int(model.elements.shape[0]),
            "length_m": model.length,
            "mass_kg": _mass_kg(model),
            "rigid_body_modes": rigid_body_mode_count(model.stiffness),
            "content_hash": model.content_hash,
            "matrices": matrices,
            "sequences": sequences,
        }

    # -- sequences -------------------------------------------------------------

    def list_sequences(self) -> list:
        """All assembly sequences, by name: :class:`SequenceSummary`."""
        rows = self.connection.execute("SELECT name, description FROM assembly_sequences ORDER BY name").fetchall()
        return [
            SequenceSummary(r["name"], r["description"], tuple(_sequence_types(self.connection, r["name"])))
            for r in rows
        ]

    def sequence(self, name: str) -> list:
        """Type names of sequence ``name`` in assembly order."""
        exists = self.connection.execute("SELECT 1 FROM assembly_sequences WHERE name = ?", (name,)).fetchone()
        if exists is None:
            known = ", ".join(s.name for s in self.list_sequences()) or "(none)"
            raise self._error("assembly_sequences", name, f"unknown assembly sequence; known sequences: {known}")
        return _sequence_types(self.connection, name)

    # -- writing ---------------------------------------------------------------

    def import_yaml(self, path) -> ImportReport:
        """Add or replace the types and sequences of a seed-format YAML file.

        One transaction: the file is validated completely (against the
        database's types, under the write lock) before anything is written,
        and any error rolls back, leaving the database exactly as it was.
        """
        if self.readonly:
            raise self._error(
                "(file)", str(self.path), "opened read-only; open with readonly=False to import", DatabaseError
            )
        _check_writable(self.path)
        data = read_yaml(path)
        check_seed_size(data, str(path))
        try:
            with _transaction(self.connection) as con:
                known = self.interfaces()
                parsed = parse_seed(data, str(path), known)
                self._check_stored_sequences(parsed, known)
                return _write_content(con, parsed, str(path), ImportReport(str(path)))
        except sqlite3.OperationalError as exc:
            if "readonly" not in str(exc) and "read-only" not in str(exc):
                raise
            raise self._error(
                "(file)", str(self.path), f"cannot be written ({exc}); nothing was imported", DatabaseError
            ) from None

    def _check_stored_sequences(self, parsed: SeedFile, known: dict) -> None:
        """Stored sequences the file does not replace must still fit its new types."""
        final = dict(known)
        final.update({n: Interface.of_model(t.model) for n, t in parsed.types.items()})
        for seq in self.list_sequences():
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
                    f"{reason}; this breaks sequence {seq.name!r} stored in {self.path}",
                )

    # -- checking --------------------------------------------------------------

    def check(self) -> CheckReport:
        """Verify the whole database; problems are listed, not raised.

        Runs ``PRAGMA integrity_check`` and ``foreign_key_check``; for every
        type recomputes each matrix's sha256 and the content hash from the
        stored arrays, and rebuilds the type from its stored spec to compare
        geometry exactly and matrices to round-off (:data:`REBUILD_RTOL`);
        for every sequence checks its types exist and their frames meet.
        """
        report = CheckReport(str(self.path))
        try:
            self._check_all(report)
        except sqlite3.DatabaseError as exc:
            report.problems.append(f"sqlite: {exc}")
        return report

    def _check_all(self, report: CheckReport) -> None:
        con = self.connection
        for (result,) in con.execute("PRAGMA integrity_check"):
            if result != "ok":
                report.problems.append(f"integrity_check: {result}")
        for r in con.execute("PRAGMA foreign_key_check"):
            report.problems.append(f"foreign_key_check: row {r[1]} of table {r[0]} refers to a missing {r[2]}")
        if self.meta().get("schema_version") != str(self.schema_version):
            report.problems.append(
                f"meta.schema_version {self.meta().get('schema_version')!r} "
                f"!= PRAGMA user_version {self.schema_version}"
            )
        for row in con.execute("SELECT * FROM substructure_types ORDER BY name").fetchall():
            report.types_checked += 1
            report.problems.extend(self._check_type(row))
        for seq in self.list_sequences():
            report.sequences_checked += 1
            report.problems.extend(self._check_sequence(seq))

    def _check_type(self, row: sqlite3.Row) -> list:
        name = row["name"]
        try:
            model = self._model_from_row(row)
        except InputError as exc:
            return [f"type {name}: {exc.field}: {exc.reason}"]
        problems = []
        if abs(row["mass_kg"] - _mass_kg(model)) > 1e-12 * max(1.0, abs(row["mass_kg"])):
            problems.append(f"type {name}: mass_kg {row['mass_kg']} does not match the stored mass matrix")
        try:
            rebuilt = parse_type(
                name, json.loads(row["spec_json"]), str(self.path), prefix=f"substructure_types.{name}.spec_json"
            ).model
        except (InputError, ValueError) as exc:
            return [*problems, f"type {name}: stored spec does not rebuild: {exc}"]
        problems.extend(f"type {name}: {p}" for p in _compare_models(model, rebuilt))
        return problems

    def _check_sequence(self, seq: SequenceSummary) -> list:
        if not seq.types:
            return [f"sequence {seq.name}: has no types"]
        missing = sorted(set(seq.types) - set(self.type_names()))
        if missing:
            return [f"sequence {seq.name}: unknown types {missing}"]
        positions = [
            r[0]
            for r in self.connection.execute(
                "SELECT position FROM sequence_entries WHERE sequence_name = ? ORDER BY position", (seq.name,)
            )
        ]
        if positions != list(range(len(positions))):
            return [f"sequence {seq.name}: positions {positions} are not 0..{len(positions) - 1}"]
        try:
            bad = interface_mismatch(seq.types, self.interfaces())
        except InputError as exc:
            return [f"sequence {seq.name}: cannot check its joints: {exc.reason}"]
        return [] if bad is None else [f"sequence {seq.name}: position {bad[0]}: {bad[1]}"]


def _compare_models(stored: SubstructureModel, rebuilt: SubstructureModel) -> list:
    """Differences between a stored model and the one rebuilt from its spec."""
    problems = []
    if not np.array_equal(stored.node_xyz, rebuilt.node_xyz):
        problems.append("node coordinates differ from the stored spec")
    if not np.array_equal(stored.rods, rebuilt.rods):
        problems.append("rods differ from the stored spec")
    if not np.array_equal(stored.elements, rebuilt.elements) or stored.kind != rebuilt.kind:
        problems.append("plate elements differ from the stored spec")
    if dict(stored.frames) != dict(rebuilt.frames):
        problems.append("frames differ from the stored spec")
    if stored.length != rebuilt.length:
        problems.append(f"length {stored.length} differs from the stored spec's {rebuilt.length}")
    if dict(stored.parameters) != dict(rebuilt.parameters):
        problems.append("parameters differ from the stored spec")
    for matrix, mat in _model_matrices(stored).items():
        ref = _model_matrices(rebuilt)[matrix]
        if mat.shape != ref.shape:
            problems.append(f"{matrix}: shape {mat.shape} differs from the rebuilt {ref.shape}")
            continue
        scale = max(abs(ref).max(), 1e-300)
        diff = abs(mat - ref).max()
        if diff > REBUILD_RTOL * scale:
            problems.append(
                f"{matrix}: differs from the matrix rebuilt from the stored spec "
                f"(max |difference| {diff:.3e}, relative {diff / scale:.3e})"
            )
    return problems
