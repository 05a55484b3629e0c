"""A plant step's MAC is checked on its bytes before they are decoded (lss_ros.message_auth.bytes_authentic).

A flood of forged plant steps (5,000 a second from two processes) left every reader of /lss/plant/step
behind while each forged step was decoded before its MAC was checked: the run stood still for the whole
20 s flood. The reader's check now takes the plant's bytes as they came (MAC last, then the transport's
0-3 zero bytes), refuses forged bytes without decoding them, and decodes bytes written otherwise (not
as the plant writes them) in full at most a budget of times a second.
"""

import os

import pytest

from lss_core.auth import NO_MAC, RunKey, Signer, new_run_id
from lss_ros import message_auth, wire
from lss_ros.authentic_reader import plant_step_check

RUN = Signer(RunKey.generate(), new_run_id())


def _fields(n: int, law: str = "pd_consensus") -> wire.PlantStep:
    y = tuple(0.001 * (i + 1) for i in range(n))
    return wire.PlantStep(123_000_000, 12, n, y, y, y, y, (law,), (0,) * n, NO_MAC)


@pytest.mark.parametrize("n", [0, 1, 2, 3, 5, 7, 1000])
@pytest.mark.parametrize("law", ["pd", "pd_consensus", "x" * 17])
@pytest.mark.parametrize("padding", [0, 1, 2, 3])
def test_the_plants_bytes_are_taken_as_they_came_with_any_padding(n, law, padding):
    data = message_auth.signed_encoded(RUN, _fields(n, law)) + bytes(padding)
    assert message_auth.bytes_authentic(RUN, wire.PlantStep, data)
    got = plant_step_check(RUN)(data)
    assert got is not None and got.step == 12 and got.stage == n


def test_bytes_of_another_run_another_channel_or_changed_are_refused():
    data = message_auth.signed_encoded(RUN, _fields(5))
    assert not message_auth.bytes_authentic(Signer(RUN.base, new_run_id()), wire.PlantStep, data)  # same key
    assert not message_auth.bytes_authentic(Signer(RunKey.generate(), RUN.run_id), wire.PlantStep, data)
    assert not message_auth.bytes_authentic(RUN, wire.PlantStep, data, "/lss/assembly_manager/step_ack")
    changed = bytearray(data)
    changed[40] ^= 1  # a bit of y
    assert not message_auth.bytes_authentic(RUN, wire.PlantStep, bytes(changed))
    assert not message_auth.bytes_authentic(RUN, wire.PlantStep, data + b"\x00\x01")  # not zero padding
    assert not message_auth.bytes_authentic(RUN, wire.PlantStep, data[:19])


def test_forged_steps_are_refused_without_being_decoded():
    decoded = []

    def decode(data):
        decoded.append(data)
        return wire.decode_plant_step(data)

    check = plant_step_check(RUN, decode=decode, full_checks_per_s=0.0)
    forged = [wire.encode_plant_step(_fields(5)._replace(mac=os.urandom(16))) for _ in range(50)]
    assert [check(d) for d in forged] == [None] * 50
    assert decoded == []  # no budget for full checks: refused on their bytes alone
    real = message_auth.signed_encoded(RUN, _fields(5))
    assert check(real) is not None and decoded == [real]


def test_bytes_written_otherwise_are_checked_in_full_within_the_budget():
    """The run's step serialized field by field with its MAC (not as the plant writes it: the MAC is checked
    against the fields encoded again) is taken while the budget lasts, then refused unchecked."""
    signed = message_auth.signed(RUN, _fields(5))
    data = wire.encode_plant_step(signed) + b"\x07"  # a stray byte after: not the plant's layout
    assert not message_auth.bytes_authentic(RUN, wire.PlantStep, data)
    check = plant_step_check(RUN, full_checks_per_s=2.0)  # a burst of two, then two a second
    results = [check(data) is not None for _ in range(4)]
    assert results == [True, True, False, False]


def test_an_unauthenticated_run_takes_any_bytes_that_decode():
    plain = Signer(None)
    data = wire.encode_plant_step(_fields(3))
    assert message_auth.bytes_authentic(plain, wire.PlantStep, data)
    assert plant_step_check(plain)(data) is not None
