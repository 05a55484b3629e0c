"""lss_ros.stream_writer: a volatile stream's first messages wait for the readers the run waits for."""

from types import SimpleNamespace

from lss_ros.ros_graph import qos_profiles
from lss_ros.stream_writer import StreamWriter

TOPIC = "/lss/substructure_1/control"


class _Graph:
    """A node whose graph shows ``readers`` on the topic, and a publisher that has matched ``matched``."""

    def __init__(self):
        self.readers, self.matched, self.sent, self.warnings = [], 0, [], []
        self.qos = self.qos_profile = qos_profiles()["control"]
        self.incompatible = []  # readers that ask for transient-local: they never match a volatile writer

    # node
    def get_subscriptions_info_by_topic(self, topic):
        assert topic == TOPIC
        latched = qos_profiles()["plant_step"]
        return [
            SimpleNamespace(
                node_namespace=ns, node_name=name, qos_profile=latched if name in self.incompatible else self.qos
            )
            for ns, name in self.readers
        ]

    def get_logger(self):
        return SimpleNamespace(warning=self.warnings.append)

    # publisher
    def get_subscription_count(self):
        return self.matched

    def publish(self, data):
        self.sent.append(data)


def test_a_reader_that_can_never_match_is_not_waited_for():
    g, clock = _Graph(), [0.0]
    w = _writer(g, clock, wait_for=("/lss/recorder",))
    g.readers, g.incompatible, g.matched = [("/lss", "recorder"), ("/x", "echo_latched")], ["echo_latched"], 1
    w.publish(b"0")
    assert w.is_open and g.sent == [b"0"]


def _writer(g, clock, wait_for=("/lss/plant", "/lss/recorder"), timeout=10.0):
    return StreamWriter(g, g, TOPIC, list(wait_for), timeout, clock=lambda: clock[0])


def test_first_messages_wait_until_every_named_reader_has_matched_then_go_out_in_order():
    g, clock = _Graph(), [0.0]
    w = _writer(g, clock)
    w.publish(b"0")
    g.readers, g.matched = [("/lss", "plant")], 1  # the plant reads, the recorder not yet
    w.publish(b"1")
    assert g.sent == [] and not w.is_open and w.read
    g.readers = [("/lss", "plant"), ("/lss", "recorder")]  # on the graph, not yet matched by this writer
    assert not w.poll() and g.sent == []
    g.matched = 2
    assert w.poll() and g.sent == [b"0", b"1"]
    w.publish(b"2")
    assert g.sent == [b"0", b"1", b"2"] and not g.warnings


def test_a_match_of_another_reader_does_not_count_for_a_named_one():
    """The writer's count covers every reader: the plant matched, the recorder only on the graph -> wait."""
    g, clock = _Graph(), [0.0]
    w = _writer(g, clock, wait_for=("/lss/recorder",))
    w.publish(b"0")
    g.readers, g.matched = [("/lss", "plant"), ("/lss", "recorder")], 1
    assert not w.poll() and g.sent == []
    g.matched = 2
    assert w.poll() and g.sent == [b"0"]


def test_after_the_timeout_the_queue_goes_out_with_a_warning():
    g, clock = _Graph(), [0.0]
    w = _writer(g, clock, timeout=2.0)
    w.publish(b"0")
    clock[0] = 1.9
    assert not w.poll()
    clock[0] = 2.1
    assert w.poll() and g.sent == [b"0"]
    assert len(g.warnings) == 1 and "/lss/recorder" in g.warnings[0]


def test_an_open_stream_that_nobody_reads_sends_nothing():
    g, clock = _Graph(), [0.0]
    w = _writer(g, clock, wait_for=())
    assert w.is_open and not w.read
    w.publish(b"0")
    g.matched = 1
    assert w.read
    w.publish(b"1")
    assert g.sent == [b"1"]


def test_a_named_reader_whose_only_reader_can_never_match_is_not_waited_for():
    """Issue 21 item 3: a rogue's transient-local writer made the recorder read controller 3's (volatile) control
    topic transient-local; the recorder was named in wait_for, so the controller's first command waited the
    whole startup timeout (30 s) for a match that never comes, and the plant lost controller 3."""
    g, clock = _Graph(), [0.0]
    w = _writer(g, clock, wait_for=("/lss/plant", "/lss/recorder"), timeout=30.0)
    g.readers, g.incompatible, g.matched = [("/lss", "plant"), ("/lss", "recorder")], ["recorder"], 1
    w.publish(b"0")
    assert w.is_open and g.sent == [b"0"]
    assert len(g.warnings) == 1 and "/lss/recorder" in g.warnings[0] and "never match" in g.warnings[0]


def test_a_named_reader_not_yet_on_the_graph_is_still_waited_for():
    g, clock = _Graph(), [0.0]
    w = _writer(g, clock, wait_for=("/lss/plant", "/lss/recorder"), timeout=30.0)
    g.readers, g.matched = [("/lss", "plant")], 1
    w.publish(b"0")
    assert not w.is_open and g.sent == []
