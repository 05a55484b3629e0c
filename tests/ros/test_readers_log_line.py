"""The manager's line on the run's readers names per-substructure topics by index ranges (issue 23 item 6)."""

from __future__ import annotations

from lss_ros import ros_graph
from sim_node.run_readers import topics_text


def test_a_thousand_substructures_take_one_entry_per_kind():
    topics = [ros_graph.CLOCK_TOPIC, ros_graph.PLANT_STEP_TOPIC]
    for i in range(1, 1001):
        topics += [ros_graph.measurement_topic(i), ros_graph.control_topic(i)]
    text = topics_text(topics)
    assert text == (
        f"{ros_graph.CLOCK_TOPIC}, {ros_graph.PLANT_STEP_TOPIC}, "
        "/lss/substructure_{1-1000}/measurement, /lss/substructure_{1-1000}/control"
    )
    assert len(text) < 200


def test_gaps_and_a_single_topic_are_kept():
    topics = [ros_graph.measurement_topic(i) for i in (1, 2, 3, 5, 9)] + [ros_graph.control_topic(4)]
    assert topics_text(topics) == "/lss/substructure_{1-3,5,9}/measurement, /lss/substructure_4/control"
    assert ros_graph.measurement_topic(4) == "/lss/substructure_4/measurement"  # the form the entries stand for
