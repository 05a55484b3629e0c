"""Validation of seed / import YAML files (lss_core.seed).

Every bad input must raise InputError naming the file, the dotted field and
the value, and a failing ``import`` must leave the database file
byte-for-byte unchanged.
"""

from __future__ import annotations

import copy
import hashlib
import math

import numpy as np
import pytest
import yaml

from lss_core import seed
from lss_core.database import open_database
from lss_core.dynamics import truss
from lss_core.errors import InputError


@pytest.fixture(autouse=True)
def _private_database(tmp_path, monkeypatch):
    """Never touch the user's database or an ambient seed override."""
    monkeypatch.setenv("LSS_DATABASE", str(tmp_path / "db" / "substructures.sqlite"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    monkeypatch.delenv("LSS_SEED", raising=False)


@pytest.fixture
def db():
    database = open_database(readonly=False)
    yield database
    database.close()


def sha256(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# --------------------------------------------------------------------------
# Valid documents to break


def bay_type(bays=3, width=1.5):
    return {
        "kind": "bay_truss",
        "description": "small bay truss",
        "geometry": {"bays": bays, "bay_length": 1.5, "width": width},
        "material": {"youngs_modulus": 7.0e10, "density": 2700.0, "poisson_ratio": 0.27},
        "section": {"area": 1.0e-4},
        "damping": {"stiffness_proportional": 0.002},
        "frames": {"root": 0, "tip": bays, "sensor": 1, "actuator": 1},
    }


def explicit_geometry(bays=2, drop_side_diagonals=False):
    xyz, rods = truss.bay_truss_geometry(bays, 1.0, 1.0)
    if drop_side_diagonals:
        first = 4 * bays + 4 * (bays + 1)
        rods = np.delete(rods, np.arange(first, first + 4 * bays), axis=0)
    return xyz, rods


def explicit_type(bays=2, drop_side_diagonals=False):
    xyz, rods = explicit_geometry(bays, drop_side_diagonals)
    tip = [4 * bays + c for c in range(4)]
    return {
        "kind": "truss",
        "geometry": {"nodes": xyz.tolist(), "rods": rods.tolist(), "length": float(bays)},
        "material": {"youngs_modulus": 7.0e10, "density": 2700.0},
        "section": {"area": 1.0e-4},
        "damping": {"stiffness_proportional": 0.0},
        "frames": {"root": [0, 1, 2, 3], "tip": tip, "sensor": [4, 5, 6, 7], "actuator": [4, 5, 6, 7]},
    }


def base_doc():
    return {
        "schema_version": 1,
        "substructure_types": {"t1": bay_type(), "x1": explicit_type()},
        "assembly_sequences": {
            "s1": {"description": "two t1", "types": ["t1", "t1"]},
            "s2": {"repeat": {"type": "x1", "count": 3}},
        },
    }


def write_doc(path, doc):
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def mechanism_modes() -> int:
    xyz, rods = explicit_geometry(2, drop_side_diagonals=True)
    k, _, _ = truss.rod_matrices(xyz, rods, 7.0e10, 2700.0, 1.0e-4)
    return truss.rigid_body_mode_count(k)


# --------------------------------------------------------------------------
# Bad documents: (id, mutation, field, value)


def _set(path, value):
    """Mutation setting doc[path...] = value (path split on '/')."""
    keys = path.split("/")

    def mutate(doc):
        node = doc
        for k in keys[:-1]:
            node = node[int(k)] if isinstance(node, list) else node[k]
        last = keys[-1]
        node[int(last) if isinstance(node, list) else last] = value

    return mutate


def _delete(path):
    keys = path.split("/")

    def mutate(doc):
        node = doc
        for k in keys[:-1]:
            node = node[k]
        del node[keys[-1]]

    return mutate


def _append_rod(rod):
    def mutate(doc):
        doc["substructure_types"]["x1"]["geometry"]["rods"].append(rod)

    return mutate


def _n_rods():
    return len(explicit_type()["geometry"]["rods"])


def _mechanism(doc):
    doc["substructure_types"]["x1"] = explicit_type(drop_side_diagonals=True)


def _mismatched_sequence(doc):
    doc["substructure_types"]["wide"] = bay_type(width=2.0)
    doc["assembly_sequences"]["s1"]["types"] = ["t1", "wide"]


T = "substructure_types.t1"
X = "substructure_types.x1"
BAD_CASES = [
    ("unknown-top-field", _set("schema_versoin", 1), "schema_versoin", 1),
    ("unknown-type-field", _set("substructure_types/t1/materials", {}), f"{T}.materials", {}),
    (
        "unknown-material-field",
        _set("substructure_types/t1/material/youngs_modulos", 1.0),
        f"{T}.material.youngs_modulos",
        1.0,
    ),
    ("unknown-sequence-field", _set("assembly_sequences/s1/stages", 2), "assembly_sequences.s1.stages", 2),
    ("missing-density", _delete("substructure_types/t1/material/density"), f"{T}.material.density", None),
    ("missing-frames", _delete("substructure_types/t1/frames"), f"{T}.frames", None),
    ("missing-kind", _delete("substructure_types/t1/kind"), f"{T}.kind", None),
    ("missing-schema-version", _delete("schema_version"), "schema_version", None),
    ("unknown-kind", _set("substructure_types/t1/kind", "beam"), f"{T}.kind", "beam"),
    (
        "string-modulus",
        _set("substructure_types/t1/material/youngs_modulus", "70 GPa"),
        f"{T}.material.youngs_modulus",
        "70 GPa",
    ),
    ("quoted-number", _set("substructure_types/t1/section/area", "1.0e-4"), f"{T}.section.area", "1.0e-4"),
    ("bool-area", _set("substructure_types/t1/section/area", True), f"{T}.section.area", True),
    (
        "negative-modulus",
        _set("substructure_types/t1/material/youngs_modulus", -7.0e10),
        f"{T}.material.youngs_modulus",
        -7.0e10,
    ),
    ("zero-density", _set("substructure_types/t1/material/density", 0.0), f"{T}.material.density", 0.0),
    ("nan-area", _set("substructure_types/t1/section/area", float("nan")), f"{T}.section.area", float("nan")),
    (
        "inf-bay-length",
        _set("substructure_types/t1/geometry/bay_length", float("inf")),
        f"{T}.geometry.bay_length",
        float("inf"),
    ),
    ("negative-bay-length", _set("substructure_types/t1/geometry/bay_length", -1.5), f"{T}.geometry.bay_length", -1.5),
    ("zero-width", _set("substructure_types/t1/geometry/width", 0), f"{T}.geometry.width", 0),
    (
        "poisson-out-of-range",
        _set("substructure_types/t1/material/poisson_ratio", 0.6),
        f"{T}.material.poisson_ratio",
        0.6,
    ),
    (
        "negative-damping",
        _set("substructure_types/t1/damping/stiffness_proportional", -0.002),
        f"{T}.damping.stiffness_proportional",
        -0.002,
    ),
    ("fractional-bays", _set("substructure_types/t1/geometry/bays", 3.5), f"{T}.geometry.bays", 3.5),
    ("zero-bays", _set("substructure_types/t1/geometry/bays", 0), f"{T}.geometry.bays", 0),
    ("frame-out-of-range", _set("substructure_types/t1/frames/tip", 4), f"{T}.frames.tip", 4),
    ("frame-negative", _set("substructure_types/t1/frames/sensor", -1), f"{T}.frames.sensor", -1),
    ("missing-sensor-frame", _delete("substructure_types/t1/frames/sensor"), f"{T}.frames.sensor", None),
    ("missing-root-frame", _delete("substructure_types/x1/frames/root"), f"{X}.frames.root", None),
    ("root-tip-node-counts", _set("substructure_types/x1/frames/tip", [8, 9, 10]), f"{X}.frames.tip", [8, 9, 10]),
    (
        "frame-node-out-of-range",
        _set("substructure_types/x1/frames/actuator", [4, 5, 6, 12]),
        f"{X}.frames.actuator[3]",
        12,
    ),
    ("rod-missing-node", _append_rod([0, 99]), f"{X}.geometry.rods[{_n_rods()}][1]", 99),
    ("duplicate-rod", _append_rod([4, 0]), f"{X}.geometry.rods[{_n_rods()}]", [4, 0]),
    ("self-rod", _append_rod([3, 3]), f"{X}.geometry.rods[{_n_rods()}]", [3, 3]),
    ("node-not-a-number", _set("substructure_types/x1/geometry/nodes/2/1", "a"), f"{X}.geometry.nodes[2][1]", "a"),
    ("negative-length", _set("substructure_types/x1/geometry/length", -2.0), f"{X}.geometry.length", -2.0),
    ("mechanism", _mechanism, f"{X}.geometry.rods", mechanism_modes()),
    (
        "sequence-unknown-type",
        _set("assembly_sequences/s1/types", ["t1", "nope"]),
        "assembly_sequences.s1.types[1]",
        "nope",
    ),
    (
        "repeat-unknown-type",
        _set("assembly_sequences/s2/repeat/type", "nope"),
        "assembly_sequences.s2.repeat.type",
        "nope",
    ),
    ("repeat-zero-count", _set("assembly_sequences/s2/repeat/count", 0), "assembly_sequences.s2.repeat.count", 0),
    ("empty-sequence", _set("assembly_sequences/s1/types", []), "assembly_sequences.s1.types", []),
    ("sequence-frames-do-not-meet", _mismatched_sequence, "assembly_sequences.s1.types[1]", "wide"),
    ("schema-version-2", _set("schema_version", 2), "schema_version", 2),
    ("schema-version-float", _set("schema_version", 1.0), "schema_version", 1.0),
    ("bad-type-name", _set("substructure_types/bad name", bay_type()), "substructure_types.bad name", "bad name"),
]


def test_base_document_is_valid(tmp_path, db):
    """The documents the bad cases start from import cleanly (so each case tests one defect)."""
    path = write_doc(tmp_path / "good.yaml", base_doc())
    report = db.import_yaml(path)
    assert sorted(report.types_added) == ["t1", "x1"]
    assert db.sequence("s2") == ["x1"] * 3
    assert mechanism_modes() > seed.RIGID_BODY_MODES


@pytest.mark.parametrize("case, mutate, field, value", BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_input_names_file_field_value(tmp_path, db, case, mutate, field, value):
    doc = base_doc()
    mutate(doc)
    path = write_doc(tmp_path / f"bad-{case}.yaml", doc)
    before = sha256(db.path)
    with pytest.raises(InputError) as info:
        db.import_yaml(path)
    err = info.value
    message = str(err)
    assert err.source == str(path) and str(path) in message
    assert err.field == field and field in message
    assert repr(err.value) == repr(value)
    assert ("missing" if value is None else repr(value)) in message
    assert sha256(db.path) == before
    assert not list(db.path.parent.glob("*-journal"))
    # the pure parser agrees
    with pytest.raises(InputError) as again:
        seed.load_seed(path, db.interfaces())
    assert again.value.field == field


def test_unknown_field_lists_allowed_fields(tmp_path):
    doc = base_doc()
    doc["substructure_types"]["t1"]["section"]["areaa"] = 1e-4
    path = write_doc(tmp_path / "typo.yaml", doc)
    with pytest.raises(InputError, match=r"allowed fields here: area") as info:
        seed.load_seed(path)
    assert info.value.field == "substructure_types.t1.section.areaa"


def test_mechanism_reason_counts_zero_energy_modes(tmp_path):
    doc = base_doc()
    _mechanism(doc)
    path = write_doc(tmp_path / "mechanism.yaml", doc)
    with pytest.raises(InputError, match=rf"{mechanism_modes()} zero-energy modes") as info:
        seed.load_seed(path)
    assert info.value.value > 6


def test_isolated_node_is_a_mechanism(tmp_path):
    doc = base_doc()
    doc["substructure_types"]["x1"]["geometry"]["nodes"].append([5.0, 5.0, 5.0])
    path = write_doc(tmp_path / "loose.yaml", doc)
    with pytest.raises(InputError, match=r"nodes in no rod: \[12\]") as info:
        seed.load_seed(path)
    assert info.value.field == f"{X}.geometry.rods"
    assert info.value.value == 9


# --------------------------------------------------------------------------
# Raw-text cases


def _import_text(tmp_path, db, name, text):
    path = tmp_path / name
    path.write_text(text)
    before = sha256(db.path)
    with pytest.raises(InputError) as info:
        db.import_yaml(path)
    assert str(path) in str(info.value)
    assert sha256(db.path) == before
    return info.value


def test_yaml_syntax_error_reports_file_and_line(tmp_path, db):
    text = "schema_version: 1\nsubstructure_types:\n  t1:\n    geometry: {bays: [3, bay_length: 1.5}\n"
    err = _import_text(tmp_path, db, "syntax.yaml", text)
    assert err.field == "line 4"
    assert "line 4" in str(err) and "YAML syntax error" in str(err)
    assert "bays: [3" in str(err)


def test_duplicate_key_is_an_error_with_line(tmp_path, db):
    text = (
        "schema_version: 1\nassembly_sequences:\n  a: {repeat: {type: truss_bay13, count: 2}}\n"
        "  a: {repeat: {type: truss_bay13, count: 3}}\n"
    )
    err = _import_text(tmp_path, db, "dup.yaml", text)
    assert err.field == "line 4"
    assert "duplicate key 'a'" in str(err) and "line 3" in str(err)


@pytest.mark.parametrize(
    "text, field",
    [
        ("- schema_version: 1\n- substructure_types: {}\n", "(document)"),
        ("just a string\n", "(document)"),
        ("", "(document)"),
        ("schema_version: 1\n", "substructure_types"),
        ("schema_version: 1\nsubstructure_types: [a, b]\n", "substructure_types"),
    ],
)
def test_top_level_must_be_a_mapping_with_content(tmp_path, db, text, field):
    err = _import_text(tmp_path, db, "top.yaml", text)
    assert err.field == field


def test_missing_file(tmp_path, db):
    path = tmp_path / "absent.yaml"
    with pytest.raises(InputError, match="cannot read") as info:
        db.import_yaml(path)
    assert str(path) in str(info.value)


def test_yaml12_numbers():
    """7.0e10 and 70e9 are numbers (PyYAML's YAML 1.1 reads them as strings); yes/010 are not."""
    data = seed.parse_yaml_text("a: 7.0e10\nb: 70e9\nc: 1.0e-4\nd: 13\ne: yes\nf: 010\ng: .inf\n", "x.yaml")
    assert data["a"] == 7.0e10 and data["b"] == 7.0e10 and data["c"] == 1.0e-4
    assert data["d"] == 13 and isinstance(data["d"], int)
    assert data["e"] == "yes" and data["f"] == "010" and math.isinf(data["g"])


# --------------------------------------------------------------------------
# Valid files


def test_seed_file_defines_the_paper_truss_and_sequences():
    parsed = seed.load_seed(seed_path())
    t = parsed.types["truss_bay13"]
    ref = truss.build_truss_model("truss_bay13", truss.truss_bay13_spec())
    assert t.model.content_hash == ref.content_hash
    assert t.rigid_body_modes == 6
    assert t.spec["frames"] == {"root": 0, "tip": 13, "sensor": 7, "actuator": 7}
    expected = {"v6": 6, "c5": 5, "c10": 10, "v18": 18, "assembly10": 10, "spine1000": 1000}
    trusses = {n: len(s.types) for n, s in parsed.sequences.items() if set(s.types) == {"truss_bay13"}}
    assert trusses == expected
    panels = {"solar_wing6": 6, "leissa_cfff": 1, "sps_segment": 6}  # docs/model.md section 8
    assert {n: len(s.types) for n, s in parsed.sequences.items() if n not in trusses} == panels


def test_explicit_truss_matches_build_truss_model(tmp_path, db):
    path = write_doc(tmp_path / "good.yaml", base_doc())
    db.import_yaml(path)
    xyz, rods = explicit_geometry(2)
    spec = truss.TrussSpec(
        node_xyz=xyz,
        rods=rods,
        youngs_modulus=7.0e10,
        density=2700.0,
        area=1.0e-4,
        damping_beta=0.0,
        frames={"root": (0, 1, 2, 3), "tip": (8, 9, 10, 11), "sensor": (4, 5, 6, 7), "actuator": (4, 5, 6, 7)},
        length=2.0,
    )
    ref = truss.build_truss_model("x1", spec)
    model = db.load_model("x1")
    assert model.content_hash == ref.content_hash
    for a, b in [(model.stiffness, ref.stiffness), (model.mass["consistent"], ref.mass["consistent"])]:
        assert abs(a - b).max() <= 1e-12 * abs(b).max()


def test_sequence_may_name_a_database_type(tmp_path, db):
    doc = {"schema_version": 1, "assembly_sequences": {"long": {"repeat": {"type": "truss_bay13", "count": 3}}}}
    db.import_yaml(write_doc(tmp_path / "seq.yaml", doc))
    assert db.sequence("long") == ["truss_bay13"] * 3
    with pytest.raises(InputError, match="unknown substructure type"):
        seed.load_seed(tmp_path / "seq.yaml")  # without the database's types it is unknown


def test_extra_frames_are_allowed(tmp_path):
    doc = base_doc()
    doc["substructure_types"]["t1"]["frames"]["camera"] = 2
    parsed = seed.load_seed(write_doc(tmp_path / "extra.yaml", doc))
    assert parsed.types["t1"].model.frames["camera"] == (8, 9, 10, 11)


def test_stored_spec_round_trips():
    parsed = seed.load_seed(seed_path())
    t = parsed.types["truss_bay13"]
    again = seed.parse_type("truss_bay13", copy.deepcopy(t.spec), "stored")
    assert again.spec == t.spec
    assert again.model.content_hash == t.model.content_hash


def seed_path():
    from lss_core.database import default_seed_path

    return default_seed_path()
