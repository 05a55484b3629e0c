"""The live 3-D view: marker data (ROS-free) and the MarkerArray built from a simulator."""

from __future__ import annotations

import numpy as np
import pytest

from lss_core.dynamics.simulation import StructureSimulator
from lss_core.visualization import (
    ACTUATOR_NAMESPACE,
    FRAME_ID,
    LINE_LIST,
    LINE_WIDTH,
    PALETTE,
    SPHERE_LIST,
    TrussView,
    node_displacements,
    substructure_color,
)


def _simulator(model, n, method="mdma", steps=0):
    sim = StructureSimulator(model, 0.01, 0.9, method=method)
    for _ in range(n - 1):
        sim.append(model)
    forces = np.zeros((n, 2))
    forces[:, 1] = 2.0  # N on every tip
    for _ in range(steps):
        sim.step(forces)
    return sim


def _expected_undeformed(model, n):
    """Rod end points straight from the model: local coordinates shifted by s * length along x."""
    out = []
    for s in range(n):
        xyz = np.array(model.node_xyz, dtype=float)
        xyz[:, 0] += s * model.length
        out.append(xyz[np.asarray(model.rods)].reshape(-1, 3))
    return out


@pytest.mark.parametrize("method", ["mdma", "tdma"])
def test_undeformed_points_are_the_rod_ends(truss_bay13, method):
    n = 3
    sim = _simulator(truss_bay13, n, method)
    view = TrussView.from_simulator(sim)
    markers = view.markers(np.zeros(3 * view.n_nodes), 100.0)
    lines = [m for m in markers if m.type == LINE_LIST]
    assert [m.ns for m in lines] == [f"substructure_{i}" for i in range(1, n + 1)]
    assert [m.id for m in lines] == list(range(1, n + 1))
    for m, expected in zip(lines, _expected_undeformed(truss_bay13, n)):
        assert m.points.shape == (2 * truss_bay13.rods.shape[0], 3)  # two points per rod
        np.testing.assert_allclose(m.points, expected, rtol=0, atol=1e-12)
        assert m.scale[0] == LINE_WIDTH
    (spheres,) = [m for m in markers if m.type == SPHERE_LIST]
    assert spheres.ns == ACTUATOR_NAMESPACE and spheres.points.shape == (n, 3)
    act = list(truss_bay13.frames["actuator"])
    centroid = np.array(truss_bay13.node_xyz)[act].mean(axis=0)
    np.testing.assert_allclose(
        spheres.points, centroid + np.outer(np.arange(n) * truss_bay13.length, [1, 0, 0]), atol=1e-12
    )


def test_known_displacement_moves_points_by_factor_times_u(truss_bay13):
    n = 2
    sim = _simulator(truss_bay13, n)
    view = TrussView.from_simulator(sim)
    rng = np.random.default_rng(7)
    u = rng.standard_normal((view.n_nodes, 3)) * 1e-3
    factor = 250.0
    before = view.markers(np.zeros_like(u), factor)
    after = view.markers(u.ravel(), factor)
    for s, (m0, m1) in enumerate(zip(before[:n], after[:n])):
        rods = view.segments[s]
        np.testing.assert_allclose(m1.points - m0.points, factor * u[rods], rtol=1e-12, atol=1e-15)
    act = [view.actuators[s] for s in range(n)]
    np.testing.assert_allclose(
        after[-1].points - before[-1].points,
        np.array([factor * u[a].mean(axis=0) for a in act]),
        rtol=1e-12,
        atol=1e-15,
    )
    # A rigid translation moves every point by exactly factor * t.
    t = np.array([1e-3, -2e-3, 5e-4])
    moved = view.markers(np.tile(t, (view.n_nodes, 1)), factor)
    for m0, m1 in zip(before, moved):
        np.testing.assert_allclose(m1.points - m0.points, np.broadcast_to(factor * t, m0.points.shape), atol=1e-12)
    with pytest.raises(ValueError, match="entries"):
        view.markers(np.zeros(3 * view.n_nodes - 3), factor)


def test_mdma_and_tdma_views_agree_after_steps(truss_bay13):
    """The same loaded run shows the same deformed shape in both models (shared interface nodes)."""
    a = _simulator(truss_bay13, 2, "mdma", steps=30)
    b = _simulator(truss_bay13, 2, "tdma", steps=30)
    ma = TrussView.from_simulator(a).markers(node_displacements(a), 100.0)
    mb = TrussView.from_simulator(b).markers(node_displacements(b), 100.0)
    scale = max(np.abs(node_displacements(a)).max(), 1e-12) * 100.0
    assert scale > 1e-3  # the load did deform it
    for x, y in zip(ma, mb):
        assert x.ns == y.ns and x.points.shape == y.points.shape
        np.testing.assert_allclose(x.points, y.points, rtol=0, atol=1e-6 * scale)


def test_colours_distinct():
    colours = [substructure_color(i) for i in range(1, 19)]
    assert len(set(colours)) == 18
    assert all(len(c) == 4 and all(0.0 <= v <= 1.0 for v in c) and c[3] == 1.0 for c in colours)
    assert substructure_color(len(PALETTE) + 1) == substructure_color(1)  # cycles


@pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")  # lark, imported by the ROS message packages
def test_marker_array_builds_and_serializes(truss_bay13):
    vm = pytest.importorskip("sim_node.visualization_markers")
    from builtin_interfaces.msg import Time
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import Marker, MarkerArray

    n = 3
    sim = _simulator(truss_bay13, n, steps=20)
    stamp = Time(sec=12, nanosec=340_000_000)
    array = vm.truss_marker_array(sim, 100.0, stamp)
    assert isinstance(array, MarkerArray) and len(array.markers) == n + 1
    view = vm.view_of(sim)
    expected = view.markers(node_displacements(sim), 100.0)
    for m, d in zip(array.markers, expected):
        assert m.header.frame_id == FRAME_ID and (m.header.stamp.sec, m.header.stamp.nanosec) == (12, 340_000_000)
        assert (m.ns, m.id, m.action) == (d.ns, d.id, Marker.ADD)
        assert m.pose.orientation.w == 1.0
        np.testing.assert_array_equal([[p.x, p.y, p.z] for p in m.points], d.points)
    lines, spheres = array.markers[:n], array.markers[n]
    assert all(m.type == Marker.LINE_LIST and m.scale.x == LINE_WIDTH for m in lines)
    assert [len(m.points) for m in lines] == [2 * truss_bay13.rods.shape[0]] * n
    assert len({(m.color.r, m.color.g, m.color.b) for m in lines}) == n
    assert spheres.type == Marker.SPHERE_LIST and spheres.ns == "actuators" and len(spheres.points) == n
    assert len(spheres.colors) == n

    # The serialized fast path is the same message.
    raw = vm.truss_marker_array_cdr(sim, 100.0, stamp)
    assert deserialize_message(raw, MarkerArray) == deserialize_message(serialize_message(array), MarkerArray)
    assert len(raw) == len(serialize_message(array))

    # The view is cached per stage and rebuilt after an append.
    assert vm.view_of(sim) is view
    sim.append(truss_bay13)
    assert vm.view_of(sim) is not view and len(vm.truss_marker_array(sim, 1.0).markers) == n + 2
