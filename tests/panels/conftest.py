"""Panel fixtures: the section 8 types built from their specs (no database)."""

import pytest


@pytest.fixture(scope="session")
def panel_2x1():
    from lss_core.dynamics.plate import build_plate_model, panel_spec

    return build_plate_model("panel_2x1", panel_spec())
