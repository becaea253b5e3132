"""Host time of a device's samples, from the device clock each SAMPLE frame carries.

ROS-free. A sample's stamp should be when it was taken, not when a (possibly busy) reader
thread got to it. The host time of device time t is ``t + offset``, with the offset the
smallest ``reception - t`` seen: the frame that waited least. The offset may rise by
``drift_ppm`` of the elapsed device time, so a device clock that runs slow is followed, and it
restarts when the device clock goes back (the device restarted) or a reconnect resets it. A
stamp is never later than the frame's reception. Reception times are the host's monotonic
clock: a wall clock that NTP or a hypervisor slews or steps breaks the 100 ppm drift limit
(the serial backend puts the stamps onto the wall clock afterwards).
"""
from __future__ import annotations


class DeviceClock:
    def __init__(self, drift_ppm: float = 100.0) -> None:
        self.drift_per_s = drift_ppm * 1e-6
        self.reset()

    def reset(self) -> None:
        self._offset_s: float | None = None
        self._last_device_s: float | None = None

    def host_time_s(self, device_time_us: int, received_s: float) -> float:
        device_s = device_time_us * 1e-6
        observed_s = received_s - device_s
        last = self._last_device_s
        if self._offset_s is None or last is None or device_s < last:
            self._offset_s = observed_s
        else:
            self._offset_s = min(self._offset_s + self.drift_per_s * (device_s - last),
                                 observed_s)
        self._last_device_s = device_s
        return device_s + self._offset_s
