"""``heli_interfaces/msg/FdiState`` from an :class:`~heli_fdi.fdi.FdiOutput` (adapter, no rclpy).

What the controller (``fdi.mode`` monitor/active) and ``heli_fdi_node`` publish on
``/heli/fdi_state`` once per processed sample. Names (location, model, channels) are those of
:meth:`FdiOutput.element`, so the message and the pure loop's documents say the same thing.
"""

from __future__ import annotations

from heli_common.wire.conversions import ns_to_stamp
from heli_fdi.fdi import CHANNELS, ESTIMATE_FIELDS, FdiOutput
from heli_interfaces.msg import FdiState

__all__ = ['fdi_state_message']


def fdi_state_message(
    out: FdiOutput, stamp_ns: int, *, mode: str = '', compensating: bool | None = None
) -> FdiState:
    """The ``FdiState`` of one unbatched FDI sample.

    Args:
        out: the core's output for the sample (batch shape ``()``).
        stamp_ns: the measurement's stamp, integer ns (``header.stamp``).
        mode: the controller's ``fdi.mode``; empty from heli_fdi_node.
        compensating: overrides the core's ``compensating`` (the controller in monitor mode
            compensates nothing); None keeps it.

    The detection time is the first alarm's sample time ``t = stamp·1e-9`` back in ns (exact:
    the core's times are the stamps in s).
    """
    doc = out.element()
    fault, est = doc['fault'], doc['fault']['estimate']
    msg = FdiState()
    ns_to_stamp(stamp_ns, msg.header.stamp)
    msg.mode = mode
    msg.alarm = doc['alarm']
    msg.detected = doc['detected']
    if doc['t_detect'] is not None:
        ns_to_stamp(round(doc['t_detect'] * 1e9), msg.detect_time)
    msg.isolated = doc['isolated']
    msg.location = fault['location']
    msg.model = fault['model']
    msg.axes = [a in fault['axes'] for a in ('pitch', 'yaw')]
    msg.compensating = fault['compensating'] if compensating is None else bool(compensating)
    for key, name in ESTIMATE_FIELDS[fault['location']].items():
        setattr(msg, name, est[key])  # the others stay zero
    msg.channels = list(CHANNELS)
    msg.residuals = [doc['residuals'][c] for c in CHANNELS]
    msg.statistics = [doc['statistics'][c] for c in CHANNELS]
    msg.threshold = float(doc['threshold'])
    msg.imu_pitch = doc['imu']['pitch']
    msg.imu_rates = doc['imu']['rates']
    return msg
