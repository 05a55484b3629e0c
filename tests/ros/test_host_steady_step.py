"""A controller host reuses the last step's grouping while nothing changed (controller_nodes.host_step), and it
still equals each node computing alone bit for bit: law switches requested while it steps (at a given step
and at the next one), a plant step that comes twice, an assembly state between two steps."""

import math

import numpy as np
import pytest

from tests.ros.test_host_vectorized_step import HOSTED, N, _commands, _host, _state, resolved  # noqa: F401


def _switch(host, i, at_step, kp):
    from lss_core.control.registry import create_law

    node = host.hosted[i][1]
    ok, at, _ = node.laws.request(create_law("pd_consensus", {"middle.kp": kp}), at_step, node.sync.answered + 1, True)
    assert ok, (i, at_step)
    return at


def test_a_steady_step_is_reused_only_while_nothing_changed_and_equals_the_per_node_path(resolved):  # noqa: F811
    import rclpy

    from lss_core.auth import NO_MAC
    from lss_ros import wire

    rclpy.init()
    hosts = []
    try:
        hosts = [_host(resolved, "vec", True), _host(resolved, "per", False)]
        vec = hosts[0]._vectorized
        for host in hosts:
            host._on_state(_state(resolved, N))
        rng = np.random.default_rng(11)
        laws, law_index = wire.law_table([""] * N)
        steady_at, inputs = [], {}
        for k in (0, 1, 2, 3, 4, 5, 5, 6, 7, 8, 9, 10):
            if k == 4:  # while steady: controller 6 switches from step 6 on
                assert [_switch(h, 6, 6, 40.0) for h in hosts] == [6, 6]
            if k == 7:  # controller 3 switches from the next step it computes (at_step 0)
                assert [_switch(h, 3, 0, 55.0) for h in hosts] == [7, 7]
            if k == 9:  # the same stage's state again: a look at every node, then steady again
                for host in hosts:
                    host._on_state(_state(resolved, N))
            y, ydot = rng.normal(0, 1e-3, N), rng.normal(0, 1e-2, N)
            inputs.setdefault(k, (y, ydot))  # a repeated step is answered from its first copy
            p = wire.PlantStep(
                round(k * 1e7), k, N, tuple(y), tuple(ydot), tuple(y), (0.0,) * N, laws, law_index, NO_MAC
            )
            before = vec.steady_steps
            for host in hosts:
                host._on_plant_step(p)
            if vec.steady_steps > before:
                steady_at.append(k)
        # Steady: after a full look at every node with no switch pending; not while one is pending, not for
        # the repeated step 5 (nor the step after it, which looks again), not right after a state.
        assert steady_at == [1, 2, 3, 8, 10]
        got, want = _commands(hosts[0]), _commands(hosts[1])
        assert sorted(got) == sorted(want) == sorted((i, s) for s in range(11) for i in HOSTED)
        for key in want:
            assert got[key][1] == want[key][1]
            assert math.copysign(1, got[key][0]) == math.copysign(1, want[key][0])
            assert got[key][0].hex() == want[key][0].hex(), f"controller, step {key}: {got[key]} != {want[key]}"
        # The switches took effect where asked: Eq. 23 by hand (gains of Eq. 24, kd 5 of a middle), controller 6
        # with kp 40 from step 6 on, controller 3 with kp 55 from step 7 on, kp 100 before.
        for i, first, kp in ((6, 6, 40.0), (3, 7, 55.0)):
            for k in (first - 1, first, first + 1):
                y, ydot = inputs[k]
                u = (kp if k >= first else 100.0) * y[i - 1] + 5.0 * ydot[i - 1]
                for j in (i - 1, i + 1):
                    u += 10.0 * (y[i - 1] - y[j - 1]) + 1.0 * (ydot[i - 1] - ydot[j - 1])
                assert got[(i, k)][0] == pytest.approx(u, rel=1e-12, abs=1e-15), (i, k)
    finally:
        for host in hosts:
            host.on_shutdown()
            host.destroy_node()
        rclpy.try_shutdown()
