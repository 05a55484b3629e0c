"""A plant step decoded with its arrays as NumPy arrays over the received bytes (lss_ros.wire.
decode_plant_step_arrays, what a controller host reads) holds what decode_plant_step reads, value for value."""

import numpy as np
import pytest

from lss_core.auth import NO_MAC, RunKey, Signer
from lss_ros import message_auth, wire


def _step(n, rng, laws=("pd_consensus",)):
    names = [laws[i % len(laws)] for i in range(n)]
    table, index = wire.law_table(names) if n else ((), ())
    values = [tuple(rng.normal(size=n).tolist()) for _ in range(4)]
    return wire.PlantStep(12_345_678_901, 77, n, *values, table, index, NO_MAC)


@pytest.mark.parametrize("n", [0, 1, 2, 3, 8, 1000])
def test_the_arrays_hold_the_values_decode_plant_step_reads(n):
    rng = np.random.default_rng(n)
    p = _step(n, rng, laws=("pd_consensus", "pd_local") if n > 2 else ("pd_consensus",))
    data = wire.encode_plant_step(p)
    for padded in (data, data + bytes(3)):  # Fast DDS pads a payload to a multiple of 4
        want, got = wire.decode_plant_step(padded), wire.decode_plant_step_arrays(padded)
        for name, a, b in zip(wire.PlantStep._fields, want, got):
            if name in ("y", "ydot", "tip_z", "u_applied"):
                assert isinstance(b, np.ndarray) and b.dtype == np.float64 and not b.flags.writeable
                assert b.tobytes() == np.array(a, dtype=np.float64).tobytes(), name  # bit for bit
            else:
                assert a == b, name
        if n:  # a substructure's measurement out of either: the same Python floats
            assert wire.measurement_in_step(got, n) == wire.measurement_in_step(want, n)
            assert type(wire.measurement_in_step(got, n).y) is float


def test_other_layouts_take_the_general_decoder_and_what_is_not_a_step_is_refused():
    rng = np.random.default_rng(1)
    data = wire.encode_plant_step(_step(5, rng))
    with pytest.raises(wire.DecodeError):
        wire.decode_plant_step_arrays(data[:60])  # ends inside y
    with pytest.raises(wire.DecodeError):
        wire.decode_plant_step_arrays(b"\x00\x01\x00\x00" + bytes(20))
    # A frame_id that is not empty (not the project's writer): decode_plant_step's general path, tuples
    from lss_msgs.msg import PlantStep
    from rclpy.serialization import serialize_message

    msg = PlantStep(step=9, stage=2, y=[1.0, 2.0], ydot=[3.0, 4.0], tip_z=[5.0, 6.0], u_applied=[7.0, 8.0])
    msg.header.frame_id = "elsewhere"
    msg.laws, msg.law_index = ["pd_consensus"], [0, 0]
    foreign = serialize_message(msg)
    got = wire.decode_plant_step_arrays(foreign)
    assert got == wire.decode_plant_step(foreign) and got.y == (1.0, 2.0) and got.step == 9


def test_the_hosts_check_takes_the_runs_step_and_refuses_a_forged_one():
    from controller_nodes.host_step import plant_step_array_check

    signer = Signer(RunKey.generate())
    rng = np.random.default_rng(2)
    p = _step(1000, rng)
    data = message_auth.signed_encoded(signer, p)
    check = plant_step_array_check(signer)
    got = check(data)
    assert got is not None and got.step == 77 and np.array_equal(got.y, np.array(p.y))
    forged = bytearray(data)
    forged[40] ^= 1  # one bit of y[0]
    assert check(bytes(forged)) is None
    assert check(b"not a plant step") is None
