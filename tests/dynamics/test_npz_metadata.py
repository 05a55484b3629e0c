"""The .npz of `lss simulate` carries its metadata as JSON text, readable without Python's repr."""

import json

import numpy as np

from lss_core.offline import simulate_plan
from lss_core.plan import ControllerSpec, Plan, StageSpec


def test_the_metadata_of_a_saved_result_is_json(tmp_path, truss_bay13):
    plan = Plan(
        name="meta",
        stages=(StageSpec("truss_bay13", 0.0),),
        loads=(),
        controller=ControllerSpec(enabled=False),
        t_end=0.02,
    )
    result = simulate_plan(plan, lambda name: truss_bay13)
    path = tmp_path / "r.npz"
    result.save(path)
    with np.load(path) as npz:
        meta = json.loads(str(npz["meta"]))
    assert meta["plan"] == "meta" and meta["h"] == plan.h and meta["t_end"] == 0.02
