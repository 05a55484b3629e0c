"""Reading the database: an open :class:`SubstructureDatabase` and its queries.

:func:`open_database` opens one (creating a missing database from the seed).
A type's model comes from the stored arrays, never recomputed, each matrix
verified against its SHA-256 and the whole model against its content hash.
"""

from __future__ import annotations

import json
import sqlite3
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from lss_core.database import integrity, writing
from lss_core.database.encoding import DATA_DTYPE, INDEX_DTYPE, blob_array, decode_matrix, mass_kg
from lss_core.database.paths import default_database_path, default_seed_path
from lss_core.database.schema import (
    APPLICATION_ID,
    DATABASE_SCHEMA_VERSION,
    MATRIX_NAMES,
    READABLE_SCHEMA_VERSIONS,
    DatabaseError,
    DatabaseIntegrityError,
    connect,
    sequence_types,
)
from lss_core.database.writing import ImportReport, build_database_file
from lss_core.dynamics.substructure import DOF_PER_NODE, SubstructureModel, model_hash
from lss_core.dynamics.truss import rigid_body_mode_count
from lss_core.elements.base import Interface
from lss_core.elements.registry import kind_of
from lss_core.errors import InputError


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
        build_database_file(path, Path(seed) if seed is not None else default_seed_path(), replace=False)
    return SubstructureDatabase(path, readonly=readonly)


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
        self.connection = connect(self.path, "ro" if self.readonly else "rw")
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
        model = self.model_from_row(row)
        self._models[name] = model
        return model

    def model_from_row(self, row: sqlite3.Row) -> SubstructureModel:
        """The model of a ``substructure_types`` row, verified; DatabaseIntegrityError on any mismatch."""
        name = row["name"]
        where = f"substructure_types.{name}"
        try:
            xyz = blob_array(row["node_xyz"], DATA_DTYPE, (row["n_nodes"], 3))
            rods = blob_array(row["rods"], INDEX_DTYPE, (row["n_rods"], 2))
            n_el = row["n_elements"] if "n_elements" in row.keys() else 0  # noqa: SIM118 - a Row iterates values
            elements = blob_array(row["elements"], INDEX_DTYPE, (n_el, 4)) if n_el else np.zeros((0, 4), np.int64)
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
                mat, digest = decode_matrix(rows[matrix])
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
                xyz = blob_array(r["node_xyz"], DATA_DTYPE, (r["n_nodes"], 3))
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
        model = self.model_from_row(row)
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
            "mass_kg": mass_kg(model),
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
            SequenceSummary(r["name"], r["description"], tuple(sequence_types(self.connection, r["name"])))
            for r in rows
        ]

    def sequence(self, name: str) -> list:
        """Type names of sequence ``name`` in assembly order."""
        exists = self.connection.execute("SELECT 1 FROM assembly_sequences WHERE name = ?", (name,)).fetchone()
        if exists is None:
            known = ", ".join(s.name for s in self.list_sequences()) or "(none)"
            raise self._error("assembly_sequences", name, f"unknown assembly sequence; known sequences: {known}")
        return sequence_types(self.connection, name)

    # -- writing and checking ------------------------------------------------------

    def import_yaml(self, path) -> ImportReport:
        """Add or replace the types and sequences of a seed-format YAML file (:func:`~lss_core.database.writing.import_file`)."""
        return writing.import_file(self, path)

    def check(self) -> integrity.CheckReport:
        """Verify the whole database; problems are listed, not raised (:func:`~lss_core.database.integrity.check_database`)."""
        return integrity.check_database(self)
