"""Checking the database: ``lss db check`` (:func:`check_database`).

SQLite's own integrity and foreign-key checks; for every type the stored
matrices' SHA-256 and content hash, and a rebuild from the stored spec
compared with the stored model (geometry exactly, matrices to
:data:`REBUILD_RTOL`); for every sequence that its types exist and meet.
"""

from __future__ import annotations

import json
import sqlite3
from dataclasses import asdict, dataclass, field

import numpy as np

from lss_core.database.encoding import mass_kg, model_matrices
from lss_core.dynamics.substructure import SubstructureModel
from lss_core.errors import InputError
from lss_core.seed import interface_mismatch, parse_type

#: Relative tolerance (of the largest entry) when check() compares the stored
#: matrices with ones rebuilt from the stored spec.
REBUILD_RTOL = 1e-12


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


def check_database(db) -> CheckReport:
    """Verify the whole database; problems are listed, not raised.

    Runs ``PRAGMA integrity_check`` and ``foreign_key_check``; for every
    type recomputes each matrix's sha256 and the content hash from the
    stored arrays, and rebuilds the type from its stored spec to compare
    geometry exactly and matrices to round-off (:data:`REBUILD_RTOL`);
    for every sequence checks its types exist and their frames meet.
    """
    report = CheckReport(str(db.path))
    try:
        _check_all(db, report)
    except sqlite3.DatabaseError as exc:
        report.problems.append(f"sqlite: {exc}")
    return report


def _check_all(db, report: CheckReport) -> None:
    con = db.connection
    for (result,) in con.execute("PRAGMA integrity_check"):
        if result != "ok":
            report.problems.append(f"integrity_check: {result}")
    for r in con.execute("PRAGMA foreign_key_check"):
        report.problems.append(f"foreign_key_check: row {r[1]} of table {r[0]} refers to a missing {r[2]}")
    if db.meta().get("schema_version") != str(db.schema_version):
        report.problems.append(
            f"meta.schema_version {db.meta().get('schema_version')!r} != PRAGMA user_version {db.schema_version}"
        )
    for row in con.execute("SELECT * FROM substructure_types ORDER BY name").fetchall():
        report.types_checked += 1
        report.problems.extend(_check_type(db, row))
    for seq in db.list_sequences():
        report.sequences_checked += 1
        report.problems.extend(_check_sequence(db, seq))


def _check_type(db, row: sqlite3.Row) -> list:
    name = row["name"]
    try:
        model = db.model_from_row(row)
    except InputError as exc:
        return [f"type {name}: {exc.field}: {exc.reason}"]
    problems = []
    if abs(row["mass_kg"] - mass_kg(model)) > 1e-12 * max(1.0, abs(row["mass_kg"])):
        problems.append(f"type {name}: mass_kg {row['mass_kg']} does not match the stored mass matrix")
    try:
        rebuilt = parse_type(
            name, json.loads(row["spec_json"]), str(db.path), prefix=f"substructure_types.{name}.spec_json"
        ).model
    except (InputError, ValueError) as exc:
        return [*problems, f"type {name}: stored spec does not rebuild: {exc}"]
    problems.extend(f"type {name}: {p}" for p in compare_models(model, rebuilt))
    return problems


def _check_sequence(db, seq) -> list:
    if not seq.types:
        return [f"sequence {seq.name}: has no types"]
    missing = sorted(set(seq.types) - set(db.type_names()))
    if missing:
        return [f"sequence {seq.name}: unknown types {missing}"]
    positions = [
        r[0]
        for r in db.connection.execute(
            "SELECT position FROM sequence_entries WHERE sequence_name = ? ORDER BY position", (seq.name,)
        )
    ]
    if positions != list(range(len(positions))):
        return [f"sequence {seq.name}: positions {positions} are not 0..{len(positions) - 1}"]
    try:
        bad = interface_mismatch(seq.types, db.interfaces())
    except InputError as exc:
        return [f"sequence {seq.name}: cannot check its joints: {exc.reason}"]
    return [] if bad is None else [f"sequence {seq.name}: position {bad[0]}: {bad[1]}"]


def compare_models(stored: SubstructureModel, rebuilt: SubstructureModel) -> list:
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
    for matrix, mat in model_matrices(stored).items():
        ref = model_matrices(rebuilt)[matrix]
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
