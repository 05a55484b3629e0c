"""Mode shapes: the modes of the constrained structure, drawn and published as markers."""

import os
import subprocess
import sys
import threading

import numpy as np
import pytest

from lss_core.dynamics.assembly import build_structure
from lss_core.dynamics.modal import natural_frequencies
from lss_core.linear.mode_shapes import stage_mode_shapes
from lss_core.plan import load_plan


@pytest.mark.parametrize(("plan_name", "stage"), [("c5", 2), ("sps_segment", 4)])
def test_mode_shapes_are_the_constrained_modes(db, plan_name, stage):
    plan = load_plan(plan_name, sequences=db.sequence)
    models = [db.load_model(s.type_name) for s in plan.stages[:stage]]
    shapes = stage_mode_shapes(models, 4)
    np.testing.assert_allclose(shapes.frequencies_hz, natural_frequencies(models, 4), rtol=1e-8)
    structure = build_structure(models)
    phi = shapes.dof_shapes.reshape(4, -1).T  # (n_dof, 4)
    assert np.abs(structure.constraint_matrix() @ phi).max() < 1e-12 * np.abs(phi).max()  # Φ φ = 0
    gram = phi.T @ (structure.mass_matrix() @ phi)
    assert np.abs(gram - np.diag(np.diag(gram))).max() < 1e-9 * np.diag(gram).max()  # M-orthogonal
    assert np.isclose(np.abs(shapes.shapes).max(axis=(1, 2)), 1.0).all()


def test_the_first_mode_of_a_cantilever_truss_grows_along_it(db):
    shapes = stage_mode_shapes([db.load_model("truss_bay13")] * 3, 1)
    x = shapes.view.node_xyz[:, 0]
    lateral = np.abs(shapes.shapes[0][:, 1:]).max(axis=1)  # bending in y or z (a double pair)
    order = np.argsort(x)
    assert lateral[order][0] < 1e-12 and np.all(np.diff(np.maximum.accumulate(lateral[order])) >= 0)
    assert lateral[x == x.max()].min() > 0.9


def test_lss_modes_shapes_draws_every_mode_of_every_stage(db, tmp_path, capsys):
    from lss_cli.main import main

    out = tmp_path / "shapes"
    args = ["modes", "--plan", "solar_wing6", "--stages", "1,2", "--count", "2", "--shapes", "--out", str(out)]
    assert main([*args, "--database", str(db.path)]) == 0
    assert "4 figures" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == [
        "mode01_stage0001.png",
        "mode01_stage0002.png",
        "mode02_stage0001.png",
        "mode02_stage0002.png",
    ]


def test_view_mode_publishes_the_animated_mode_as_markers(db, tmp_path):
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from visualization_msgs.msg import MarkerArray

    from lss_cli.view_mode import MODE_SHAPE_TOPIC
    from lss_ros.ros_graph import qos_profiles

    domain = int(os.environ["ROS_DOMAIN_ID"])
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("mode_listener", context=ctx)
    received, lock = [], threading.Condition()

    def on_markers(msg):
        with lock:
            received.append(msg)
            lock.notify_all()

    node.create_subscription(MarkerArray, MODE_SHAPE_TOPIC, on_markers, qos_profiles()["visualization"])
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    cmd = [sys.executable, "-m", "lss_cli.main", "view-mode", "--plan", "c5", "--stage", "2", "--mode", "1"]
    cmd += ["--amplitude", "2.0", "--period", "1.0", "--rate", "30", "--duration", "20", "--domain", str(domain)]
    proc = subprocess.Popen([*cmd, "--database", str(db.path)], stdout=subprocess.PIPE, text=True)
    try:
        with lock:
            assert lock.wait_for(lambda: len(received) >= 10, timeout=60), f"{len(received)} MarkerArrays"
    finally:
        proc.terminate()
        proc.wait(timeout=20)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    shapes = stage_mode_shapes([db.load_model("truss_bay13")] * 2, 1)
    undeformed = shapes.view.node_xyz[np.concatenate(shapes.view.segments)]
    peaks = []
    for msg in received:
        lines = [m for m in msg.markers if m.type == m.LINE_LIST]
        assert {m.header.frame_id for m in msg.markers} == {"lss"} and len(lines) == 2
        points = np.array([[p.x, p.y, p.z] for m in lines for p in m.points])
        assert points.shape == undeformed.shape
        peaks.append(np.abs(points - undeformed).max())
    assert max(peaks) <= 2.0 + 1e-9 and max(peaks) > 0.5  # the amplitude, animated
    assert min(peaks) < max(peaks) - 0.1
