"""The rosidl messages the injector node builds and reads (not pure: heli_interfaces,
rcl_interfaces): ``/heli/fault_state``, the sim's ``set_parameters`` request and its
``get_parameters`` answer. The loop's topics are relayed serialized (:mod:`.relay`), never as
rosidl messages."""

from __future__ import annotations

from typing import Iterable, Sequence

from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

from heli_fault_injector.faults import FaultSpec
from heli_interfaces.msg import Fault as FaultMsg
from heli_interfaces.msg import FaultDescription, FaultState

__all__ = ['description_fields', 'description_msg', 'fault_state', 'param_float', 'set_request']


def description_msg(spec: FaultSpec) -> FaultDescription:
    """A FaultSpec (or anything with its fields: ``heli_fault``'s arguments) as a
    heli_interfaces/msg/FaultDescription."""
    return FaultDescription(
        target=spec.target,
        model=spec.model,
        magnitude=[float(v) for v in spec.magnitude],
        start=float(spec.start),
        duration=float(spec.duration),
        seed=int(spec.seed),
    )


def description_fields(d: FaultDescription) -> tuple[str, str, list, float, float, int]:
    """A heli_interfaces/msg/FaultDescription's fields, in the order of
    :meth:`heli_fault_injector.core.InjectorCore.inject`: target, model, magnitude, start,
    duration, seed (as they came: the core checks them)."""
    return d.target, d.model, list(d.magnitude), d.start, d.duration, d.seed


def fault_state(faults: Iterable[tuple[int, FaultSpec, bool]], stamp) -> FaultState:
    """``/heli/fault_state`` of the core's :class:`~.core.PublishState` ``faults`` (id, spec,
    active), stamped ``stamp`` (builtin_interfaces/Time)."""
    msg = FaultState()
    msg.header.stamp = stamp
    msg.faults = [
        FaultMsg(id=i, description=description_msg(spec), active=on) for i, spec, on in faults
    ]
    return msg


def set_request(names: Sequence[str], values: Sequence[float]) -> SetParameters.Request:
    """``set_parameters`` of the sim's damping parameters ``names`` to ``values`` (doubles)."""
    request = SetParameters.Request()
    for name, value in zip(names, values):
        request.parameters.append(
            ParameterMsg(
                name=name,
                value=ParameterValue(
                    type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)
                ),
            )
        )
    return request


def param_float(value: ParameterValue) -> float | None:
    """A numeric rcl_interfaces/msg/ParameterValue (the sim's ``get_parameters`` answer) as a
    float, None if it is not a double or an integer (the damping sync then reads again)."""
    if value.type == ParameterType.PARAMETER_DOUBLE:
        return float(value.double_value)
    if value.type == ParameterType.PARAMETER_INTEGER:
        return float(value.integer_value)
    return None
