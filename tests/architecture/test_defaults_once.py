"""A default or a choice lives in lss_core.defaults; a module that still keeps its own copy must agree with it."""

from __future__ import annotations

from lss_core import defaults


def test_the_control_packages_positions_and_gain_units_are_the_defaults():
    from lss_core.control.base import POSITIONS
    from lss_core.control.consensus_pd import GAIN_UNITS

    assert POSITIONS == defaults.POSITIONS
    assert GAIN_UNITS == defaults.GAIN_UNITS


def test_the_controller_node_shows_the_laws_own_parameters_not_a_gain_table_of_its_own():
    """The consensus PD law's parameters are the law's (one per position and gain, with its unit), named by
    the law; the node's own table holds no gain."""
    from controller_nodes.controller_node import controller_parameters, law_parameters
    from lss_core.control.registry import create_law

    assert not [s.name for s in controller_parameters() if "kp" in s.name or s.name.startswith("gains.")]
    law = create_law("pd_consensus", {"last.kd": 7.0})
    specs = {s.name: s for s in law_parameters(law)}
    assert specs.pop("law").default == "pd_consensus"
    assert set(specs) == {f"pd_consensus.{p}.{g}" for p in defaults.POSITIONS for g in defaults.GAIN_UNITS}
    for name, spec in specs.items():
        assert defaults.GAIN_UNITS[name.rpartition(".")[2]] in spec.description
        assert spec.read_only and spec.default == law.parameters[name.partition(".")[2]]
    assert specs["pd_consensus.last.kd"].default == 7.0


def test_the_benchmark_steps_with_the_default_h_and_rho_inf():
    from lss_cli import bench_core

    assert (bench_core.H, bench_core.RHO_INF) == (defaults.H, defaults.RHO_INF)
