"""The lockstep step path's O(N) shortcuts (issue 23 item 3) give what the general paths give.

Each shortcut is compared with the general code it stands in for, written out here (not called from the
module under test), at the sizes of the kilometre runs: a law name written N times, the law table of one
law, the plant step's head read without its arrays, the gate's timeouts looked at all at once, a host's
contiguous batch taken in one slice.
"""

import copy
import random
import struct

import numpy as np
import pytest

from lss_core.auth import NO_MAC
from lss_core.lockstep.plant_gate import FLOOD_WAIT_FACTOR, LockstepGate
from lss_ros import wire
from lss_ros.cdr import ENCAPSULATION, _Writer


def _strings_one_by_one(prefix: bytes, texts) -> bytes:
    """A CDR string sequence after ``prefix``, string by string (count, then length, UTF-8, NUL, 4-aligned)."""
    out = bytearray(prefix)
    out += bytes(-(len(out) - len(ENCAPSULATION)) % 4)
    out += struct.pack("<I", len(texts))
    for text in texts:
        data = text.encode("utf-8")
        out += bytes(-(len(out) - len(ENCAPSULATION)) % 4)
        out += struct.pack("<I", len(data) + 1) + data + b"\0"
    return bytes(out)


@pytest.mark.parametrize("n", [5, 6, 150, 500])
@pytest.mark.parametrize("text", ["", "a", "pd", "abc", "pd_consensus", "ü" * 3])
@pytest.mark.parametrize("lead", [b"", b"x", b"xy", b"xyz"])
def test_one_law_name_n_times_is_written_as_string_by_string(n, text, lead):
    w = _Writer(ENCAPSULATION)
    w.out += lead
    w.strings([text] * n)
    assert bytes(w.out) == _strings_one_by_one(ENCAPSULATION + lead, [text] * n)


def test_a_batch_of_500_commands_of_one_law_deserializes_in_rclpy_as_it_was_built():
    from lss_msgs.msg import ControlCommandBatch
    from rclpy.serialization import deserialize_message

    n = 500
    u = tuple(np.random.default_rng(1).normal(size=n).tolist())
    batch = wire.CommandBatch(
        7, "/lss/controller_host_2", tuple(range(501, 1001)), tuple(range(501, 1001)), (9,) * n, u, ("pd",) * n, NO_MAC
    )
    data = wire.encode_command_batch(batch)
    m = deserialize_message(data, ControlCommandBatch)
    assert list(m.law) == ["pd"] * n and m.u.tolist() == list(u) and m.substructure.tolist() == list(range(501, 1001))
    assert wire.decode_command_batch(data) == batch


def _law_table_by_hand(names):
    laws, index = [], []
    for name in names:
        if name not in laws:
            laws.append(name)
        index.append(laws.index(name))
    return tuple(laws), tuple(index)


@pytest.mark.parametrize(
    "names", [["pd_consensus"] * 1000, [""] * 3, ["a"], ["a"] * 999 + ["timeout:hold_last"], ["b", "a", "b"], []]
)
def test_the_law_table_of_one_law_is_the_general_one(names):
    assert wire.law_table(names) == _law_table_by_hand(names)
    assert wire.law_table(tuple(names)) == _law_table_by_hand(names)


@pytest.mark.parametrize("n", [0, 1, 7, 1000])
@pytest.mark.parametrize("step", [0, 12, 2**40 + 3])
def test_a_plant_steps_head_is_its_step_and_stage(n, step):
    p = wire.PlantStep(10_000_000, step, n, (0.5,) * n, (1.5,) * n, (2.5,) * n, (-1.0,) * n, ("pd",), (0,) * n, NO_MAC)
    data = wire.encode_plant_step(p)
    assert wire.plant_step_head(data) == (step, n)
    assert wire.plant_step_head(data + b"\0\0") == (step, n)  # Fast DDS's padding to 4 bytes


def test_a_plant_step_with_a_frame_id_or_that_is_not_one_is_read_by_the_decoder():
    from lss_msgs.msg import PlantStep
    from rclpy.serialization import serialize_message

    msg = PlantStep()
    msg.header.frame_id = "lss"
    msg.step, msg.stage = 44, 2
    msg.y = msg.ydot = msg.tip_z = msg.u_applied = [0.25, 0.5]
    msg.laws, msg.law_index = ["pd"], [0, 0]
    assert wire.plant_step_head(serialize_message(msg)) == (44, 2)
    with pytest.raises(wire.DecodeError):
        wire.plant_step_head(b"\x00\x01\x00\x00\x01")


def _expire_one_by_one(g: LockstepGate, now: float) -> list:
    """The timeouts of ``g`` at ``now``, each missing command's limit found on its own (the gate's rule)."""
    waited = now - g.opened_at
    quiet = now - max(g.opened_at, g.last_rejected)
    out = []
    for idx in np.flatnonzero(~g.have):
        if g.lost[idx] and not g.rejoining[idx]:
            limit = 0.0
        elif g.answered_once[idx] or g.gone[idx]:
            limit = g.command_timeout
        else:
            limit = g.startup_timeout
        if quiet < limit and waited < FLOOD_WAIT_FACTOR * limit:
            continue
        out.append((int(idx) + 1, not bool(g.lost[idx])))
        if g.policy == "abort":
            return out
    return out


@pytest.mark.parametrize("policy", ["hold_last", "zero", "abort"])
@pytest.mark.parametrize("seed", range(6))
def test_the_gates_timeouts_looked_at_at_once_are_those_of_each_command_on_its_own(policy, seed):
    rng = random.Random(seed)
    n = 300
    g = LockstepGate(policy, 1.0, 30.0, 1, True, True, False, 5.0)
    for _ in range(n):
        g.add_substructure()
    g.u_last[:] = np.arange(n) * 0.01
    g.open_step(4, 100.0)
    for idx in range(n):
        g.have[idx] = rng.random() < 0.3
        g.answered_once[idx] = rng.random() < 0.6
        g.lost[idx] = rng.random() < 0.2
        g.rejoining[idx] = rng.random() < 0.3
        g.gone[idx] = rng.random() < 0.1
    g.last_rejected = rng.choice([-np.inf, 100.5, 130.0])
    for now in (100.0, 100.5, 101.2, 131.0, 500.0):
        expected = _expire_one_by_one(g, now)
        before = copy.deepcopy(g)
        events = g.expire(now)
        assert [(e.substructure, e.newly_lost) for e in events] == expected
        for e in events:
            i = e.substructure - 1
            if policy == "abort":
                assert g.have[i] == before.have[i]
            else:
                assert g.have[i] and g.lost[i] and g.law[i] == f"timeout:{policy}"
                assert g.u[i] == (before.u_last[i] if policy == "hold_last" else 0.0)
        if policy == "abort":
            assert (g.have == before.have).all() and g.law == before.law


@pytest.mark.parametrize("rows", [range(0, 150), range(150, 300), range(299, 300), [5, 3, 4], [0, 2, 1, 3]])
def test_a_batch_contiguous_or_not_leaves_each_substructures_law_as_one_by_one(rows):
    def gate():
        g = LockstepGate("hold_last", 1.0, 30.0, 1, True, True, False, 5.0)
        for _ in range(300):
            g.add_substructure()
        g.open_step(2, 1.0)
        return g

    one, many = gate(), gate()
    subs = [r + 1 for r in rows]
    laws = [f"law{r % 3}" for r in rows]
    u = [0.001 * r for r in rows]
    for i, law, ui in zip(subs, laws, u):
        one.offer_command(i, i, 2, ui, True, 1.5, law)
    many.offer_batch(subs, [2] * len(subs), u, laws, 1.5)
    assert many.law == one.law and len(many.law) == 300
    assert many.u.tolist() == one.u.tolist() and many.have.tolist() == one.have.tolist()


class _Capture:
    def __init__(self):
        self.sent = []

    def publish(self, data):
        self.sent.append(data)


@pytest.mark.parametrize("signed", [False, True])
def test_a_hosts_commands_sent_as_columns_make_the_batch_of_each_sent_alone(signed):
    from lss_core.auth import RunKey, Signer
    from lss_ros.command_paths import CommandBatcher

    signer = Signer(RunKey(bytes(range(32))), "0123456789abcdef0123456789abcdef") if signed else Signer(None)
    hosted = list(range(1, 301))
    rng = np.random.default_rng(3)
    groups = [(list(range(1, 121)), "pd"), (list(range(121, 122)), "pd_consensus"), (list(range(122, 301)), "pd")]
    us = [rng.normal(size=len(g)).tolist() for g, _ in groups]
    one, many = _Capture(), _Capture()
    a = CommandBatcher(one, "/lss/controller_host_1", lambda: hosted, signer)
    b = CommandBatcher(many, "/lss/controller_host_1", lambda: hosted, signer)
    with a.one_batch():
        for (subs, law), u in zip(groups, us):
            for i, ui in zip(subs, u):
                a.send(wire.Command(5_000_000, i, 17, ui, law, NO_MAC))
    with b.one_batch():
        b.send(wire.Command(5_000_000, 1, 17, us[0][0], "pd", NO_MAC))
        b.send_many(5_000_000, groups[0][0][1:], 17, us[0][1:], "pd")
        for (subs, law), u in zip(groups[1:], us[1:]):
            b.send_many(5_000_000, subs, 17, u, law)
    assert len(one.sent) == len(many.sent) == 1 and one.sent == many.sent
    b.send_many(5_000_000, [4, 5], 18, [0.5, -0.5], "pd")  # outside a dispatch: a batch of its own
    got = wire.decode_command_batch(many.sent[-1])
    assert (got.substructure, got.step, got.u, got.law) == ((4, 5), (18, 18), (0.5, -0.5), ("pd", "pd"))


@pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")  # lark, imported by the ROS message packages
def test_a_view_of_40_substructures_serializes_as_rclpy_serializes_its_message():
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray

    import sim_node.visualization_markers as vm
    from lss_core.database import open_database
    from lss_core.dynamics.simulation import StructureSimulator

    model = open_database(None, create=True, readonly=True).load_model("truss_bay13")
    sim = StructureSimulator(model, 0.01, 0.9)
    for _ in range(39):
        sim.append(model)
    sim.step(np.random.default_rng(4).normal(size=(40, 2)))
    for stamp in (None, 12_340_000_000):
        raw = vm.truss_marker_array_cdr(sim, 100.0, stamp)
        ref = serialize_message(vm.truss_marker_array(sim, 100.0, stamp))  # (its padding bytes are not zeroed)
        assert len(raw) == len(ref) and deserialize_message(raw, MarkerArray) == deserialize_message(ref, MarkerArray)
        assert raw == vm.marker_array_cdr_field_by_field(
            vm.view_of(sim).markers(vm.node_displacements(sim), 100.0), stamp
        )


@pytest.mark.parametrize(
    "view_bytes, expected",
    [(155_613, 10), (400_000, 10), (400_001, 20), (2_589_837, 70), (8_632_237, 220)],
)
def test_a_large_view_is_published_on_every_kth_step_of_the_grid(view_bytes, expected):
    from sim_node.plant_node import view_stride

    # 10 Hz of simulation time at h = 0.01 s (every 10 steps), at most 4 MB of view per simulated second
    assert view_stride(view_bytes, 10, 0.01, 4_000_000.0) == expected
    assert view_stride(view_bytes, 10, 0.01, 0.0) == 10


def _samples():
    n = 1000
    return [
        wire.PlantStep(
            10_000_000, 1, n, (0.5,) * n, (1.5,) * n, (2.5,) * n, (-1.0,) * n, ("pd", ""), (0,) * 999 + (1,), MAC_A
        ),
        wire.CommandBatch(
            7, "/lss/controller_host_1", (1, 2, 3), (1, 2, 3), (4, 4, 4), (0.5, 0.25, 1.0), ("pd",) * 3, MAC_A
        ),
        wire.Command(7_500_000_000, 3, 2**33 + 1, -1.25e-3, "pd_consensus", MAC_A),
        wire.Ack(5, 17, False, MAC_A),
        wire.Measurement(12_000_000_345, 4, 2, 2**40 + 7, 1.5e-3, -2.0, 3.25, 1e-9, MAC_A),
    ]


MAC_A = bytes(range(100, 116))


@pytest.mark.parametrize("which", range(5))
@pytest.mark.parametrize("padding", [0, 1, 2, 3])
def test_what_a_mac_covers_read_from_the_bytes_is_what_the_fields_give(which, padding):
    fields = _samples()[which]
    data = wire.CODECS[type(fields)].encode(fields) + bytes(padding)
    decoded = wire.CODECS[type(fields)].decode(data)
    assert wire.signed_bytes_in(decoded, data) == wire.signed_bytes(fields)
    assert wire.encoded_with_mac(fields, wire.signed_bytes(fields), fields.mac) == data[: len(data) - padding]
    # Bytes that do not end in the MAC and zeros: not read from them (the fields' own encoding is used).
    assert wire.signed_bytes_in(decoded, data + b"\x01") is None
    assert wire.signed_bytes_in(decoded._replace(mac=bytes(16)), data) is None


def _delivery(with_batches: bool):
    from lss_ros.intra_process import LocalDelivery

    local, got = LocalDelivery(), []
    local.command_reader = lambda i, c: got.append(("one", i, c.step, c.u, c.law))
    if with_batches:
        local.batch_reader = lambda cols: got.append(("batch", *map(tuple, cols)))

    def controllers(step):  # what the container does with a plant step: each controller's command, in order
        for i in (1, 2, 3):
            local.command(i, wire.Command(0, i, step.step, 0.5 * i, "pd", NO_MAC))
        local.command(9, wire.Command(0, 8, step.step, 1.0, "pd", NO_MAC))  # claims another substructure
        local.command(4, wire.Command(0, 4, step.step, 2.0, "pd", NO_MAC))

    local.step_reader = controllers
    local.plant_step(wire.PlantStep(0, 6, 4, (), (), (), (), (), (), NO_MAC))
    local.drain()
    return local, got


def test_the_commands_a_plant_step_makes_in_this_process_reach_the_plant_together_in_order():
    local, got = _delivery(True)
    assert got == [
        ("batch", (1, 2, 3), (6, 6, 6), (0.5, 1.0, 1.5), ("pd", "pd", "pd")),
        ("one", 9, 6, 1.0, "pd"),  # not its own substructure: alone, so the plant says why it refuses it
        ("one", 4, 6, 2.0, "pd"),
    ]
    assert local.delivered == 6
    _, alone = _delivery(False)
    assert [g[:2] for g in alone] == [("one", 1), ("one", 2), ("one", 3), ("one", 9), ("one", 4)]
