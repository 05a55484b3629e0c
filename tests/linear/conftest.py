"""A database with the seed's substructure types (truss_bay13, panel_2x1), shared by the linear-model tests."""

import pytest


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    from lss_core.database import open_database

    database = open_database(tmp_path_factory.mktemp("linear-db") / "substructures.sqlite", create=True)
    yield database
    database.close()


@pytest.fixture(scope="module")
def chain_plan():
    """Plan factory: n substructures of ``type_name`` at t = 0, W = 2 N on the newest tip from t = 0 on.

    The load does not switch off: a force that jumps at a step boundary after t = 0 enters the
    generalized-α balance with a first-order error, which would hide the scheme's second order.
    """
    from lss_core.plan import parse_plan

    def make(n, type_name="truss_bay13", controller=None, t_end=1.0, h=0.01):
        plan = {
            "name": f"chain{n}",
            "stages": [{"type": type_name, "start": 0.0} for _ in range(n)],
            "t_end": t_end,
            "h": h,
            "loads": [{"target": "newest", "frame": "tip", "force": 2.0, "start": 0.0}],
        }
        if controller is not None:
            plan["controller"] = controller
        return parse_plan({"plan": plan}, f"<chain{n}>")

    return make
