"""What the controller node calls, without DDS: the reference topic's parsing, the FDI mode's
per-sample sequence, the answer's ControllerState fields, the measurement age, and the purity of
the modules the node is an adapter of (no rclpy, no rosidl message classes)."""

from __future__ import annotations

import math
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from heli_common.contract.errors import MalformedMessage
from heli_common.contract.graph import CONTROLLER_STATE_PAIRS
from heli_smc_controller.core import build_core, controller_defaults, overflowed, state_fields
from heli_smc_controller.fdi_mode import FdiMode
from heli_smc_controller.reference import ExternalReference, joint_state_reference
from heli_smc_controller.watch import measurement_age


def reference_of(names, position, velocity, effort):
    """joint_state_reference of a JointState with these arrays (any object with its fields)."""
    msg = SimpleNamespace(name=names, position=position, velocity=velocity, effort=effort)
    return joint_state_reference(msg)


PURE = [
    'heli_smc_controller.params',
    'heli_smc_controller.core',
    'heli_smc_controller.reference',
    'heli_smc_controller.watch',
    'heli_smc_controller.fdi_mode',
]


@pytest.mark.parametrize('module', PURE)
def test_the_node_s_logic_imports_neither_rclpy_nor_message_classes(module):
    code = (
        f'import sys, {module}; '
        "bad = [m for m in ('rclpy', 'sensor_msgs', 'std_msgs', 'heli_interfaces') "
        'if m in sys.modules]; assert not bad, bad'
    )
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr


# -- /heli/reference -------------------------------------------------------------------------
def test_a_reference_in_any_joint_order_with_or_without_rates():
    r, rd, rdd = reference_of(['yaw', 'pitch'], [2.0, 1.0], [0.2, 0.1], [])
    assert r.tolist() == [1.0, 2.0] and rd == [0.1, 0.2] and rdd is None
    ref = ExternalReference([0.0, 0.0])
    ref.set(r, rd, rdd)
    assert [a.tolist() for a in ref(0.0)] == [[1.0, 2.0], [0.1, 0.2], [0.0, 0.0]]
    r, rd, rdd = reference_of(('pitch', 'yaw'), np.array([1.0, 2.0]), [], [3.0, 4.0])
    assert r.tolist() == [1.0, 2.0] and rd is None and rdd == [3.0, 4.0]


@pytest.mark.parametrize(
    'names,pos,vel,eff,says',
    [
        (['pitch', 'roll'], [0.0, 0.0], [], [], "joint names must be ['pitch', 'yaw']"),
        (['pitch', 'yaw'], [0.0], [], [], '2 names but 1 positions'),
        (['pitch', 'yaw'], [0.0, math.nan], [], [], 'non-finite position'),
        (['pitch', 'yaw'], [0.0, 0.0], [1.0], [], 'velocity/effort must be empty or'),
        (['pitch', 'yaw'], [0.0, 0.0], [], [1.0, 2.0, 3.0], 'velocity/effort must be empty or'),
    ],
)
def test_a_bad_reference_is_refused_with_the_node_s_texts(names, pos, vel, eff, says):
    with pytest.raises(MalformedMessage, match=says.replace('[', r'\[').replace(']', r'\]')):
        reference_of(names, pos, vel, eff)


def test_the_position_checks_say_what_joint_state_arrays_says():
    """The texts the node logged before (heli_common.wire.conversions.joint_state_arrays)."""
    from sensor_msgs.msg import JointState

    from heli_common.wire.conversions import joint_state_arrays

    for names, pos in ((['pitch', 'roll'], [0.0, 0.0]), (['yaw', 'pitch'], [0.0]),
                       (['yaw', 'pitch'], [math.inf, 0.0])):  # fmt: skip
        msg = JointState(name=names, position=pos)
        with pytest.raises(MalformedMessage) as theirs:
            joint_state_arrays(msg)
        with pytest.raises(MalformedMessage) as ours:
            joint_state_reference(msg)
        assert str(ours.value) == str(theirs.value)


def test_non_finite_rates_are_refused_by_the_external_reference():
    r, rd, rdd = reference_of(['pitch', 'yaw'], [0.0, 0.0], [math.nan, 0.0], [])
    with pytest.raises(ValueError, match='velocity'):
        ExternalReference([0.0, 0.0]).set(r, rd, rdd)


# -- the answer ------------------------------------------------------------------------------
def test_state_fields_are_the_contract_s_pairs_and_the_saturation_flag():
    core = build_core(controller_defaults())
    out = core.update(0.0, [0.0, 0.0])  # 1 and 2 rad steps: saturated at the start
    u0, u1, pairs, saturated = state_fields(out, out.u_raw, out.u)
    assert len(pairs) == len(CONTROLLER_STATE_PAIRS)
    names = dict(zip(CONTROLLER_STATE_PAIRS, pairs))
    assert names['measured'] is out.y and names['setpoint'] is out.r_set
    assert names['command_raw'] is out.u_raw and names['command'] == (u0, u1)
    assert (u0, u1) == (float(out.u[0]), float(out.u[1]))
    assert not saturated and not np.any(out.saturated)
    u0, u1, pairs, saturated = state_fields(out, np.array([30.0, 1.0]), np.array([24.0, 1.0]))
    assert saturated and (u0, u1) == (24.0, 1.0) and pairs[8].tolist() == [30.0, 1.0]
    assert state_fields(out, np.array([1.0, 30.0]), np.array([1.0, 15.0]))[3]
    assert not overflowed(out)
    with np.errstate(all='ignore'):  # 1e307 rad in 5 ms: an infinite rate estimate
        assert overflowed(core.update(0.005, [1e307, 0.0]))


def test_measurement_age_is_from_when_the_sample_was_due():
    assert math.isnan(measurement_age(10**9, 0, None))
    # the sample of plant time 2 s was due at wall 100 s: the one of 2.5 s at 100.5 s
    assert measurement_age(100_600_000_000, 2_500_000_000, (100 * 10**9, 2 * 10**9)) == (
        pytest.approx(0.1)
    )


# -- fdi.mode: one sample -------------------------------------------------------------------
def _imu_at(x):
    from heli_common.contract.params import package_defaults
    from heli_model.imu import ImuModel, ImuParams

    imu = ImuModel(
        ImuParams.from_mapping(package_defaults('heli_sim_node', 'sim.yaml', 'heli_sim_node'))
    )
    return imu.measure(np.asarray(x, dtype=float))


class _Compensation:
    """heli_fdi.compensation's three functions, made to act at once (the estimates themselves
    are heli_fdi's, test/fdi): a 0.2 rad pitch bias, a doubled command, a damping that grows."""

    def __init__(self):
        self.k = 0

    def compensate_measurement(self, out, y):
        return np.asarray(y, dtype=float) - [0.2, 0.0]

    def compensate_command(self, out, u_raw, v_max):
        return 2.0 * np.asarray(u_raw, dtype=float)

    def compensated_damping(self, out, b_nom):
        self.k += 1
        return b_nom + 0.001 * (self.k // 2)  # changes every second sample


@pytest.mark.parametrize('mode', ['monitor', 'active'])
def test_control_runs_fdi_compensation_core_and_command_in_the_loop_s_order(mode):
    """Bit for bit what the node did inline before: observe, damping into the law's nominal,
    core on the corrected measurement, compensated command, which is the FDI's u_prev at the
    next sample."""
    v = controller_defaults()
    core, twin = build_core(v), build_core(v)
    fdi, ref = FdiMode(mode, core.nominal), FdiMode(mode, twin.nominal)
    fdi._comp, ref._comp = _Compensation(), _Compensation()
    x = np.array([0.5, 0.2, 0.0, 0.0])
    lines = []
    for k in range(200):
        t, y, imu = k * 0.005, x[:2] + [0.001 * k, 0.0], _imu_at(x)
        step = fdi.control(core, t, y, imu)
        ref.observe(t, y, imu)
        b = ref.damping_update()
        if b is not None:
            twin.law.nominal = twin.nominal.replace(b_p=float(b[0]), b_y=float(b[1]))
            assert step.damping == f'active FTC: nominal damping B = {b.tolist()} N*m*s/rad'
        else:
            assert step.damping is None
        lines += [step.damping] if step.damping else []
        out = twin.update(t, ref.measurement(y))
        u_raw, u = ref.command(out.u_raw, out.u)
        ref.sent(u)
        assert step.fdi_dropped is None and step.dropped is None
        for a, b in ((step.out.y, out.y), (step.out.u, out.u), (step.u, u), (step.u_raw, u_raw)):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(fdi.u_prev, u)
        np.testing.assert_array_equal(fdi.out.residual, ref.out.residual)
    if mode == 'active':  # what the law saw and what was sent are the compensated ones
        np.testing.assert_allclose(step.out.y, y - [0.2, 0.0])
        np.testing.assert_array_equal(step.u_raw, 2.0 * step.out.u_raw)
        assert len(lines) == 100 and core.law.nominal.b_p == twin.law.nominal.b_p
        assert core.law.nominal.b_p == pytest.approx(core.nominal.b_p + 0.1)
    else:
        np.testing.assert_array_equal(step.out.y, y)
        assert not lines and core.law.nominal == core.nominal


def test_control_drops_a_non_finite_measurement_with_both_reasons():
    core = build_core(controller_defaults())
    fdi = FdiMode('active', core.nominal)
    step = fdi.control(core, 0.0, [math.nan, 0.0], _imu_at([0.0, 0.0, 0.0, 0.0]))
    assert step.fdi_dropped is not None and step.fdi_dropped.startswith('FDI sample dropped: ')
    assert step.dropped.startswith('measurement dropped: non-finite measurement')
    assert step.out is None and step.u is None and fdi.u_prev is None
    assert core.last is None  # nothing changed in the core


def test_control_without_an_imu_sample_holds_the_fdi_and_still_controls():
    core = build_core(controller_defaults())
    fdi = FdiMode('monitor', core.nominal)
    step = fdi.control(core, 0.0, [0.0, 0.0], None)
    assert step.out is not None and fdi.out is None and fdi.skipped == 1
    assert step.fdi_dropped is None and step.dropped is None


def test_a_new_damping_goes_into_the_law_s_nominal_and_is_reported(monkeypatch):
    """The damping estimate itself is heli_fdi's (test/fdi); here: what control does with it."""
    core = build_core(controller_defaults())
    fdi = FdiMode('active', core.nominal)
    monkeypatch.setattr(fdi, 'damping_update', lambda: np.array([1.25, 0.5]))
    step = fdi.control(core, 0.0, [0.0, 0.0], _imu_at([0.0, 0.0, 0.0, 0.0]))
    assert step.damping == 'active FTC: nominal damping B = [1.25, 0.5] N*m*s/rad'
    assert (core.law.nominal.b_p, core.law.nominal.b_y) == (1.25, 0.5)
    assert core.nominal.b_p != 1.25  # the core's own nominal (and saturation) unchanged
    assert core.law.nominal.j_eq_p == core.nominal.j_eq_p
