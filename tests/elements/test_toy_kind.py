"""A kind registered here, in the test alone, is read, stored, joined, integrated, analysed and drawn.

The toy kind ``cube`` (a cube of rods braced between every pair of corners)
is one class, one seed schema and two joint rules below: nothing else in the
tree knows it, which is what "adding an element kind is one module plus its
registration" means (issue 20 item 4).
"""

from __future__ import annotations

import itertools
from typing import Literal

import numpy as np
import pytest
from pydantic import Field

from lss_core.database import create_database, open_database
from lss_core.dynamics.assembly import build_structure
from lss_core.dynamics.joints import joint_matrix, merged_joint
from lss_core.dynamics.modal import natural_frequencies
from lss_core.dynamics.rigid_attach import rigid_attachment_state
from lss_core.dynamics.simulation import StructureSimulator
from lss_core.dynamics.substructure import SubstructureModel, model_hash
from lss_core.dynamics.truss import rod_matrices
from lss_core.elements import registry
from lss_core.elements.base import ElementKind, Interface, JointRule, SeedForm, TypeDefinition
from lss_core.elements.schema import DampingSchema, SeedSchema
from lss_core.elements.truss import MaterialSchema, SectionSchema, frames_meet
from lss_core.errors import InputError
from lss_core.schema import Real
from lss_core.seed import interface_mismatch, parse_seed, parse_type
from lss_core.visualization import LINE_LIST, TrussView
from lss_core.yaml_io import parse_yaml_text

CORNERS = ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0))  # the corner order of a truss frame
FRAMES = {"root": [0, 1, 2, 3], "tip": [4, 5, 6, 7], "sensor": [4, 5, 6, 7], "actuator": [4, 5, 6, 7]}


class CubeGeometrySchema(SeedSchema):
    """``geometry`` of ``kind: cube``."""

    side: Real = Field(gt=0, description="edge length, m")


class CubeTypeSchema(SeedSchema):
    """``kind: cube``: eight corners, a rod between every two; frames fixed (root x = 0, tip x = side)."""

    kind: Literal["cube"] = Field(description="the test's toy kind, -")
    description: str | None = Field(None, description="one line for listings, -")
    geometry: CubeGeometrySchema = Field(description="size")
    material: MaterialSchema = Field(description="rod material")
    section: SectionSchema = Field(description="rod cross-section")
    damping: DampingSchema = Field(description="structural damping")
    frames: dict[str, list[int]] = Field(FRAMES, description="the fixed frames, -")


def build_cube(name: str, t: CubeTypeSchema, source: str, path: str) -> TypeDefinition:
    side = t.geometry.side
    xyz = np.array([(x, 0.5 * side * cy, 0.5 * side * cz) for x in (0.0, side) for cy, cz in CORNERS])
    rods = np.array(list(itertools.combinations(range(8), 2)), dtype=np.int64)
    k, m_cons, m_lump = rod_matrices(xyz, rods, t.material.youngs_modulus, t.material.density, t.section.area)
    c = (t.damping.stiffness_proportional * k).tocsr()
    frames = {n: tuple(v) for n, v in FRAMES.items()}
    mass = {"consistent": m_cons, "lumped": m_lump}
    parameters = {
        "youngs_modulus": t.material.youngs_modulus,
        "density": t.material.density,
        "area": t.section.area,
        "damping_beta": t.damping.stiffness_proportional,
    }
    model = SubstructureModel(
        name, xyz, rods, frames, side, mass, k, c, parameters, model_hash(xyz, rods, frames, side, mass, k, c), "cube"
    )
    spec = t.model_dump(exclude_none=True)
    return TypeDefinition(name, t.kind, t.description or "", spec, model, 6)


class CubeKind(ElementKind):
    name = "cube"
    noun = "cube"
    seed_forms = (SeedForm("cube", CubeTypeSchema, build_cube, lambda entry: (24, "geometry", entry["geometry"])),)
    z_component = 2

    def attachment_state(self, attach):
        return rigid_attachment_state(attach.tip_xyz, attach.tip_q, attach.tip_v, attach.new_xyz, attach.root_nodes)

    def element_matrices(self, node_xyz, parts):
        out = None
        for model, node_map in parts:
            p = model.parameters
            mats = rod_matrices(node_xyz, node_map[model.rods], p["youngs_modulus"], p["density"], p["area"])
            out = mats if out is None else tuple(a + b for a, b in zip(out, mats))
        return out

    def drawn_lines(self, model):
        return np.asarray(model.rods)


CUBE_JOINTS = (
    JointRule(("cube", "cube"), merged_joint, True, frames_meet),
    JointRule(("truss", "cube"), merged_joint, True, frames_meet),
)

SEED = """
schema_version: 1
substructure_types:
  cube15:
    kind: cube
    description: a braced cube as wide as truss_bay13
    geometry: {side: 1.5}
    material: {youngs_modulus: 7.0e10, density: 2700.0}
    section: {area: 1.0e-4}
    damping: {stiffness_proportional: 0.002}
assembly_sequences:
  tower:
    repeat: {type: cube15, count: 3}
"""


@pytest.fixture()
def cube_kind(monkeypatch):
    """The toy kind and its joints registered for one test (the registry is restored afterwards)."""
    registry.registered_kinds()  # the built-ins first, so that the copies below hold them
    for table in ("_KINDS", "_FORMS", "_JOINTS"):
        monkeypatch.setattr(registry, table, dict(getattr(registry, table)))
    kind = registry.register_kind(CubeKind())
    for rule in CUBE_JOINTS:
        registry.register_joint(rule)
    return kind


@pytest.fixture()
def cube(cube_kind):
    return parse_seed(parse_yaml_text(SEED, "toy.yaml"), "toy.yaml").types["cube15"].model


def test_a_toy_kind_is_read_from_a_seed_stored_listed_and_checked(cube_kind, tmp_path):
    seed = tmp_path / "toy.yaml"
    seed.write_text(SEED)
    path = create_database(tmp_path / "db.sqlite", seed=seed)
    with open_database(path) as db:
        (summary,) = db.list_types()
        assert (summary.kind, summary.n_dof, summary.n_rods) == ("cube", 24, 28)
        assert db.sequence("tower") == ["cube15"] * 3
        model = db.load_model("cube15")
        assert model.kind == "cube" and model.z_component == 2
        assert db.check().ok, db.check().problems
        assert db.show("cube15")["kind"] == "cube"


def test_a_truss_spine_with_toy_cubes_integrates_the_same_by_mdma_and_tdma(cube, truss_bay13):
    models = [truss_bay13, cube, cube, cube]
    runs = {}
    for method in ("mdma", "tdma"):
        sim = StructureSimulator(models[0], 0.01, 0.9, "consistent", method)
        rows = []
        for k in range(160):
            if k in (40, 80, 120):
                sim.append(models[sim.n_present])  # attached mid-run: the kind's attachment state
            f = np.zeros((sim.n_present, 2))
            f[-1, 1] = 2.0
            sim.step(f)
            rows.append(np.pad(sim.outputs().tip_z, (0, len(models) - sim.n_present)))
        runs[method] = np.array(rows)
    peak = np.abs(runs["tdma"]).max()
    assert peak > 1e-6
    np.testing.assert_allclose(runs["mdma"], runs["tdma"], rtol=0, atol=1e-8 * peak)


def test_toy_cubes_have_the_same_modes_by_mdma_and_tdma_and_are_drawn(cube, truss_bay13):
    models = [truss_bay13, cube, cube]
    np.testing.assert_allclose(
        natural_frequencies(models, 4, "mdma"), natural_frequencies(models, 4, "tdma"), rtol=1e-8
    )
    view = TrussView.from_structure(build_structure(models))
    lines = [m for m in view.markers(np.zeros(3 * view.n_nodes)) if m.type == LINE_LIST]
    assert [len(m.points) for m in lines] == [2 * 174, 2 * 28, 2 * 28]


def test_a_truss_after_a_toy_cube_has_no_joint(cube, truss_bay13):
    interfaces = {"cube15": Interface.of_model(cube), "truss_bay13": Interface.of_model(truss_bay13)}
    bad = interface_mismatch(["truss_bay13", "cube15", "truss_bay13"], interfaces)
    assert bad == (2, "truss_bay13 is a truss and cube15 a cube: a truss cannot be attached to a cube's tip")
    with pytest.raises(ValueError, match="no joint from a cube"):
        build_structure([cube, truss_bay13])
    with pytest.raises(ValueError, match="no joint from a cube"):
        joint_matrix(cube, cube.node_xyz, truss_bay13, truss_bay13.node_xyz)


def test_a_kind_the_registry_does_not_hold_is_an_input_error_naming_file_field_and_value():
    with pytest.raises(InputError) as err:
        parse_type("t1", {"kind": "cube", "geometry": {"side": 1.0}}, "toy.yaml")
    assert (err.value.source, err.value.field, err.value.value) == ("toy.yaml", "substructure_types.t1.kind", "cube")
    assert "must be one of: bay_truss, truss, plate" in err.value.reason


def test_taken_names_are_refused(cube_kind):
    class Again(CubeKind):
        name = "truss"
        seed_forms = ()

    class StealsAForm(CubeKind):
        name = "other"
        seed_forms = (SeedForm("plate", CubeTypeSchema, build_cube, lambda entry: None),)

    for kind in (Again(), StealsAForm(), CubeKind()):
        with pytest.raises(ValueError, match="taken"):
            registry.register_kind(kind)
    with pytest.raises(ValueError, match="registered already"):
        registry.register_joint(CUBE_JOINTS[0])
