"""Panels in the live view (lss_core.visualization, sim_node.visualization_markers)."""

import numpy as np
import pytest

from lss_core.dynamics.simulation import StructureSimulator
from lss_core.visualization import LINE_LIST, TRIANGLE_LIST, TrussView, node_displacements


def simulator(models, method, steps=30):
    sim = StructureSimulator(models[0], 0.01, 0.9, "consistent", method)
    for m in models[1:]:
        sim.append(m)
    for _ in range(steps):
        f = np.zeros((sim.n_present, 2))
        f[-1, 1] = 2.0
        sim.step(f)
    return sim


def test_a_panel_is_drawn_as_its_mesh_and_surface_deflected_by_w(truss_bay13, panel_2x1):
    sim = simulator([truss_bay13, panel_2x1, panel_2x1], "mdma", steps=0)
    view = TrussView.from_simulator(sim)
    u = np.zeros((view.n_nodes, 3))
    panel_nodes = np.arange(56, 56 + 90)
    u[panel_nodes, 0] = 0.001  # w
    u[panel_nodes, 2] = 0.5  # θy: a rotation, not a translation
    markers = {(m.ns, m.type): m for m in view.markers(u, exaggeration=100.0)}
    mesh = markers[("substructure_2", LINE_LIST)]
    assert mesh.points.shape == (2 * (8 * 5 + 4 * 9), 3)  # each mesh edge of the 8 x 4 panel once
    surface = markers[("panel_2", TRIANGLE_LIST)]
    assert surface.points.shape == (3 * 2 * 32, 3) and surface.color[3] < 1.0
    np.testing.assert_allclose(surface.points[:, 2], 0.1)  # z = 100 * w, θ does not move the point
    assert ("panel_1", TRIANGLE_LIST) not in markers  # the truss has no surface
    x = surface.points[:, 0]
    assert x.min() == pytest.approx(19.5) and x.max() == pytest.approx(21.5)


def test_mdma_and_tdma_views_agree(truss_bay13, panel_2x1):
    models = [truss_bay13, panel_2x1, panel_2x1]
    views = []
    for method in ("mdma", "tdma"):
        sim = simulator(models, method)
        views.append(TrussView.from_simulator(sim).markers(node_displacements(sim), 100.0))
    scale = max(np.abs(m.points).max() for m in views[0])
    for a, b in zip(*views):
        assert (a.ns, a.type) == (b.ns, b.type)
        np.testing.assert_allclose(a.points, b.points, rtol=0, atol=1e-9 * scale)


@pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")
def test_panel_markers_serialize_as_the_message(panel_2x1):
    vm = pytest.importorskip("sim_node.visualization_markers")
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import Marker, MarkerArray

    sim = simulator([panel_2x1, panel_2x1], "mdma")
    array = vm.truss_marker_array(sim, 100.0)
    assert Marker.TRIANGLE_LIST in [m.type for m in array.markers]
    raw = vm.truss_marker_array_cdr(sim, 100.0)
    assert deserialize_message(raw, MarkerArray) == deserialize_message(serialize_message(array), MarkerArray)
    assert len(raw) == len(serialize_message(array))
