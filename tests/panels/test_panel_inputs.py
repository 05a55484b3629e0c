"""Bad panel definitions: an InputError naming file, field and value; the database unchanged (issue 13, item 7)."""

import copy
import hashlib
from pathlib import Path

import numpy as np
import pytest
import yaml

from lss_core.database import open_database
from lss_core.errors import InputError

PANEL = {
    "kind": "plate",
    "geometry": {"size_x": 2.0, "size_y": 1.0, "thickness": 0.01, "gap": 0.02},
    "mesh": {"nx": 8, "ny": 4},
    "material": {"youngs_modulus": 7.0e10, "density": 2700.0, "poisson_ratio": 0.3},
    "damping": {"stiffness_proportional": 0.002},
    "frames": {"root": {"x": 0.0}, "tip": {"x": 2.0}, "sensor": {"x": 1.0, "y": 0.5}, "actuator": {"x": 1.0, "y": 0.5}},
}
P = "substructure_types.p"


def changed(path, value):
    entry = copy.deepcopy(PANEL)
    *parents, last = path
    node = entry
    for key in parents:
        node = node[key]
    node[last] = value
    return entry


CASES = [
    (("geometry", "thickness"), 0.0, f"{P}.geometry.thickness"),
    (("geometry", "thickness"), -0.01, f"{P}.geometry.thickness"),
    (("material", "youngs_modulus"), 0.0, f"{P}.material.youngs_modulus"),
    (("material", "youngs_modulus"), -7.0e10, f"{P}.material.youngs_modulus"),
    (("material", "poisson_ratio"), 0.5, f"{P}.material.poisson_ratio"),
    (("material", "poisson_ratio"), 0.0, f"{P}.material.poisson_ratio"),
    (("material", "poisson_ratio"), -0.2, f"{P}.material.poisson_ratio"),
    (("mesh",), {"nx": 80, "ny": 1}, f"{P}.mesh"),  # 0.025 x 1 m elements: aspect 40
    (("mesh", "nx"), 0, f"{P}.mesh.nx"),
    (("frames", "root"), {"x": 0.3}, f"{P}.frames.root"),  # no mesh line at x = 0.3 (lines every 0.25 m)
    (("frames", "sensor"), {"x": 1.1, "y": 0.5}, f"{P}.frames.sensor"),
    (("frames", "tip"), {"x": 2.0, "y": 0.5}, f"{P}.frames.tip"),  # one node, not an edge
]


@pytest.fixture()
def db_path(isolated_db):
    open_database().close()
    return isolated_db


def digest(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@pytest.mark.parametrize(("path", "value", "field"), CASES, ids=[c[2].split(".", 2)[2] + f"={c[1]}" for c in CASES])
def test_bad_panel_is_refused_naming_file_field_and_value(tmp_path, db_path, path, value, field):
    doc = {"schema_version": 1, "substructure_types": {"p": changed(path, value)}}
    file = tmp_path / "bad.yaml"
    file.write_text(yaml.safe_dump(doc, sort_keys=False))
    before = digest(db_path)
    with open_database(readonly=False) as db:
        with pytest.raises(InputError) as info:
            db.import_yaml(file)
        assert db.type_names() == sorted(["panel_2x1", "plate_leissa_1x1", "truss_bay13"])
    err = info.value
    assert err.source == str(file) and err.field == field
    assert err.value == value or (isinstance(value, dict) and err.value == value)
    assert str(file) in str(err) and field in str(err)
    assert digest(db_path) == before


def test_a_good_panel_imports_and_rebuilds(tmp_path, db_path):
    doc = {
        "schema_version": 1,
        "substructure_types": {"p": PANEL},
        "assembly_sequences": {"wing": {"repeat": {"type": "p", "count": 3}}},
    }
    file = tmp_path / "good.yaml"
    file.write_text(yaml.safe_dump(doc, sort_keys=False))
    with open_database(readonly=False) as db:
        db.import_yaml(file)
    with open_database() as db:
        stored, seeded = db.load_model("p"), db.load_model("panel_2x1")
        assert db.check().ok
    assert stored.kind == "plate" and np.array_equal(stored.elements, seeded.elements)
    assert abs(stored.stiffness - seeded.stiffness).max() == 0.0


def test_a_sequence_with_a_truss_after_a_panel_is_refused(tmp_path, db_path):
    doc = {"schema_version": 1, "assembly_sequences": {"bad": {"types": ["panel_2x1", "truss_bay13"]}}}
    file = tmp_path / "seq.yaml"
    file.write_text(yaml.safe_dump(doc))
    before = digest(db_path)
    with open_database(readonly=False) as db, pytest.raises(InputError) as info:
        db.import_yaml(file)
    assert info.value.field == "assembly_sequences.bad.types[1]" and info.value.value == "truss_bay13"
    assert digest(db_path) == before
