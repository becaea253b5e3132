"""The interface between the driver node and a gripper: one ``Backend``, several backends.

ROS-free. A backend delivers raw samples (:class:`~gripper_driver.calibration.RawSample`) and
applies armature voltages; the node does calibration, safety and publishing. Backends are
found by name through the entry-point group ``gripper_driver.backends``: ``serial`` is
built in, ``sim`` comes from gripper_sim (so the driver never imports the simulator), and a
third (another DAQ) is one new file plus one entry-point line in its package's setup.cfg.
"""
from __future__ import annotations

import abc
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from typing import Any

from gripper_description.description import GripperDescription, ParameterSpec
from gripper_driver.calibration import RawSample

ENTRY_POINT_GROUP = 'gripper_driver.backends'


class BackendError(RuntimeError):
    """A backend could not be opened or lost its device."""


@dataclass
class LinkState:
    """Health of the connection to the device, for the fault monitor and /diagnostics."""

    connected: bool
    detail: str = ''
    counters: dict[str, int] = field(default_factory=dict)


@dataclass(frozen=True)
class TruthSnapshot:
    """A simulator's true state, in the terms of gripper_msgs/SimGroundTruth.

    Per-finger sequences: index 0 finger 1. ``force_n`` (F_x, F_y, F_z) in each finger's own
    frame; ``location_m`` (d_x, d_y) in the beam convention (d_y from the lower front gauge).
    """

    opening_m: float
    opening_rate_m_per_s: float
    current_a: float
    voltage_v: float
    in_contact: tuple[bool, bool]
    force_n: tuple[tuple[float, float, float], ...]
    location_m: tuple[tuple[float, float], ...]
    strain: tuple[float, ...]
    scenario: str


class Backend(abc.ABC):
    """A source of samples and a sink of voltages.

    ``PARAMETERS`` lists the backend's own ROS parameters (named ``<backend>.<name>``); the
    driver declares them when the backend is selected and passes their values in.
    """

    PARAMETERS: list[ParameterSpec] = []
    HAS_GROUND_TRUTH = False

    def __init__(self, description: GripperDescription, rate_hz: float,
                 parameters: dict[str, Any]) -> None:
        self.description = description
        self.rate_hz = rate_hz
        self.parameters = parameters

    @abc.abstractmethod
    def open(self) -> None:
        """Connect to the device; raise BackendError with a reason if that is impossible."""

    @abc.abstractmethod
    def close(self) -> None:
        """Apply zero volts if possible and release the device."""

    @abc.abstractmethod
    def poll(self, now_s: float) -> list[RawSample]:
        """The samples that arrived since the last call, oldest first (never blocks)."""

    @abc.abstractmethod
    def apply_voltage(self, voltage_v: float, lease_s: float | None = None) -> None:
        """Send the armature voltage (already checked and limited by the driver), to be
        applied at most ``lease_s`` (None: until the next call or the board's watchdog)."""

    @abc.abstractmethod
    def link_state(self) -> LinkState:
        """Connection health; a backend that reconnects by itself reports it here."""

    def ground_truth(self) -> TruthSnapshot | None:
        """The simulator's true state, for backends with HAS_GROUND_TRUTH."""
        return None


def available_backends() -> dict[str, Any]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def load_backend_class(name: str) -> type[Backend]:
    """The Backend class registered under ``name``; BackendError naming the choices if none."""
    found = available_backends()
    if name not in found:
        raise BackendError(f'unknown backend {name!r}; installed: {sorted(found)}')
    backend_class = found[name].load()
    if not (isinstance(backend_class, type) and issubclass(backend_class, Backend)):
        raise BackendError(f'entry point {name!r} does not name a Backend class')
    return backend_class
