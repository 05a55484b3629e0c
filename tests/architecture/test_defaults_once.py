"""A default or a choice lives in lss_core.defaults; a module that still keeps its own copy must agree with it."""

from __future__ import annotations

from lss_core import defaults


def test_the_control_packages_positions_and_gain_units_are_the_defaults():
    from lss_core.control.base import POSITIONS
    from lss_core.control.consensus_pd import GAIN_UNITS

    assert POSITIONS == defaults.POSITIONS
    assert GAIN_UNITS == defaults.GAIN_UNITS


def test_the_controller_node_declares_a_gain_per_position_and_unit():
    from controller_nodes.controller_node import controller_parameters

    gains = {s.name: s.description for s in controller_parameters() if s.name.startswith("gains.")}
    assert set(gains) == {f"gains.{p}.{g}" for p in defaults.POSITIONS for g in defaults.GAIN_UNITS}
    for name, text in gains.items():
        assert text.endswith(defaults.GAIN_UNITS[name.rpartition(".")[2]])


def test_the_benchmark_steps_with_the_default_h_and_rho_inf():
    from lss_cli import bench_core

    assert (bench_core.H, bench_core.RHO_INF) == (defaults.H, defaults.RHO_INF)
