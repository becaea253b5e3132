"""SIGINT and SIGTERM as a request to stop, for every process of the suite that uses rclpy.

``rclpy.init`` installs rclpy's own handlers for both signals (``SignalHandlerOptions.ALL``,
rclpy 7.1): on either, a thread of rclpy's shuts the context down at once, whatever the main
thread is doing. A callback in flight then fails in its take or publish (the driver at 500 Hz
died with ``RuntimeError: Unable to convert call argument '0' to Python object`` in
``_take_subscription``), and the teardown runs on a dead context. On SIGINT, rclpy also chains
to Python's handler, whose KeyboardInterrupt usually won the race, so Ctrl-C looked clean; on
SIGTERM there is nothing to chain to (its default is to die), so only the shutdown happened.

The suite calls ``rclpy.init(..., signal_handler_options=SignalHandlerOptions.NO)`` and installs
:class:`StopSignals` instead: a signal only sets an event, the spin loop checks it between
callbacks, and the teardown runs in order on a live context (the driver zeroes the motor
before it closes the port, the recorder finishes its file); the context is shut down last.

A node's imports take a second or more on a loaded machine (scipy, rclpy, the messages); a
signal in that time used to raise KeyboardInterrupt out of an import, a traceback and exit
code -2 (``gripper up`` stopped a second after it started). The executables' entry points
(each package's ``__main__``) call :func:`run_held`: the stop signals are blocked from the
first line, so one that comes is kept pending, and :class:`StopSignals` unblocks them once its
handlers are in place; the held signal is then a stop request like any other.
"""
from __future__ import annotations

import importlib
import signal
import threading

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
# How long a spin waits for work before it looks at the stop request again: Python runs a
# signal handler only between bytecodes of the main thread, not while it waits inside rcl.
SPIN_PERIOD_S = 0.1


class StopSignals:
    """While entered (in the main thread), SIGINT and SIGTERM set :attr:`event` instead of
    raising KeyboardInterrupt or ending the process; the previous handlers come back on exit."""

    def __init__(self, signals: tuple[int, ...] = STOP_SIGNALS) -> None:
        self.signals = signals
        self.event = threading.Event()
        self.received: int | None = None
        self._previous: dict[int, object] = {}

    def __enter__(self) -> StopSignals:
        for sig in self.signals:
            self._previous[sig] = signal.signal(sig, self._on_signal)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, self.signals)   # a held one lands now
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    def _on_signal(self, signum: int, frame) -> None:
        self.received = signum
        self.event.set()

    @property
    def requested(self) -> bool:
        return self.event.is_set()


def terminate_as_interrupt():
    """SIGTERM raises KeyboardInterrupt from now on, as Ctrl-C does, for a program that has
    one blocking job and cleans up in ``finally`` (a benchmark, the demo, a ``gripper``
    command) rather than a spin loop to stop; returns the previous handler."""
    return signal.signal(signal.SIGTERM, signal.default_int_handler)


def run_held(module: str):
    """An executable's entry: block the stop signals (held, not lost), import ``module`` and
    return what its ``main()`` returns; its :class:`StopSignals` takes a held signal."""
    signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    return importlib.import_module(module).main()
