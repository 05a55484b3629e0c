"""lss_ros.authentic_reader: every waiting sample is taken and checked; forged ones never displace the real one."""

import os
from types import SimpleNamespace

from lss_core.auth import NO_MAC, RunKey, Signer
from lss_ros import message_auth, wire
from lss_ros.authentic_reader import AuthenticReader, RejectionLog, plant_step_check
from lss_ros.ros_graph import qos_profiles

SIGNER = Signer(RunKey.generate())


def _step(k: int, y: float = 0.01, mac=None) -> bytes:
    p = wire.PlantStep(k * 10_000_000, k, 2, (y, y), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), ("",), (0, 0), NO_MAC)
    p = message_auth.signed(SIGNER, p)
    return wire.encode_plant_step(p if mac is None else p._replace(mac=mac))


class _Handle:
    def __init__(self, waiting):
        self.waiting = waiting

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def take_message(self, msg_type, raw):
        assert raw
        return (self.waiting.pop(0), {}) if self.waiting else None


class _Node:
    """A node whose one subscription has ``waiting`` samples in its history after the one delivered."""

    def __init__(self):
        self.waiting, self.warnings = [], []

    def get_logger(self):
        return SimpleNamespace(warning=self.warnings.append)

    def create_subscription(self, msg_type, topic, callback, qos, raw=False):
        assert raw and qos.history == qos_profiles()["plant_step_reader"].history
        self.callback = callback
        return SimpleNamespace(handle=_Handle(self.waiting))


def _reader(node, newest=None):
    got, refused = [], []
    reader = AuthenticReader(
        node,
        object,
        "/lss/plant/step",
        qos_profiles()["plant_step_reader"],
        plant_step_check(SIGNER),
        got.append,
        "plant step",
        newest=newest,
        on_refused=refused.append,
    )
    return reader, got, refused


def test_the_reader_profiles_keep_all_or_5000_steps():
    """KEEP_ALL: a forged sample cannot push a real one out of the history before it is taken; the plant step's
    readers keep the newest 5000 (a full KEEP_ALL history refuses the real step too, and its repair loses
    each freed slot to a flood)."""
    from rclpy.qos import HistoryPolicy

    for name in ("lockstep_reader", "assembly_state_reader", "controller_hosts_reader"):
        assert qos_profiles()[name].history == HistoryPolicy.KEEP_ALL, name
    step = qos_profiles()["plant_step_reader"]
    assert step.history == HistoryPolicy.KEEP_LAST and step.depth == 5000


def test_forged_samples_around_the_real_one_are_dropped_and_counted():
    node = _Node()
    reader, got, refused = _reader(node)
    node.waiting += [_step(7), _step(7, y=1.0, mac=os.urandom(16)), b"\x00\x01garbage"]
    node.callback(_step(7, y=1.0, mac=os.urandom(16)))  # the forged one delivered first
    assert [(p.step, p.y) for p in got] == [(7, (0.01, 0.01))]
    assert refused == [3] and reader.rejected == 3 and not node.waiting
    assert len(node.warnings) == 1 and "/lss/plant/step" in node.warnings[0]


def test_newest_hands_on_only_the_newest_authentic_step_of_those_waiting():
    """A controller that joins late answers the newest step, not every step the latched topic replays."""
    node = _Node()
    _, got, _ = _reader(node, newest=lambda p: p.step)
    node.waiting += [_step(k) for k in range(1, 50)] + [_step(99, mac=os.urandom(16))]
    node.callback(_step(0))
    assert [p.step for p in got] == [49]


def test_without_newest_every_authentic_sample_is_handed_on_in_order():
    node = _Node()
    _, got, _ = _reader(node)
    node.waiting += [_step(1), _step(2, mac=os.urandom(16)), _step(3)]
    node.callback(_step(0))
    assert [p.step for p in got] == [0, 1, 3]


def test_a_flood_of_refusals_logs_one_line_per_period():
    lines, clock = [], [0.0]
    log = RejectionLog(SimpleNamespace(warning=lines.append), "plant step", period=10.0, clock=lambda: clock[0])
    for i in range(10_000):
        clock[0] = i * 1e-4  # 10,000 msg/s for 1 s
        log.refused()
    assert len(lines) == 1 and log.count == 10_000
    clock[0] = 10.5
    log.refused()
    assert len(lines) == 2 and "10000 more" in lines[1] and "10001 in all" in lines[1]


def test_a_flooded_readers_callback_takes_the_plant_step_waiting_in_another_reader_first():
    """The EventsExecutor calls back in arrival order: a plant step behind thousands of forged states waited for
    all their callbacks (a flood from before the run timed controllers out, 0 of 2 tries clean in each
    deployment). A reader with ``first`` takes those readers' waiting samples before its own."""
    step_node, flooded_node = _Node(), _Node()
    steps, _, _ = _reader(step_node, newest=lambda p: p.step)
    flooded, _, forged_refused = _reader(flooded_node)
    flooded.first.append(steps)
    order = []
    steps.deliver = lambda p: order.append(("step", p.step))
    flooded.deliver = lambda p: order.append(("other", p.step))
    step_node.waiting += [_step(41), _step(42)]  # came while the flooded reader's callbacks queued
    flooded_node.waiting += [_step(9, mac=os.urandom(16)) for _ in range(5)]
    flooded_node.callback(_step(9, mac=os.urandom(16)))
    assert order == [("step", 42)] and not step_node.waiting  # the newest step, before the flood's samples
    assert forged_refused == [6]
    step_node.callback(_step(43))  # the step reader's own callbacks go on as before
    assert order == [("step", 42), ("step", 43)]
