"""The serial wire protocol between gripper_driver and the gripper's controller board.

ROS-free; defined once here and documented in docs/serial_protocol.md. Little-endian frames:

    0xA5 0x5A | type (u8) | length (u8) | payload (length bytes) | CRC-16/CCITT-FALSE (u16)

The CRC covers type, length and payload. Frame types:

- SAMPLE (0x01, device -> host), 51 bytes: sequence u32, device time u64 (us),
  potentiometer counts u16, eight strain A/D codes i32 (gauges 1-8), applied armature
  voltage f32 (V), status flags u8 (bit 0: the device saw a command timeout).
- COMMAND (0x02, host -> device), 10 bytes: sequence u32, armature voltage f32 (V), lease
  u16 (ms): the device applies the voltage at most this long after it received the frame
  (and never longer than its own watchdog), so a stalled host cannot keep the motor powered
  past the host's command timeout. 65535: no lease, the watchdog alone.

:class:`FrameParser` takes bytes in any chunking, resynchronises after garbage, and counts
what it dropped (garbage bytes, bad checksums, unknown types, wrong lengths).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

import numpy as np

from gripper_description.description import GAUGE_COUNT
from gripper_driver.calibration import RawSample

SYNC = b'\xa5\x5a'
SAMPLE, COMMAND = 0x01, 0x02
_SAMPLE = struct.Struct('<IQH8ifB')
_COMMAND = struct.Struct('<IfH')
_HEADER = struct.Struct('<BB')
_CRC = struct.Struct('<H')
FIXED_LENGTHS = {SAMPLE: _SAMPLE.size, COMMAND: _COMMAND.size}
MAX_PAYLOAD = 255
NO_LEASE_MS = 0xFFFF


def crc16_ccitt(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE (polynomial 0x1021, initial 0xFFFF, no reflection)."""
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def encode_frame(frame_type: int, payload: bytes) -> bytes:
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f'payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}')
    body = _HEADER.pack(frame_type, len(payload)) + payload
    return SYNC + body + _CRC.pack(crc16_ccitt(body))


@dataclass(frozen=True)
class DeviceSample:
    """A decoded SAMPLE frame."""

    sequence: int
    device_time_us: int
    potentiometer_counts: int
    strain_codes: tuple[int, ...]
    armature_voltage_v: float
    command_timeout: bool

    def to_raw(self, stamp_s: float) -> RawSample:
        return RawSample(sequence=self.sequence, stamp_s=stamp_s,
                         potentiometer_counts=self.potentiometer_counts,
                         strain_codes=np.asarray(self.strain_codes, dtype=np.int64),
                         armature_voltage_v=self.armature_voltage_v)


@dataclass(frozen=True)
class Command:
    """A decoded COMMAND frame."""

    sequence: int
    voltage_v: float
    lease_s: float = NO_LEASE_MS / 1000.0


def encode_sample(sample: RawSample, device_time_us: int, command_timeout: bool = False) -> bytes:
    codes = [int(c) for c in np.asarray(sample.strain_codes).reshape(-1)]
    if len(codes) != GAUGE_COUNT:
        raise ValueError(f'a sample carries {GAUGE_COUNT} strain codes, got {len(codes)}')
    payload = _SAMPLE.pack(sample.sequence & 0xFFFFFFFF, device_time_us & 0xFFFFFFFFFFFFFFFF,
                           int(sample.potentiometer_counts) & 0xFFFF, *codes,
                           float(sample.armature_voltage_v), 1 if command_timeout else 0)
    return encode_frame(SAMPLE, payload)


def encode_command(sequence: int, voltage_v: float, lease_s: float | None = None) -> bytes:
    """A COMMAND frame; ``lease_s`` (None: no lease) is rounded up to whole milliseconds."""
    lease_ms = NO_LEASE_MS if lease_s is None else \
        min(max(math.ceil(lease_s * 1000.0), 0), NO_LEASE_MS)
    return encode_frame(COMMAND, _COMMAND.pack(sequence & 0xFFFFFFFF, voltage_v, lease_ms))


@dataclass
class ParserCounters:
    """What the parser threw away, by cause."""

    frames: int = 0
    garbage_bytes: int = 0
    bad_checksum: int = 0
    bad_length: int = 0
    unknown_type: int = 0
    bad_value: int = 0

    @property
    def dropped(self) -> int:
        return self.bad_checksum + self.bad_length + self.unknown_type + self.bad_value


@dataclass
class FrameParser:
    """Streaming decoder: ``feed(data)`` returns the complete, valid frames found so far."""

    counters: ParserCounters = field(default_factory=ParserCounters)
    _buffer: bytearray = field(default_factory=bytearray)

    def feed(self, data: bytes) -> list[DeviceSample | Command]:
        self._buffer.extend(data)
        frames: list[DeviceSample | Command] = []
        buffer = self._buffer
        while True:
            start = buffer.find(SYNC)
            if start < 0:
                keep = 1 if buffer.endswith(SYNC[:1]) else 0
                self.counters.garbage_bytes += len(buffer) - keep
                del buffer[:len(buffer) - keep]
                break
            if start:
                self.counters.garbage_bytes += start
                del buffer[:start]
            if len(buffer) < 4:
                break
            frame_type, length = buffer[2], buffer[3]
            expected = FIXED_LENGTHS.get(frame_type)
            if expected is None:
                self.counters.unknown_type += 1
                del buffer[:2]
                continue
            if length != expected:
                self.counters.bad_length += 1
                del buffer[:2]
                continue
            end = 4 + length + 2
            if len(buffer) < end:
                break
            body = bytes(buffer[2:4 + length])
            (crc,) = _CRC.unpack_from(buffer, 4 + length)
            if crc != crc16_ccitt(body):
                self.counters.bad_checksum += 1
                del buffer[:2]  # resynchronise on the next sync word
                continue
            del buffer[:end]
            frame = self._decode(frame_type, body[2:])
            if frame is not None:
                self.counters.frames += 1
                frames.append(frame)
        return frames

    def _decode(self, frame_type: int, payload: bytes):
        if frame_type == SAMPLE:
            sequence, time_us, counts, *rest = _SAMPLE.unpack(payload)
            codes, voltage, flags = tuple(rest[:8]), rest[8], rest[9]
            if not math.isfinite(voltage):
                self.counters.bad_value += 1
                return None
            return DeviceSample(sequence, time_us, counts, codes, voltage, bool(flags & 1))
        if frame_type == COMMAND:
            sequence, voltage, lease_ms = _COMMAND.unpack(payload)
            return Command(sequence, voltage, lease_ms / 1000.0)
        raise AssertionError(f'no decoder for frame type {frame_type}')
