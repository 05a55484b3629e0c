"""The manager's view of the run's readers (sim_node.run_readers): its log line names per-substructure topics by index
ranges (issue 23 item 6), and whom it waits for is up once it reads what it waits on."""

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


def _readers(subscriptions: dict):
    """RunReaders of a stand-in manager whose graph holds ``subscriptions`` ({node fqn: topics it reads})."""
    from types import SimpleNamespace

    from sim_node.run_readers import RunReaders

    def by_node(name, ns):
        fqn = f"{ns.rstrip('/')}/{name}"
        if fqn not in subscriptions:
            raise KeyError(fqn)  # as rclpy's NodeNameNonExistentError: not on the graph
        return [(t, ["some/Type"]) for t in subscriptions[fqn]]

    def by_topic(topic):
        return [
            SimpleNamespace(node_namespace=fqn.rpartition("/")[0] or "/", node_name=fqn.rpartition("/")[2])
            for fqn, topics in subscriptions.items()
            if topic in topics
        ]

    p = {
        "wait_for_recorder": False,
        "record_streams": False,
        "wait_for_readers": "/test_collector",
        "watchers": "/lss/lss_run_monitor",
    }
    node = SimpleNamespace(
        p=p, plan=None, get_subscriber_names_and_types_by_node=by_node, get_subscriptions_info_by_topic=by_topic
    )
    return RunReaders(node, None, lambda ack: None)


def test_a_watcher_is_up_once_it_reads_the_plants_status_and_a_reader_once_it_reads_the_state():
    """lss run's monitor (a watcher) reads /diagnostics and no assembly state (a flood of forged states cost it
    0.58 cores); a reader of the run (wait_for_readers) must read the state."""
    state, diagnostics = ros_graph.ASSEMBLY_STATE_TOPIC, ros_graph.DIAGNOSTICS_TOPIC
    collector = {"/test_collector": [state, diagnostics]}
    assert _readers({**collector, "/lss/lss_run_monitor": [diagnostics]}).read([state])
    assert not _readers({**collector, "/lss/lss_run_monitor": []}).read([state])  # its reader not there yet
    assert not _readers({"/test_collector": [diagnostics], "/lss/lss_run_monitor": [diagnostics]}).read([state])
    assert not _readers(collector).read([state])  # the watcher not on the graph
