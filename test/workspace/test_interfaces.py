"""heli_interfaces: every type builds and imports,
and survives a real two-process DDS round trip."""

import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent


def test_every_interface_imports_with_fields():
    from heli_interfaces.msg import (
        ControllerState,
        Fault,
        FaultDescription,
        FaultState,
        MotorVoltages,
    )
    from heli_interfaces.srv import ClearFaults, InjectFault

    assert set(MotorVoltages.get_fields_and_field_types()) == {'header', 'pitch', 'yaw'}
    cs = ControllerState()
    assert cs.reference.shape == (2,) and cs.command.shape == (2,)
    assert FaultDescription.TARGET_SENSOR == 'sensor' and FaultDescription.MODEL_STUCK == 'stuck'
    assert Fault().description.magnitude == [] or len(Fault().description.magnitude) == 0
    assert FaultState().faults == []
    assert set(InjectFault.Request.get_fields_and_field_types()) == {'fault'}
    assert set(InjectFault.Response.get_fields_and_field_types()) == {'success', 'message', 'id'}
    assert set(ClearFaults.Request.get_fields_and_field_types()) == {'ids'}


def test_interface_text_installed_for_bag_definitions():
    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory('heli_interfaces'))
    for name in ('MotorVoltages', 'ControllerState', 'FaultDescription', 'Fault', 'FaultState'):
        assert (share / 'msg' / f'{name}.msg').is_file(), name
    for name in ('InjectFault', 'ClearFaults'):
        assert (share / 'srv' / f'{name}.srv').is_file(), name


def _samples():
    from heli_interfaces import msg

    mv = msg.MotorVoltages(pitch=6.77, yaw=-2.06)
    mv.header.stamp.sec, mv.header.stamp.nanosec, mv.header.frame_id = 25, 5_000_000, 'heli'
    cs = msg.ControllerState(law='super_twisting', saturated=True)
    for i, field in enumerate(
        [
            'reference',
            'reference_rate',
            'reference_accel',
            'measured',
            'rate_estimate',
            'error',
            'error_rate',
            'sliding',
            'command_raw',
            'command',
        ]
    ):
        setattr(cs, field, np.array([i + 0.25, -i - 0.5]))
    fd = msg.FaultDescription(
        target='actuator',
        model='multiplicative',
        magnitude=[0.3, 0.1],
        start=25.0,
        duration=2.5,
        seed=7,
    )
    fault = msg.Fault(id=42, description=fd, active=True)
    fs = msg.FaultState(faults=[fault, msg.Fault(id=43, description=fd, active=False)])
    fs.header.stamp.sec = 30
    return [mv, cs, fd, fault, fs]


def _equal(a, b):
    for name in a.get_fields_and_field_types():
        va, vb = getattr(a, name), getattr(b, name)
        if hasattr(va, 'get_fields_and_field_types'):
            _equal(va, vb)
        elif isinstance(va, list) and va and hasattr(va[0], 'get_fields_and_field_types'):
            assert len(va) == len(vb), name
            for x, y in zip(va, vb):
                _equal(x, y)
        else:
            np.testing.assert_array_equal(np.asarray(va), np.asarray(vb), err_msg=name)


@pytest.mark.ros
def test_two_process_round_trip_of_every_message_and_service(graph, probe):
    from heli_interfaces import srv

    peer = graph.start(sys.executable, str(HERE / 'echo_peer.py'))
    assert peer.wait_for_output('echo peer ready', 30), peer.output()
    samples = _samples()
    got = {}
    pubs = {}
    for m in samples:
        name = type(m).__name__
        pubs[name] = probe.node.create_publisher(type(m), f'/rt/{name}', 10)
        probe.node.create_subscription(
            type(m), f'/rt/{name}/echo', lambda x, n=name: got.setdefault(n, x), 10
        )
    # publish until each echo came back (discovery takes 0-3 s); then compare field by field
    for m in samples:
        name = type(m).__name__
        ok = probe.spin_until(lambda: name in got or pubs[name].publish(m) or False, 30)
        assert ok, f'no echo of {name}'
        _equal(m, got[name])

    inject = probe.node.create_client(srv.InjectFault, '/rt/inject')
    clear = probe.node.create_client(srv.ClearFaults, '/rt/clear')
    assert inject.wait_for_service(timeout_sec=30) and clear.wait_for_service(timeout_sec=30)
    req = srv.InjectFault.Request(fault=samples[2])
    fut = inject.call_async(req)
    assert probe.spin_until(fut.done, 20)
    resp = fut.result()
    assert resp.success and resp.id == 2007
    assert resp.message == 'actuator/multiplicative/[0.3, 0.1]/25.0/2.5'
    fut = clear.call_async(srv.ClearFaults.Request(ids=[1, 5]))
    assert probe.spin_until(fut.done, 20)
    assert list(fut.result().cleared) == [2, 6] and fut.result().message == 'cleared 2'
    assert peer.stop() == 0
