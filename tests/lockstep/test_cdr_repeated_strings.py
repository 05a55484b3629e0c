"""A sequence of strings that repeats one string (a host's batch names one law per command) decodes as any other."""

import pytest

from lss_core.auth import NO_MAC
from lss_ros import wire
from lss_ros.cdr import _Reader, _Writer


@pytest.mark.parametrize(
    "laws",
    [
        ["pd_consensus"] * 7,
        ["pd"] * 3,
        ["pd", "pd", "pd_consensus", "pd"],
        ["pd"] * 4 + ["pdx"],
        ["pdx"] + ["pd"] * 4,
        ["abc"] * 5,  # length 4 with the NUL: no padding between records
        ["ab"] * 2,
        ["ü" * 3] * 4,
    ],
)
def test_a_batch_with_repeated_law_names_round_trips(laws):
    n = len(laws)
    batch = wire.CommandBatch(
        7,
        "/lss/controller_host_1",
        tuple(range(1, n + 1)),
        tuple(range(1, n + 1)),
        (3,) * n,
        (0.5,) * n,
        tuple(laws),
        NO_MAC,
    )
    data = wire.encode_command_batch(batch)
    assert wire.decode_command_batch(data).law == tuple(laws)
    assert wire.decode_command_batch(data + b"\0\0\0").law == tuple(laws)  # Fast DDS's padding to 4 bytes


def test_strings_with_padding_that_is_not_zero_are_read_one_by_one():
    w = _Writer(b"\x00\x01\x00\x00")
    w.strings(["pd"] * 4)
    data = bytearray(w.out)
    # "pd" + NUL is 3 bytes: one padding byte after each of the first three records
    for offset in (4 + 4 + 3, 4 + 8 + 4 + 3):
        assert data[4 + offset] == 0
        data[4 + offset] = 0x55
    r = _Reader(bytes(data))
    assert r.strings() == ("pd",) * 4


def test_a_sequence_cut_short_is_refused():
    w = _Writer(b"\x00\x01\x00\x00")
    w.strings(["pd"] * 4)
    from lss_ros.cdr import DecodeError

    with pytest.raises(DecodeError):
        _Reader(bytes(w.out[:-2])).strings()
