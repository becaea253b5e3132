"""Fill any generated ROS message with non-default values, so a round trip tests every field."""
from __future__ import annotations

import importlib
import random

from rosidl_parser.definition import (
    AbstractGenericString,
    AbstractNestedType,
    Array,
    BasicType,
    BoundedSequence,
    NamespacedType,
)

_INTEGER_BITS = {'int8': 7, 'uint8': 8, 'int16': 15, 'uint16': 16, 'int32': 31, 'uint32': 32,
                 'int64': 63, 'uint64': 64, 'char': 8, 'byte': 8, 'octet': 8}


def _message_class(namespaced: NamespacedType):
    module = importlib.import_module('.'.join(namespaced.namespaces))
    return getattr(module, namespaced.name)


def _value(slot_type, rng: random.Random):
    if isinstance(slot_type, BasicType):
        name = slot_type.typename
        if name == 'boolean':
            return True
        if name in ('float', 'double'):
            return round(rng.uniform(-1000.0, 1000.0), 3) or 1.5
        if name in ('byte', 'octet'):
            return bytes([rng.randrange(1, 256)])
        return rng.randrange(1, 2 ** min(_INTEGER_BITS[name], 31))
    if isinstance(slot_type, AbstractGenericString):
        return f'value-{rng.randrange(10 ** 6)}'
    if isinstance(slot_type, NamespacedType):
        return fill(_message_class(slot_type)(), rng)
    raise TypeError(f'unsupported slot type {slot_type}')


def fill(message, rng: random.Random | None = None):
    """Set every field of ``message`` (recursively) to a non-default value; return it."""
    rng = rng or random.Random(0)
    for field_name, slot_type in zip(message.get_fields_and_field_types(),
                                     message.SLOT_TYPES, strict=True):
        if isinstance(slot_type, AbstractNestedType):
            if isinstance(slot_type, Array):
                size = slot_type.size
            elif isinstance(slot_type, BoundedSequence):
                size = min(slot_type.maximum_size, 3)
            else:
                size = 3
            values = [_value(slot_type.value_type, rng) for _ in range(size)]
        else:
            values = _value(slot_type, rng)
        setattr(message, field_name, values)
    return message
