"""The wire protocol: frames round-trip, the parser resynchronises and counts what it drops."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gripper_driver.calibration import RawSample
from gripper_driver.protocol import (
    Command,
    DeviceSample,
    FrameParser,
    crc16_ccitt,
    encode_command,
    encode_sample,
)


def sample(sequence: int = 7) -> RawSample:
    return RawSample(sequence=sequence, stamp_s=0.0, potentiometer_counts=512,
                     strain_codes=np.array([1, -2, 3, -4, 5, -6, 32767, -32768]),
                     armature_voltage_v=-12.5)


def test_crc_matches_the_ccitt_false_check_value():
    assert crc16_ccitt(b'123456789') == 0x29B1


def test_sample_round_trip():
    frames = FrameParser().feed(encode_sample(sample(), 123456, command_timeout=True))
    assert frames == [DeviceSample(7, 123456, 512, (1, -2, 3, -4, 5, -6, 32767, -32768), -12.5,
                                   True)]
    raw = frames[0].to_raw(stamp_s=2.0)
    assert raw.potentiometer_counts == 512 and raw.strain_codes.tolist()[6] == 32767


def test_command_round_trip_in_single_bytes():
    parser = FrameParser()
    out = []
    for byte in encode_command(3, 23.5):
        out += parser.feed(bytes([byte]))
    assert out == [Command(3, 23.5)]


@pytest.mark.parametrize('lease_s,decoded_s', [(None, 65.535), (0.15, 0.15), (0.0001, 0.001),
                                               (0.0, 0.0), (-1.0, 0.0), (1e9, 65.535)])
def test_command_lease_round_trips_in_whole_milliseconds(lease_s, decoded_s):
    (command,) = FrameParser().feed(encode_command(4, -3.0, lease_s))
    assert command.lease_s == pytest.approx(decoded_s)


def test_garbage_between_frames_is_skipped_and_counted():
    parser = FrameParser()
    data = b'\x00\xa5\xff' + encode_command(1, 1.0) + b'junk' + encode_command(2, 2.0)
    assert [f.sequence for f in parser.feed(data)] == [1, 2]
    assert parser.counters.garbage_bytes == 7


def test_bad_checksum_is_dropped_and_the_next_frame_kept():
    bad = bytearray(encode_command(1, 1.0))
    bad[-1] ^= 0xFF
    parser = FrameParser()
    assert parser.feed(bytes(bad) + encode_command(2, 2.0)) == [Command(2, 2.0)]
    assert parser.counters.bad_checksum == 1


def test_truncated_frame_then_a_valid_one():
    frame = encode_sample(sample(1), 0)
    parser = FrameParser()
    frames = parser.feed(frame[:20] + encode_sample(sample(2), 0))
    assert [f.sequence for f in frames] == [2]
    assert parser.counters.dropped + parser.counters.garbage_bytes > 0


def test_wrong_length_for_a_known_type_is_refused():
    frame = bytearray(encode_command(1, 1.0))
    frame[3] = 9
    parser = FrameParser()
    assert parser.feed(bytes(frame)) == []
    assert parser.counters.bad_length == 1


def test_sample_frame_needs_eight_codes():
    bad = RawSample(sequence=1, stamp_s=0.0, potentiometer_counts=0,
                    strain_codes=np.zeros(7, dtype=int))
    with pytest.raises(ValueError, match='8 strain codes'):
        encode_sample(bad, 0)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=400))
def test_random_bytes_never_crash_and_never_invent_frames(data):
    parser = FrameParser()
    frames = parser.feed(data)
    assert all(isinstance(f, (Command, DeviceSample)) for f in frames)
    # after any garbage the stream resynchronises: of three valid frames, the last is found
    # (a garbage header may claim the bytes of the first until its checksum fails)
    frames = parser.feed(b''.join(encode_sample(sample(k), 0) for k in (97, 98, 99)))
    assert frames and frames[-1].sequence == 99
