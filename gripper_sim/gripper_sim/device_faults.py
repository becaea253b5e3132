"""Fault injection of the virtual device: text commands that break the link or the sensors.

One command per control datagram; the reply is ``ok <what changed>`` or ``error <why>``.

    gauge_open N | gauge_stuck N      strain gauge N (1-8) reads full scale / freezes
    pot_stuck | pot_jump P            potentiometer freezes / jumps with probability P per sample
    noise_burst STRAIN [COUNTS]       extra white noise on the gauges (RMS strain) and the pot
    clear                             all sensor and link faults off
    link_cut SECONDS                  close the pty; a new one appears (same --link) after
    pause SECONDS                     send no samples (stale data) for this long
    garbage N                         send N random bytes before the next frame
    truncate N                        send only the first half of the next N frames
    bad_checksum N                    corrupt the checksum of the next N frames
    rate HZ                           change the sample rate (1-5000)
    scenario NAME                     replace the object (a gripper_sim scenario)
    status                            report simulated time, voltage, opening, the larger
                                      true finger normal force, the command counters and
                                      the voltage of the last command frame (the voltage
                                      itself is zeroed by the watchdog; that one is not);
                                      with an object that can slide, its slide (m), the
                                      load along the faces (N) and whether it was lost
"""
from __future__ import annotations

import dataclasses
import math
import os
import time
from dataclasses import dataclass

from gripper_sim.faults import Faults
from gripper_sim.scenario import load_scenario


@dataclass
class LinkFaults:
    """What the device does to its own frames, and when."""

    rate_hz: float
    cut_until_s: float = 0.0
    pause_until_s: float = 0.0
    garbage_bytes: int = 0
    truncate_frames: int = 0
    bad_checksum_frames: int = 0

    def shape(self, frame: bytes) -> list[bytes]:
        """The bytes to send for one frame under the active link faults."""
        if time.monotonic() < self.pause_until_s:
            return []
        out = []
        if self.garbage_bytes:
            out.append(os.urandom(self.garbage_bytes))
            self.garbage_bytes = 0
        if self.truncate_frames:
            self.truncate_frames -= 1
            out.append(frame[:len(frame) // 2])
        elif self.bad_checksum_frames:
            self.bad_checksum_frames -= 1
            out.append(frame[:-1] + bytes([frame[-1] ^ 0xFF]))
        else:
            out.append(frame)
        return out


def _gauge(word: str) -> int:
    gauge = int(word)
    if not 1 <= gauge <= 8:
        raise ValueError(f'gauge {gauge} is not 1-8')
    return gauge - 1


def _positive(word: str, high: float = math.inf) -> float:
    value = float(word)
    if not (math.isfinite(value) and 0.0 <= value <= high):
        raise ValueError(f'{word} must be a number in 0-{high:g}')
    return value


def apply_command(device, text: str) -> str:
    """Apply one command to a VirtualDevice (its lock held); return the reply."""
    words = text.split()
    if not words:
        return 'error empty command'
    name, args = words[0], words[1:]
    simulator, link = device.simulator, device.link
    faults = simulator.faults
    try:
        if name == 'gauge_open':
            simulator.faults = dataclasses.replace(
                faults, strain_open=faults.strain_open | {_gauge(args[0])})
        elif name == 'gauge_stuck':
            simulator.faults = dataclasses.replace(
                faults, strain_stuck=faults.strain_stuck | {_gauge(args[0])})
        elif name == 'pot_stuck':
            simulator.faults = dataclasses.replace(faults, potentiometer_stuck=True)
        elif name == 'pot_jump':
            simulator.faults = dataclasses.replace(
                faults, potentiometer_jump_probability=_positive(args[0], 1.0))
        elif name == 'noise_burst':
            simulator.faults = dataclasses.replace(
                faults, burst_strain_noise=_positive(args[0]),
                burst_potentiometer_noise_counts=_positive(args[1]) if len(args) > 1 else 0.0)
        elif name == 'clear':
            simulator.faults = Faults()
            link.pause_until_s = 0.0
            link.garbage_bytes = link.truncate_frames = link.bad_checksum_frames = 0
        elif name == 'link_cut':
            device.cut_link(_positive(args[0], 3600.0))
        elif name == 'pause':
            link.pause_until_s = time.monotonic() + _positive(args[0], 3600.0)
        elif name == 'garbage':
            link.garbage_bytes = int(_positive(args[0], 4096))
        elif name == 'truncate':
            link.truncate_frames = int(_positive(args[0], 1e6))
        elif name == 'bad_checksum':
            link.bad_checksum_frames = int(_positive(args[0], 1e6))
        elif name == 'rate':
            rate = _positive(args[0], 5000.0)
            if rate < 1.0:
                raise ValueError('rate must be 1-5000 Hz')
            link.rate_hz = rate
        elif name == 'scenario':
            simulator.set_scenario(load_scenario(args[0]))
        elif name == 'status':
            truth = simulator.truth
            slider = simulator.contact.slider if simulator.contact is not None else None
            slip = '' if slider is None else (
                f' slide_m={slider.slide_m:.6f} face_load_n={slider.load_n:.4f} '
                f'object_lost={int(slider.lost)}')
            return (f'ok time_s={simulator.time_s:.4f} voltage_v={device.voltage_v:.4f} '
                    f'opening_m={truth.opening_m:.6f} '
                    f'commands={device.commands} refused={device.refused_commands} '
                    f'last_command_v={device.last_command_v:.4f} '
                    f'command_age_s={time.monotonic() - device.last_command_s:.4f} '
                    f'finger_force_n={float(truth.force_n[:, 2].max()):.4f} '
                    f'peak_voltage_v={truth.peak_voltage_v:.3f} '
                    f'overvoltage_count={truth.overvoltage_count}{slip}')
        else:
            return f'error unknown command {name!r}; see gripper_sim.device_faults'
    except (IndexError, ValueError) as error:
        return f'error {name}: {error or "missing argument"}'
    return f'ok {text.strip()}'
