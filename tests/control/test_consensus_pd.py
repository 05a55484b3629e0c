"""The consensus PD law of Eq. 23 with the gains of Eq. 24 (docs/model.md section 6)."""

import pytest

from lss_core.control.base import Measurement, position_of
from lss_core.control.consensus_pd import PAPER_GAINS, ConsensusPD, PDGains
from lss_core.control.registry import create_law, registered_laws


def test_eq23_by_hand_for_a_middle_substructure():
    law = ConsensusPD()
    own = Measurement(0.01, -0.02)
    nbs = [Measurement(0.004, 0.01), Measurement(-0.002, 0.03)]
    # 100*0.01 + 5*(-0.02) + 10*(0.006 + 0.012) + 1*(-0.03 - 0.05)
    assert law.compute(own, nbs, "middle") == pytest.approx(1.0 - 0.1 + 0.18 - 0.08, abs=1e-15)


def test_last_substructure_has_kd_50():
    law = ConsensusPD()
    own = Measurement(0.0, 0.1)
    assert law.compute(own, [Measurement(0.0, 0.1)], "last") == pytest.approx(5.0)
    assert law.compute(own, [Measurement(0.0, 0.1)], "first") == pytest.approx(0.5)


def test_positions():
    assert [position_of(i, 5) for i in range(1, 6)] == ["first", "middle", "middle", "middle", "last"]
    assert position_of(1, 1) == "last"
    with pytest.raises(ValueError):
        position_of(6, 5)


def test_registry_creates_only_registered_laws_and_merges_gains():
    assert {"pd_consensus", "pd_local", "off", "dvf"} <= set(registered_laws())
    law = create_law("pd_consensus", {"last.kd": 20.0})
    assert law.gains["last"] == PDGains(100.0, 20.0, 10.0, 1.0)
    assert law.gains["middle"] == PAPER_GAINS["middle"]
    law = create_law("pd_consensus", {"kp": 80.0})  # an alias sets every position
    assert [law.gains[p].kp for p in ("first", "middle", "last")] == [80.0, 80.0, 80.0]
    with pytest.raises(ValueError, match="not registered"):
        create_law("os.system")
    with pytest.raises(ValueError, match="unknown parameter"):
        create_law("dvf", {"kp": 1.0})


def test_gains_must_be_finite_numbers():
    with pytest.raises(ValueError):
        create_law("pd_consensus", {"kp": float("nan")})
    with pytest.raises(ValueError):
        create_law("pd_consensus", {"last.kd": True})


def test_laws_without_coordination():
    own, nbs = Measurement(0.01, -0.02), [Measurement(0.5, 0.5)]
    # pd_local: 100*0.01 + 5*(-0.02), the neighbour ignored; last: kd = 50.
    assert create_law("pd_local").compute(own, nbs, "middle") == pytest.approx(1.0 - 0.1, abs=1e-15)
    assert create_law("pd_local").compute(own, nbs, "last") == pytest.approx(1.0 - 1.0, abs=1e-15)
    assert create_law("off").compute(own, nbs, "first") == 0.0
    assert create_law("dvf", {"gain": 30.0}).compute(own, nbs, "middle") == pytest.approx(-0.6, abs=1e-15)
