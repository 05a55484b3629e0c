"""A controller host computes a plant step's commands in one vectorized call per law, bit for bit what each
hosted node computes on its own (issue 23 item 3), with a law switch of one controller in the middle."""

import math

import numpy as np
import pytest
from rclpy.parameter import Parameter

from lss_core.auth import KEY_FILE_ENV, NO_MAC, RunKey
from lss_core.database import open_database
from lss_core.plan import parse_plan
from lss_core.resolved_plan import write_resolved_plan

N = 9  # substructures of the plan; the host holds 2..8 (a first, middles and a last neighbour outside)
HOSTED = range(2, N + 1)


@pytest.fixture()
def resolved(tmp_path, isolated_db, monkeypatch):
    monkeypatch.setenv(KEY_FILE_ENV, str(RunKey.generate().write(tmp_path / "run.key")))
    open_database(isolated_db, create=True)
    plan = {
        "plan": {
            "name": "nine",
            "t_end": 1.0,
            "stages": [{"type": "truss_bay13", "start": 0.0}] * N,
            "controller": {"enabled": True, "law": "pd_consensus", "gains": {"last": {"kd": 7.5}}},
        }
    }
    return write_resolved_plan(parse_plan(plan, "nine.yaml"), tmp_path)


class Capture:
    def __init__(self):
        self.data = []

    def publish(self, data):
        self.data.append(data)


def _host(resolved, name, vectorized):
    from controller_nodes.host import ControllerHost

    host = ControllerHost(node_name=name, parameter_overrides=[Parameter("substructures", value="2-9")])
    host.vectorized = vectorized
    host.batcher.publisher = Capture()
    for uid, i in enumerate(HOSTED, start=1):
        params = [
            Parameter("substructure", value=i),
            Parameter("plan_file", value=str(resolved.path)),
            Parameter("plan_hash", value=resolved.sha256),
        ]
        host.to_create.append((i, uid, f"controller_{i}_{name}", "/lss", params))
    host.poll()
    return host


def _state(resolved, stage):
    from lss_msgs.msg import AssemblyState, SubstructureInfo

    msg = AssemblyState(stage=stage, plan="nine", plan_hash=resolved.sha256)
    for i in range(1, stage + 1):
        info = SubstructureInfo(index=i, type_name="truss_bay13")
        info.neighbours = [j for j in (i - 1, i + 1) if 1 <= j <= stage]
        msg.substructures.append(info)
    return msg


def _commands(host):
    from lss_ros import wire

    out = {}
    for data in host.batcher.publisher.data:
        for i, step, u, law in wire.decode_command_batch(data).commands():
            assert (i, step) not in out, f"controller {i} answered step {step} twice"
            out[(i, step)] = (u, law)
    return out


def test_the_vectorized_step_equals_each_node_computing_alone_bit_for_bit(resolved):
    import rclpy

    from lss_ros import wire

    rclpy.init()
    hosts = []
    try:
        hosts = [_host(resolved, "vec", True), _host(resolved, "per", False)]
        for host in hosts:
            host._on_state(_state(resolved, N))
            # controller 5 switches to other gains from step 3 (a law of its own from then on)
            from lss_core.control.registry import create_law

            node = host.hosted[5][1]
            ok, at, _ = node.laws.request(create_law("pd_consensus", {"middle.kp": 40.0}), 3, 0, True)
            assert ok and at == 3
        rng = np.random.default_rng(7)
        laws, law_index = wire.law_table([""] * N)
        for k in range(6):
            y, ydot = rng.normal(0, 1e-3, N), rng.normal(0, 1e-2, N)
            p = wire.PlantStep(
                round(k * 1e7), k, N, tuple(y), tuple(ydot), tuple(y), (0.0,) * N, laws, law_index, NO_MAC
            )
            for host in hosts:
                host._on_plant_step(p)
            vec, per = _commands(hosts[0]), _commands(hosts[1])
            assert sorted(vec) == sorted(per) == sorted((i, s) for s in range(k + 1) for i in HOSTED)
            for key in per:
                assert vec[key][1] == per[key][1]
                assert math.copysign(1, vec[key][0]) == math.copysign(1, per[key][0])
                assert vec[key][0].hex() == per[key][0].hex(), f"controller, step {key}: {vec[key]} != {per[key]}"
            # Eq. 23 by hand (gains of Eq. 24) for middle controllers 4 and 5 (kp 40 from step 3 on) and the last
            for i, kp, kd in ((4, 100.0, 5.0), (5, 40.0 if k >= 3 else 100.0, 5.0), (N, 100.0, 7.5)):
                u = kp * y[i - 1] + kd * ydot[i - 1]
                for j in (i - 1, i + 1):
                    if j <= N:
                        u += 10.0 * (y[i - 1] - y[j - 1]) + 1.0 * (ydot[i - 1] - ydot[j - 1])
                assert vec[(i, k)][0] == pytest.approx(u, rel=1e-12, abs=1e-15), (i, k)
    finally:
        for host in hosts:
            host.on_shutdown()
            host.destroy_node()
        rclpy.try_shutdown()
