"""Reason codes in published text: the suite's one form, ``"<code>: <human text>"``. ROS-free.

Every refusal and fault the nodes publish in a string field (a service response's
``message``, ``SensorReadings.fault_reason``, ``GripperState.detail``, a diagnostics value)
starts with a machine-readable code, the value of a ``StrEnum`` of the package that decides
it, so clients and tests match the code, not the wording.
"""
from __future__ import annotations

import enum
from typing import TypeVar

Code = TypeVar('Code', bound=enum.StrEnum)


def coded(code: enum.StrEnum, text: str) -> str:
    """The published form of a reason: ``"<code>: <text>"``."""
    return f'{code.value}: {text}'


def parse_coded(published: str, *codes: type[Code]) -> tuple[Code | None, str]:
    """``(code, text)`` of a reason published as ``"<code>: <text>"`` with a code of one of
    ``codes``; ``(None, published)`` for anything else (an empty reason, another node's).

    >>> class Gate(enum.StrEnum):
    ...     COMMAND_TIMEOUT = 'command_timeout'
    >>> parse_coded('command_timeout: no command for more than 0.2 s', Gate)
    (<Gate.COMMAND_TIMEOUT: 'command_timeout'>, 'no command for more than 0.2 s')
    """
    head, separator, text = published.partition(': ')
    if separator:
        for enum_class in codes:
            try:
                return enum_class(head), text
            except ValueError:
                continue
    return None, published
