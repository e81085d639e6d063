"""A fault request as a person types it, parsed and checked (pure, no rclpy).

One parser for everyone who takes a fault from a person: ``heli_fault``'s command line (its
``--magnitude``, ``--start``, ``--duration`` and ``--seed`` go through :func:`parse_number` and
:func:`parse_seed`) and the fault panel of ``heli_dashboard``, whose server runs
:func:`fault_from_fields` on every request before anything is sent. The check itself is the
injector's own (:meth:`heli_fault_injector.faults.FaultSpec.create`), so a request refused here
carries the same message the injector would answer.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from heli_fault_injector.faults import FaultError, FaultSpec

__all__ = ['FIELDS', 'parse_number', 'parse_seed', 'parse_ids', 'fault_from_fields']

#: the fields of one fault request (those of ``heli_interfaces/msg/FaultDescription``)
FIELDS = ('target', 'model', 'magnitude', 'start', 'duration', 'seed')


def parse_number(value: Any) -> float:
    """A float from text or a number; ``nan`` and ``inf`` pass, so that the fault check (not
    the parser) says what is wrong with them.

    Raises:
        ValueError: not a number (``bool`` included), with the message ``not a number: ...``.
    """
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        msg = f'not a number: {value!r}'
        raise ValueError(msg)
    try:
        return float(value)
    except ValueError as err:
        msg = f'not a number: {value!r}'
        raise ValueError(msg) from err


def parse_seed(value: Any) -> int:
    """An integer seed from text or a number (range checked by the fault check).

    Raises:
        ValueError: not an integer.
    """
    if isinstance(value, bool):
        msg = f'seed must be an integer, got {value!r}'
        raise ValueError(msg)
    if isinstance(value, int):
        return value
    if isinstance(value, float) and value.is_integer():
        return int(value)
    if isinstance(value, str):
        try:
            return int(value.strip())
        except ValueError:
            pass
    msg = f'seed must be an integer, got {value!r}'
    raise ValueError(msg)


def parse_ids(values: Any) -> list[int]:
    """Fault ids to clear (an empty list: all).

    Raises:
        ValueError: not a list of integers >= 0.
    """
    if not isinstance(values, (list, tuple)):
        msg = f'ids must be a list of fault ids, got {values!r}'
        raise ValueError(msg)
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, str)):
            msg = f'fault id must be an integer >= 0, got {v!r}'
            raise ValueError(msg)
        try:
            i = int(v)
        except ValueError as err:
            msg = f'fault id must be an integer >= 0, got {v!r}'
            raise ValueError(msg) from err
        if i < 0 or i >= 2**32:
            msg = f'fault id must be an integer >= 0, got {v!r}'
            raise ValueError(msg)
        out.append(i)
    return out


def fault_from_fields(fields: Mapping[str, Any]) -> FaultSpec:
    """The validated fault of one request (``target``, ``model``, ``magnitude``; ``start``,
    ``duration``, ``seed`` optional, 0 by default), as text or numbers.

    Args:
        fields: ``{name: value}``; ``magnitude`` a list ``[pitch, yaw]``.

    Raises:
        FaultError: an unknown field, a missing one, a value that is not a number, or a fault
            the injector would refuse (its own message: unknown target or model, not two
            finite values, out of the model's range, ...).
    """
    if not isinstance(fields, Mapping):
        msg = f'a fault request is a mapping of {", ".join(FIELDS)}, got {fields!r}'
        raise FaultError(msg)
    unknown = sorted(str(k) for k in fields if k not in FIELDS)
    if unknown:
        msg = f'unknown field(s): {", ".join(unknown)} (expected: {", ".join(FIELDS)})'
        raise FaultError(msg)
    for key in ('target', 'model', 'magnitude'):
        if key not in fields:
            msg = f'{key} is missing'
            raise FaultError(msg)
    target, model = fields['target'], fields['model']
    if not isinstance(target, str) or not isinstance(model, str):
        msg = f'target and model must be text, got {target!r}, {model!r}'
        raise FaultError(msg)
    mag = fields['magnitude']
    if isinstance(mag, (str, bytes)) or not isinstance(mag, Sequence):
        msg = f'magnitude must be a list [pitch, yaw], got {mag!r}'
        raise FaultError(msg)
    try:
        magnitude = [parse_number(v) for v in mag]
        start = parse_number(fields.get('start', 0.0))
        duration = parse_number(fields.get('duration', 0.0))
        seed = parse_seed(fields.get('seed', 0))
    except ValueError as err:
        raise FaultError(str(err)) from err
    return FaultSpec.create(target, model, magnitude, start, duration, seed)
