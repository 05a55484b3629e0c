"""The substructure database (lss_core.database) and ``lss db``."""

from __future__ import annotations

import hashlib
import json
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from lss_core import database, seed
from lss_core.database import (
    DatabaseError,
    DatabaseIntegrityError,
    create_database,
    default_database_path,
    default_seed_path,
    open_database,
    writing,
)
from lss_core.dynamics import truss
from lss_core.errors import InputError

REPO = Path(__file__).resolve().parents[2]
SEED = REPO / "msgs_config" / "config" / "substructures.yaml"
PAPER_MASS_KG = 81.5419
#: The seed's types and sequences (docs/model.md sections 2 and 8).
SEED_TYPES = ["panel_2x1", "plate_leissa_1x1", "truss_bay13"]
SEED_SEQUENCES = ["assembly10", "c10", "c5", "leissa_cfff", "solar_wing6", "spine1000", "sps_segment", "v18", "v6"]


@pytest.fixture(autouse=True)
def _private_database(tmp_path, monkeypatch):
    """Never touch the user's database or an ambient seed override."""
    monkeypatch.setenv("LSS_DATABASE", str(tmp_path / "data" / "substructures.sqlite"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    monkeypatch.delenv("LSS_SEED", raising=False)


@pytest.fixture
def db_path():
    """A freshly created database (default path = $LSS_DATABASE)."""
    open_database().close()
    return default_database_path()


@pytest.fixture
def reference():
    return truss.build_truss_model("truss_bay13", truss.truss_bay13_spec())


def sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def assert_close(a, b, rtol=1e-12):
    assert a.shape == b.shape
    assert abs(a - b).max() <= rtol * abs(b).max()


def raw(path) -> sqlite3.Connection:
    """A plain read-write connection, for corrupting a database on purpose."""
    return sqlite3.connect(path, isolation_level=None)


def write_yaml(path, doc) -> Path:
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def seed_type(**material):
    """The seed's truss_bay13 definition with material fields overridden."""
    doc = seed.parse_yaml_text(SEED.read_text(), str(SEED))
    entry = doc["substructure_types"]["truss_bay13"]
    entry["material"].update(material)
    return entry


def bay_type(bays, width=1.5):
    entry = seed_type()
    entry["geometry"] = {"bays": bays, "bay_length": 1.5, "width": width}
    entry["frames"] = {"root": 0, "tip": bays, "sensor": 1, "actuator": 1}
    return entry


# --------------------------------------------------------------------------
# Paths


def test_default_database_path_honours_env(tmp_path, monkeypatch):
    assert default_database_path() == tmp_path / "data" / "substructures.sqlite"
    monkeypatch.delenv("LSS_DATABASE")
    assert default_database_path() == tmp_path / "xdg" / "lss" / "substructures.sqlite"
    monkeypatch.delenv("XDG_DATA_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert default_database_path() == tmp_path / "home" / ".local" / "share" / "lss" / "substructures.sqlite"


def test_default_seed_path(tmp_path, monkeypatch):
    assert default_seed_path() == SEED
    monkeypatch.setenv("LSS_SEED", str(tmp_path / "my.yaml"))
    assert default_seed_path() == tmp_path / "my.yaml"


# --------------------------------------------------------------------------
# Creation from the seed


def test_created_from_seed_matches_fresh_build(db_path, reference):
    with open_database() as db:
        model = db.load_model("truss_bay13")
        summary = {t.name: t for t in db.list_types()}["truss_bay13"]
    assert db_path.is_file()
    assert model.n_dof == 168 and model.n_nodes == 56 and model.rods.shape == (174, 2)
    for kind in ("consistent", "lumped"):
        assert_close(model.mass[kind], reference.mass[kind])
    assert_close(model.stiffness, reference.stiffness)
    assert_close(model.damping, reference.damping)
    np.testing.assert_array_equal(model.node_xyz, reference.node_xyz)
    np.testing.assert_array_equal(model.rods, reference.rods)
    assert dict(model.frames) == dict(reference.frames)
    assert model.frames["tip"] == (52, 53, 54, 55) and model.frames["sensor"] == (28, 29, 30, 31)
    assert model.length == 19.5
    assert model.parameters == reference.parameters
    assert model.content_hash == reference.content_hash
    assert model.mass["consistent"].sum() / 3 == pytest.approx(PAPER_MASS_KG, abs=1e-4)
    assert truss.rigid_body_mode_count(model.stiffness) == 6
    assert summary.n_dof == 168 and summary.n_rods == 174 and summary.kind == "bay_truss"
    assert summary.mass_kg == pytest.approx(PAPER_MASS_KG, abs=1e-4)
    assert summary.content_hash == reference.content_hash


def test_seed_sequences(db_path):
    with open_database() as db:
        names = {s.name for s in db.list_sequences()}
        assert {"v6", "c5", "c10", "v18", "assembly10"} <= names
        for name, n in {"v6": 6, "c5": 5, "c10": 10, "v18": 18, "assembly10": 10}.items():
            assert db.sequence(name) == ["truss_bay13"] * n


def test_schema_version_recorded(db_path):
    con = raw(db_path)
    assert con.execute("PRAGMA user_version").fetchone()[0] == database.DATABASE_SCHEMA_VERSION
    assert con.execute("PRAGMA application_id").fetchone()[0] == database.APPLICATION_ID
    meta = dict(con.execute("SELECT key, value FROM meta"))
    assert meta["schema_version"] == str(database.DATABASE_SCHEMA_VERSION)
    assert meta["seed_sha256"] == sha256(SEED)


def test_creation_is_atomic(tmp_path, monkeypatch):
    """A crash while building leaves neither a database nor a temporary file."""
    path = tmp_path / "new" / "db.sqlite"

    def crash(*args, **kwargs):
        raise RuntimeError("simulated crash while writing")

    monkeypatch.setattr(writing, "write_content", crash)
    with pytest.raises(RuntimeError, match="simulated crash"):
        open_database(path)
    assert not path.exists()
    assert list(path.parent.iterdir()) == []


def test_forced_recreation_failure_keeps_old_database(db_path, monkeypatch):
    before = sha256(db_path)
    monkeypatch.setattr(writing, "write_content", lambda *a, **k: (_ for _ in ()).throw(RuntimeError("crash")))
    with pytest.raises(RuntimeError):
        create_database(db_path, force=True)
    assert sha256(db_path) == before
    assert sorted(p.name for p in db_path.parent.iterdir()) == [db_path.name]


def test_init_refuses_existing_without_force(db_path):
    with pytest.raises(DatabaseError, match="--force"):
        create_database(db_path)
    create_database(db_path, force=True)
    with open_database(db_path) as db:
        assert db.check().ok


def test_open_missing_without_create(tmp_path):
    with pytest.raises(DatabaseError, match="lss db init") as info:
        open_database(tmp_path / "absent.sqlite", create=False)
    assert "absent.sqlite" in str(info.value)
    assert not (tmp_path / "absent.sqlite").exists()


def test_bad_seed_creates_nothing(tmp_path, monkeypatch):
    bad = write_yaml(tmp_path / "seed.yaml", {"schema_version": 1, "substructure_types": {"t": {"kind": "beam"}}})
    monkeypatch.setenv("LSS_SEED", str(bad))
    with pytest.raises(InputError, match=r"seed\.yaml"):
        open_database()
    assert not default_database_path().exists()


# --------------------------------------------------------------------------
# Read-only readers


def test_readers_are_read_only(db_path):
    before = sha256(db_path)
    with open_database() as db:
        with pytest.raises(sqlite3.OperationalError, match="readonly"):
            db.connection.execute("DELETE FROM substructure_types")
        with pytest.raises(DatabaseError, match="read-only"):
            db.import_yaml(SEED)
        assert db.type_names() == SEED_TYPES
    assert sha256(db_path) == before


# --------------------------------------------------------------------------
# Unknown names, schema versions, foreign files


def test_unknown_type_and_sequence_list_known_names(db_path):
    with open_database() as db:
        with pytest.raises(InputError) as info:
            db.load_model("truss_bay14")
        assert info.value.source == str(db_path)
        assert "truss_bay14" in str(info.value) and "known types: panel_2x1, plate_leissa_1x1, truss_bay13" in str(
            info.value
        )
        with pytest.raises(InputError) as info:
            db.sequence("v7")
        assert str(db_path) in str(info.value) and "'v7'" in str(info.value)
        assert "v6" in info.value.reason and "c10" in info.value.reason
        with pytest.raises(InputError, match="truss_bay13"):
            db.show("nope")


def test_newer_schema_version_is_refused(db_path):
    raw(db_path).execute("PRAGMA user_version = 7")
    with pytest.raises(DatabaseError, match="newer") as info:
        open_database()
    assert info.value.field == "schema_version" and info.value.value == 7
    assert str(db_path) in str(info.value)


def test_unknown_old_schema_version_is_refused(db_path):
    raw(db_path).execute("PRAGMA user_version = 0")
    with pytest.raises(DatabaseError, match="unknown schema version"):
        open_database()


def test_not_a_database(tmp_path):
    path = tmp_path / "text.sqlite"
    path.write_text("this is not SQLite\n" * 100)
    with pytest.raises(DatabaseError, match="not an SQLite database"):
        open_database(path)
    other = tmp_path / "other.sqlite"
    raw(other).execute("CREATE TABLE t (x)")
    with pytest.raises(DatabaseError, match="not an lss substructure database"):
        open_database(other)


# --------------------------------------------------------------------------
# Corruption


def _flip_matrix_value(path, matrix="stiffness", index=5, factor=1.001):
    con = raw(path)
    blob = con.execute(
        "SELECT data FROM type_matrices WHERE type_name='truss_bay13' AND matrix=?", (matrix,)
    ).fetchone()[0]
    data = np.frombuffer(blob, dtype="<f8").copy()
    data[index] *= factor
    con.execute("UPDATE type_matrices SET data=? WHERE type_name='truss_bay13' AND matrix=?", (data.tobytes(), matrix))
    con.close()
    return data


def test_corrupted_matrix_found_by_check_and_load(db_path):
    with open_database() as db:
        assert db.check().ok
    _flip_matrix_value(db_path, "stiffness")
    with open_database() as db:
        report = db.check()
        assert not report.ok
        assert any("truss_bay13" in p and "stiffness" in p and "sha256" in p for p in report.problems)
        with pytest.raises(DatabaseIntegrityError, match="corrupted") as info:
            db.load_model("truss_bay13")
        assert info.value.field == "substructure_types.truss_bay13.matrices.stiffness"
        assert str(db_path) in str(info.value)


def test_corruption_with_matching_matrix_hash_is_caught_by_content_hash(db_path):
    """Rewriting a matrix and its own sha256 still breaks the type's content hash."""
    data = _flip_matrix_value(db_path, "mass_consistent")
    con = raw(db_path)
    row = con.execute(
        "SELECT n_rows, n_cols, dtype, index_dtype, indptr, indices FROM type_matrices "
        "WHERE type_name='truss_bay13' AND matrix='mass_consistent'"
    ).fetchone()
    digest = database.matrix_sha256(*row, data.tobytes())
    con.execute("UPDATE type_matrices SET sha256=? WHERE matrix='mass_consistent'", (digest,))
    con.close()
    with open_database() as db:
        with pytest.raises(DatabaseIntegrityError, match="content hash") as info:
            db.load_model("truss_bay13")
        assert info.value.field == "substructure_types.truss_bay13.content_hash"
        assert any("content hash" in p for p in db.check().problems)


def test_corrupted_geometry_and_truncated_blob(db_path):
    con = raw(db_path)
    xyz = np.frombuffer(con.execute("SELECT node_xyz FROM substructure_types").fetchone()[0], "<f8").copy()
    xyz[10] += 1e-3
    con.execute("UPDATE substructure_types SET node_xyz=?", (xyz.tobytes(),))
    with open_database() as db, pytest.raises(DatabaseIntegrityError):
        db.load_model("truss_bay13")
    con.execute("UPDATE type_matrices SET indices=substr(indices, 1, 16) WHERE matrix='damping'")
    con.close()
    with open_database() as db:
        problems = db.check().problems
    assert any("damping" in p for p in problems)


def test_load_uses_stored_arrays_and_check_rebuilds_from_spec(db_path, reference):
    """A changed stored spec does not change the loaded matrices, but check() notices."""
    con = raw(db_path)
    spec = json.loads(con.execute("SELECT spec_json FROM substructure_types").fetchone()[0])
    spec["material"]["youngs_modulus"] = 7.1e10
    con.execute("UPDATE substructure_types SET spec_json=?", (json.dumps(spec),))
    con.close()
    with open_database() as db:
        model = db.load_model("truss_bay13")
        assert_close(model.stiffness, reference.stiffness, rtol=0.0)
        problems = db.check().problems
    assert any("stiffness" in p and "rebuilt" in p for p in problems)
    assert any("parameters differ" in p for p in problems)


def test_check_finds_dangling_sequence_entry(db_path):
    con = raw(db_path)
    con.execute("INSERT INTO sequence_entries VALUES ('v6', 6, 'ghost')")  # foreign keys off here
    con.close()
    with open_database() as db:
        problems = db.check().problems
    assert any("foreign_key_check" in p for p in problems)
    assert any("ghost" in p for p in problems)


# --------------------------------------------------------------------------
# Import


def test_import_replaces_a_type(tmp_path, db_path, reference):
    path = write_yaml(
        tmp_path / "soft.yaml",
        {
            "schema_version": 1,
            "substructure_types": {"truss_bay13": seed_type(youngs_modulus=3.5e10)},
        },
    )
    with open_database(readonly=False) as db:
        report = db.import_yaml(path)
    assert report.types_replaced == ["truss_bay13"] and not report.types_added
    with open_database() as db:
        model = db.load_model("truss_bay13")
        assert db.sequence("v6") == ["truss_bay13"] * 6
        assert db.check().ok
        assert db.show("truss_bay13")["source"] == str(path)
    assert_close(model.stiffness, 0.5 * reference.stiffness)
    assert_close(model.mass["consistent"], reference.mass["consistent"])
    assert model.parameters["youngs_modulus"] == 3.5e10
    assert model.content_hash != reference.content_hash


def test_reimporting_the_seed_changes_nothing(db_path):
    with open_database(readonly=False) as db:
        report = db.import_yaml(SEED)
    assert sorted(report.types_unchanged) == SEED_TYPES
    assert sorted(report.sequences_unchanged) == SEED_SEQUENCES
    assert not (report.types_added or report.types_replaced or report.sequences_replaced)


def test_import_adds_types_and_sequences(tmp_path, db_path):
    path = write_yaml(
        tmp_path / "more.yaml",
        {
            "schema_version": 1,
            "substructure_types": {"bay3": bay_type(3)},
            "assembly_sequences": {"mixed": {"types": ["truss_bay13", "bay3", "truss_bay13"]}},
        },
    )
    with open_database(readonly=False) as db:
        report = db.import_yaml(path)
        assert report.types_added == ["bay3"] and report.sequences_added == ["mixed"]
        assert db.sequence("mixed") == ["truss_bay13", "bay3", "truss_bay13"]
        assert db.load_model("bay3").n_dof == 48
        assert db.check().ok


def test_failing_import_is_rolled_back(tmp_path, db_path, monkeypatch):
    """An error after the first rows are written leaves the file byte-for-byte unchanged."""
    path = write_yaml(
        tmp_path / "soft.yaml",
        {
            "schema_version": 1,
            "substructure_types": {"truss_bay13": seed_type(youngs_modulus=3.5e10), "bay3": bay_type(3)},
            "assembly_sequences": {"s": {"types": ["bay3"]}},
        },
    )
    before = sha256(db_path)

    def fail(*args, **kwargs):
        raise RuntimeError("simulated failure after the types were written")

    monkeypatch.setattr(writing, "_write_sequence", fail)
    with open_database(readonly=False) as db:
        with pytest.raises(RuntimeError, match="simulated"):
            db.import_yaml(path)
        assert db.type_names() == SEED_TYPES
        assert not db.connection.in_transaction
    assert sha256(db_path) == before


def test_invalid_second_type_writes_nothing(tmp_path, db_path):
    bad = bay_type(3)
    bad["section"]["area"] = -1.0
    path = write_yaml(
        tmp_path / "half.yaml",
        {
            "schema_version": 1,
            "substructure_types": {"truss_bay13": seed_type(youngs_modulus=3.5e10), "bad": bad},
        },
    )
    before = sha256(db_path)
    with open_database(readonly=False) as db, pytest.raises(InputError) as info:
        db.import_yaml(path)
    assert info.value.field == "substructure_types.bad.section.area" and info.value.value == -1.0
    assert sha256(db_path) == before


def test_replacement_must_fit_stored_sequences(tmp_path, db_path):
    first = write_yaml(
        tmp_path / "a.yaml",
        {
            "schema_version": 1,
            "substructure_types": {"bay3": bay_type(3)},
            "assembly_sequences": {"mixed": {"types": ["truss_bay13", "bay3"]}},
        },
    )
    second = write_yaml(tmp_path / "b.yaml", {"schema_version": 1, "substructure_types": {"bay3": bay_type(3, 2.0)}})
    with open_database(readonly=False) as db:
        db.import_yaml(first)
    before = sha256(db_path)
    with open_database(readonly=False) as db, pytest.raises(InputError, match="mixed") as info:
        db.import_yaml(second)
    assert info.value.source == str(second) and info.value.field == "substructure_types.bay3.frames"
    assert sha256(db_path) == before


# --------------------------------------------------------------------------
# show


def test_show(db_path, reference):
    with open_database() as db:
        info = db.show("truss_bay13")
    assert info["n_dof"] == 168 and info["rigid_body_modes"] == 6
    assert info["mass_kg"] == pytest.approx(PAPER_MASS_KG, abs=1e-4)
    assert info["content_hash"] == reference.content_hash
    assert info["frames"]["tip"] == {"spec": 13, "nodes": [52, 53, 54, 55]}
    assert info["parameters"]["youngs_modulus"] == 7.0e10
    assert info["geometry"] == {"bays": 13, "bay_length": 1.5, "width": 1.5}
    assert {s["name"]: s["count"] for s in info["sequences"]}["v18"] == 18
    assert set(info["matrices"]) == set(database.MATRIX_NAMES)
    json.dumps(info)


# --------------------------------------------------------------------------
# lss db


def run_lss(argv) -> int:
    """``lss ARGV`` in-process."""
    from lss_cli import main as cli_main

    return cli_main.main(argv)


def test_cli_list_and_show(tmp_path, capsys):
    path = tmp_path / "cli.sqlite"
    assert run_lss(["db", "list", "--database", str(path)]) == 0
    out = capsys.readouterr().out
    assert path.is_file()
    line = next(row for row in out.splitlines() if row.startswith("truss_bay13"))
    assert line.split()[:7] == ["truss_bay13", "bay_truss", "56", "168", "174", "81.5419", "19.5"]
    assert "v18" in out and "truss_bay13 x18" in out

    assert run_lss(["db", "--database", str(path), "list", "--json"]) == 0
    listing = json.loads(capsys.readouterr().out)
    assert {t["name"]: t["n_dof"] for t in listing["types"]}["truss_bay13"] == 168
    assert {s["name"] for s in listing["sequences"]} >= {"v6", "c5", "c10", "v18", "assembly10"}

    assert run_lss(["db", "show", "truss_bay13", "--database", str(path)]) == 0
    out = capsys.readouterr().out
    for text in (
        "rigid-body modes 6",
        "DOF 168",
        "mass 81.5419 kg",
        "youngs_modulus",
        "7e+10 Pa",
        "tip       frame 13",
        "v6 (x6)",
    ):
        assert text in out
    with open_database(path) as db:
        assert db.load_model("truss_bay13").content_hash in out

    assert run_lss(["db", "show", "truss_bay13", "--json", "--database", str(path)]) == 0
    assert json.loads(capsys.readouterr().out)["rigid_body_modes"] == 6


def test_cli_default_database_is_lss_database(capsys):
    assert run_lss(["db", "list"]) == 0
    assert str(default_database_path()) in capsys.readouterr().out
    assert default_database_path().is_file()


def test_cli_init(tmp_path, capsys):
    path = tmp_path / "init.sqlite"
    assert run_lss(["db", "init", "--database", str(path)]) == 0
    assert "3 substructure types, 9 assembly sequences" in capsys.readouterr().out
    assert run_lss(["db", "init", "--database", str(path)]) == 2
    assert "--force" in capsys.readouterr().err
    assert run_lss(["db", "init", "--force", "--database", str(path)]) == 0


def test_cli_import_and_check(tmp_path, capsys):
    path = tmp_path / "cli.sqlite"
    good = write_yaml(tmp_path / "good.yaml", {"schema_version": 1, "substructure_types": {"bay3": bay_type(3)}})
    assert run_lss(["db", "import", str(good), "--database", str(path)]) == 0
    assert "types added: bay3" in capsys.readouterr().out

    bad_type = bay_type(3)
    bad_type["damping"]["stiffness_proportional"] = -0.5
    bad = write_yaml(tmp_path / "bad.yaml", {"schema_version": 1, "substructure_types": {"bay4": bad_type}})
    before = sha256(path)
    assert run_lss(["db", "import", str(bad), "--database", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "substructure_types.bay4.damping.stiffness_proportional" in err and "-0.5" in err
    assert sha256(path) == before

    assert run_lss(["db", "check", "--database", str(path)]) == 0
    assert "OK" in capsys.readouterr().out
    _flip_matrix_value(path, "damping")
    assert run_lss(["db", "check", "--database", str(path)]) == 1
    out = capsys.readouterr().out
    assert "PROBLEM" in out and "damping" in out
    assert run_lss(["db", "check", "--json", "--database", str(path)]) == 1
    assert json.loads(capsys.readouterr().out)["ok"] is False
    assert run_lss(["db", "show", "truss_bay13", "--database", str(path)]) == 2
    assert "corrupted" in capsys.readouterr().err


def test_cli_subprocess(tmp_path):
    path = tmp_path / "sub.sqlite"
    cmd = [sys.executable, "-m", "lss_cli.main", "db", "show", "nope", "--database", str(path)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert str(path) in proc.stderr and "'nope'" in proc.stderr and "truss_bay13" in proc.stderr
