"""Fault detection, isolation and estimation for the 2-DOF helicopter (pure NumPy, no rclpy).

One :class:`FdiCore` is stepped once per sample with what the node receives (all stamped by the
message stamps, so lockstep runs are deterministic): the measured angles ``y`` (encoders after
sensor faults), the IMU reading, and the command ``u`` the controller sent for the previous
sample. Every array may carry leading batch axes ``(...)`` (one loop per batch element), so a
Monte-Carlo run steps many detectors at once.

Residuals (six channels, ``CHANNELS``)
--------------------------------------
1. ``angle_pitch``: ``y_θ − θ̂``, encoder pitch minus the IMU pitch ``θ̂`` of a complementary
   filter (gyro ``q`` integrated, pulled towards the accelerometer pitch ``atan2(f_x, −f_z)`` with
   time constant ``complementary_tau``). Absolute: gravity is a pitch reference.
2. ``angle_yaw``: ``y_ψ − ψ_dr − ref_ψ``: encoder yaw minus the gyro dead reckoning ``ψ_dr``
   (``ψ̇ = r cos θ̂ − p sin θ̂`` integrated, started at the first encoder reading), less a slow
   reference ``ref_ψ`` (a low-pass with ``yaw_reference_tau`` that absorbs the gyro drift while no
   fault is suspected, frozen from a detection on). Yaw is relative: see :mod:`heli_model.imu`.
3. ``rate_pitch``, ``rate_yaw``: encoder rates (backward difference) minus gyro rates (mean over
   the same interval), both through the same first-order low-pass (``rate_filter_tau``).
4. ``model_pitch``, ``model_yaw``: generalised-momentum observer (De Luca & Mattone 2003) on the
   nominal model, eqs 7–14, driven by the IMU only (θ̂, gyro rates) and the command: with
   ``p = [J_θ θ̇, J_ψ(θ) ψ̇]`` (eqs 11–12) the Lagrangian of eqs 1–4 gives
   ``ṗ = K u − q(x) + [0, −2 m l² sin θ cos θ θ̇ ψ̇]`` (eqs 9–10, 13–14), and the residual
   ``r = K_O (p − p₀ − ∫(K u − q + … + r) dt)`` follows the unmodelled torque through a first-order
   lag ``K_O/(s + K_O)``: ``r ≈ −K (l ⊙ u)`` for a loss of effectiveness (eq 18), ``−K l ⊙ V_max``
   for the additive actuator fault, ``−ΔB ⊙ [θ̇, ψ̇]`` for a damping change (eqs 49–50), N·m.
   No encoder enters, so an encoder fault leaves these two channels quiet.

Decision rule (windowed test with a union bound)
------------------------------------------------
Each channel's moving mean over ``window`` seconds, ``m_c``, is normalised by ``σ_c`` (the
fault-free standard deviation of that mean, calibrated by ``heli_fdi_eval --calibrate`` and stored
in ``config/fdi.yaml``, times ``sigma_margin``); an alarm is raised when ``|m_c|/σ_c > h`` on any
channel after ``arm_time``. With ``h = Φ⁻¹(1 − α/2)`` and
``α = FA / (3600 s · rate · n_channels)``, the union bound over all tests (one per channel per
sample, correlated or not) gives ``E[false alarms per hour] ≤ FA`` whenever each normalised mean
is Gaussian with unit (or smaller) variance under no fault. ``FA`` is ``false_alarms_per_hour``
(see :func:`threshold`).

Isolation (``isolation_window`` s after the first alarm, from the channels that fired)
------------------------------------------------------------------------------------
=================================  =====================  =========================================
angle/rate channels                model channels         isolated as
=================================  =====================  =========================================
fired (axes: those that fired)     quiet                  ``sensor`` (encoder) on those axes
fired                              fired                  ``imu`` (the redundant sensor is wrong)
quiet                              fired                  ``actuator`` or ``component``: regression
=================================  =====================  =========================================

Actuator vs component, and the model, by least squares on the model residual from the detection
on (exponential forgetting ``estimate_tau``), regressors through the observer's own lag:
``actuator multiplicative`` ``r = −K diag(u) l``; ``actuator additive`` ``r = −K diag(V_max) l``;
``component`` ``r = −diag(θ̇, ψ̇) Φ``. The hypothesis with the smallest residual sum of squares
wins (ties within ``tie_tolerance``: the order just given). At a constant set-point the two
actuator models are indistinguishable (both are a constant torque loss) and a damping change has
no effect at all (SPEC 7.5); the estimate then is the equivalent loss at that operating point.
Axes: the parameters beyond ``min_loss`` / ``min_damping``.

A sensor fault isolated on one axis gains another axis when that axis's angle or rate channel
fires later (a slow drift crosses the thresholds at different times). Sensor magnitude: the
residual of an isolated axis is tracked by a low-pass (``bias_tau``; this is
the compensation's bias ``b̂(t)``, which follows drifts too) and fitted as additive (``r = b``),
multiplicative (``r = b x̂``, ``x̂`` the IMU angle) or drift (``r = c + d (t − t_d)``).

References
----------
The paper (``shared/paper``): eqs 7–14 (model), 17 (sensor fault), 18 (actuator fault),
49–50 (component fault). A. De Luca, R. Mattone, "Sensorless robot collision detection and hybrid
force/motion control", ICRA 2005 (momentum observer); M. Basseville, I. Nikiforov, "Detection of
Abrupt Changes", Prentice Hall 1993, §2 (windowed tests and their false-alarm rates).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from heli_model.imu import euler_rates_from_gyro, pitch_from_accel
from heli_model.model import HeliParams, generalized_forces, inertia, input_matrix

__all__ = [
    'CHANNELS',
    'LOCATIONS',
    'ESTIMATE_FIELDS',
    'FdiConfig',
    'FdiCore',
    'FdiOutput',
    'threshold',
    'normal_quantile',
]

CHANNELS = ('angle_pitch', 'angle_yaw', 'rate_pitch', 'rate_yaw', 'model_pitch', 'model_yaw')
AXES = ('pitch', 'yaw')
#: Location codes of :attr:`FdiOutput.location` (index -> name).
LOCATIONS = ('none', 'sensor', 'imu', 'actuator', 'component')
#: Model names per location (index -> name) of :attr:`FdiOutput.model`.
SENSOR_MODELS = ('additive', 'multiplicative', 'drift')
PLANT_MODELS = ('multiplicative', 'additive', 'multiplicative')  # am, aa, component (phi)
_SENSOR_ESTIMATES = {
    'bias': 'bias',
    'additive': 'sensor_additive',
    'multiplicative': 'sensor_multiplicative',
    'drift_rate': 'sensor_drift_rate',
}
#: Per isolated location, the estimates of :meth:`FdiOutput.element` (``fault.estimate`` keys,
#: also metrics.json's) and the ``heli_interfaces/FdiState`` fields that carry them.
ESTIMATE_FIELDS = {
    'none': {},
    'sensor': _SENSOR_ESTIMATES,
    'imu': _SENSOR_ESTIMATES,
    'actuator': {'loss': 'loss'},
    'component': {'damping_delta': 'damping_delta'},
}
#: the residual channels of :data:`CHANNELS` by kind, each ``[pitch, yaw]``
_ANGLE, _RATE, _MODEL = slice(0, 2), slice(2, 4), slice(4, 6)


def normal_quantile(p: float) -> float:
    """Standard normal quantile ``Φ⁻¹(p)`` for ``0 < p < 1``
    (bisection on ``erfc``, |err| < 1e-12)."""
    if not 0.0 < p < 1.0:
        msg = f'p must lie in (0, 1), got {p}'
        raise ValueError(msg)
    lo, hi = -40.0, 40.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if 0.5 * math.erfc(-mid / math.sqrt(2.0)) < p:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def threshold(
    false_alarms_per_hour: float, rate_hz: float, n_channels: int = len(CHANNELS)
) -> float:
    """Alarm threshold ``h`` on ``|m_c|/σ_c`` for a false-alarm budget (union bound).

    One two-sided test per channel per sample: ``rate_hz · 3600 · n_channels`` tests an hour, each
    with false-alarm probability ``α = FA / (3600 rate n)``, so the expected number of false alarms
    per hour is at most ``FA`` (Boole's inequality needs no independence between tests).

    Args:
        false_alarms_per_hour: ``FA`` > 0.
        rate_hz: test rate (the sample rate), Hz.
        n_channels: channels tested.
    """
    if not (false_alarms_per_hour > 0 and rate_hz > 0 and n_channels > 0):
        msg = 'false_alarms_per_hour, rate_hz and n_channels must be > 0'
        raise ValueError(msg)
    alpha = false_alarms_per_hour / (3600.0 * rate_hz * n_channels)
    return normal_quantile(1.0 - 0.5 * alpha)


@dataclass(frozen=True)
class FdiConfig:
    """Tuning of :class:`FdiCore` (defaults in ``config/fdi.yaml``, names ``fdi.*``).

    Attributes:
        rate_hz: sample rate, Hz.
        complementary_tau: s, pitch complementary filter (accelerometer weight ``dt/τ``).
        yaw_reference_tau: s, slow reference of the yaw residual (absorbs gyro drift).
        rate_filter_tau: s, low-pass of both rate estimates in the rate residual.
        observer_gain: ``K_O``, 1/s, momentum observer bandwidth.
        window: s, moving-mean window of the test.
        false_alarms_per_hour: FA budget of the union bound.
        sigma: shape (6,), σ_c of the window means per channel (rad, rad, rad/s, rad/s, N·m, N·m).
        sigma_margin: factor on ``sigma`` (≥ 1: more conservative).
        arm_time: s after the first sample before alarms may be raised.
        isolation_window: s after the first alarm during which fired channels are collected.
        estimate_tau: s, forgetting time of the actuator/component regression.
        estimate_min_time: s after detection before actuator/component estimates are applied.
        bias_tau: s, low-pass of the sensor residual (compensation's bias estimate).
        tie_tolerance: relative RSS difference below which hypotheses tie.
        min_loss: smallest loss l (actuator) reported as a faulty axis.
        min_damping: smallest |ΔB| (N·m·s/rad) reported as a faulty axis.
        max_loss: the compensation uses at most this l̂ (u/(1 − l̂) stays bounded).
    """

    rate_hz: float
    complementary_tau: float
    yaw_reference_tau: float
    rate_filter_tau: float
    observer_gain: float
    window: float
    false_alarms_per_hour: float
    sigma: np.ndarray
    sigma_margin: float
    arm_time: float
    isolation_window: float
    estimate_tau: float
    estimate_min_time: float
    bias_tau: float
    tie_tolerance: float
    min_loss: float
    min_damping: float
    max_loss: float

    KEYS = (
        'rate_hz',
        'complementary_tau',
        'yaw_reference_tau',
        'rate_filter_tau',
        'observer_gain',
        'window',
        'false_alarms_per_hour',
        'sigma_margin',
        'arm_time',
        'isolation_window',
        'estimate_tau',
        'estimate_min_time',
        'bias_tau',
        'tie_tolerance',
        'min_loss',
        'min_damping',
        'max_loss',
    )

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], prefix: str = 'fdi.') -> 'FdiConfig':
        """Build from flattened parameters; ``sigma.<channel>`` per channel.

        Raises:
            KeyError: a parameter is missing. ValueError: a value is not > 0 and finite
                (``arm_time`` may be 0; ``max_loss`` must lie in (0, 1)).
        """
        kw: dict[str, Any] = {}
        for key in cls.KEYS:
            name = prefix + key
            if name not in values:
                msg = f'missing FDI parameter {name}'
                raise KeyError(msg)
            v = float(values[name])
            ok = math.isfinite(v) and (v >= 0 if key == 'arm_time' else v > 0)
            if not ok:
                msg = f'{name} must be finite and > 0, got {values[name]}'
                raise ValueError(msg)
            kw[key] = v
        if not kw['max_loss'] < 1.0:
            msg = f'{prefix}max_loss must be < 1, got {kw["max_loss"]}'
            raise ValueError(msg)
        sig = []
        for ch in CHANNELS:
            name = f'{prefix}sigma.{ch}'
            if name not in values:
                msg = f'missing FDI parameter {name}'
                raise KeyError(msg)
            v = float(values[name])
            if not (math.isfinite(v) and v > 0):
                msg = f'{name} must be finite and > 0, got {values[name]}'
                raise ValueError(msg)
            sig.append(v)
        return cls(sigma=np.array(sig), **kw)

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def window_samples(self) -> int:
        return max(1, int(round(self.window * self.rate_hz)))

    @property
    def threshold(self) -> float:
        """``h`` of the decision rule (:func:`threshold`)."""
        return threshold(self.false_alarms_per_hour, self.rate_hz)


@dataclass
class FdiOutput:
    """What one :meth:`FdiCore.update` concluded; arrays over the batch shape ``(...)``.

    Attributes:
        t: s, sample time.
        residual: (..., 6) raw residuals of :data:`CHANNELS`.
        statistic: (..., 6) ``|m_c|/σ_c``.
        threshold: h.
        alarm: (...) bool, a channel is above h at this sample.
        detected: (...) bool, a fault has been detected (latched).
        t_detect: (...) s, time of the first alarm (NaN before).
        isolated: (...) bool, the isolation decision has been made (latched).
        location: (...) int, index into :data:`LOCATIONS`.
        model: (...) int, index into :data:`SENSOR_MODELS` (sensor, imu) or :data:`PLANT_MODELS`.
        axes: (..., 2) bool, faulty axes [pitch, yaw].
        bias: (..., 2) rad, sensor residual tracked (the compensation's b̂(t)) on isolated axes.
        sensor_fit: (..., 3, 2) fitted sensor magnitudes
            [additive b, multiplicative b, drift rate].
        loss: (..., 2) actuator loss l̂ (multiplicative model: u_f = (1 − l̂) u; additive: l̂ V_max).
        damping_delta: (..., 2) N·m·s/rad, ΔB̂ = B − B_nom (component).
        theta_imu: (...) rad, the IMU pitch estimate.
        rates_imu: (..., 2) rad/s, gyro-derived [θ̇, ψ̇].
    """

    t: float
    residual: np.ndarray
    statistic: np.ndarray
    threshold: float
    alarm: np.ndarray
    detected: np.ndarray
    t_detect: np.ndarray
    isolated: np.ndarray
    location: np.ndarray
    model: np.ndarray
    axes: np.ndarray
    bias: np.ndarray
    sensor_fit: np.ndarray
    loss: np.ndarray
    damping_delta: np.ndarray
    theta_imu: np.ndarray
    rates_imu: np.ndarray
    applicable: np.ndarray

    def element(self, index=()) -> dict[str, Any]:
        """One batch element as a JSON-ready dict (the node's ``/heli/fdi_state``)."""

        def pick(a):
            return np.asarray(a)[index]

        loc = LOCATIONS[int(pick(self.location))]
        mdl_i = int(pick(self.model))
        if loc in ('sensor', 'imu'):
            mdl = SENSOR_MODELS[mdl_i]
        elif loc == 'actuator':
            mdl = ('multiplicative', 'additive')[min(mdl_i, 1)]
        elif loc == 'component':
            mdl = 'additive'
        else:
            mdl = ''
        axes = [a for a, f in zip(AXES, pick(self.axes)) if f] if loc != 'none' else []
        td = float(pick(self.t_detect))
        est: dict[str, Any] = {}
        if loc in ('sensor', 'imu'):
            fit = pick(self.sensor_fit)
            est = {
                'bias': pick(self.bias).tolist(),
                'additive': fit[0].tolist(),
                'multiplicative': fit[1].tolist(),
                'drift_rate': fit[2].tolist(),
            }
        elif loc == 'actuator':
            est = {'loss': pick(self.loss).tolist()}
        elif loc == 'component':
            est = {'damping_delta': pick(self.damping_delta).tolist()}
        return {
            't': self.t,
            'alarm': bool(pick(self.alarm)),
            'detected': bool(pick(self.detected)),
            't_detect': td if math.isfinite(td) else None,
            'isolated': bool(pick(self.isolated)),
            'fault': {
                'location': loc,
                'model': mdl,
                'axes': axes,
                'estimate': est,
                'compensating': bool(pick(self.applicable)),
            },
            'residuals': dict(zip(CHANNELS, (float(v) for v in pick(self.residual)))),
            'statistics': dict(zip(CHANNELS, (float(v) for v in pick(self.statistic)))),
            'threshold': self.threshold,
            'imu': {
                'pitch': float(pick(self.theta_imu)),
                'rates': [float(v) for v in pick(self.rates_imu)],
            },
        }


def _lowpass(state, target, a):
    return state + a * (target - state)


class FdiCore:
    """Residuals, decision, isolation and estimation, one sample per :meth:`update`.

    Args:
        config: tuning.
        nominal: nominal model (eqs 7–14), e.g. ``HeliParams.from_mapping(v, prefix='model.')``.
        shape: batch shape (``()`` for one loop).
    """

    def __init__(
        self, config: FdiConfig, nominal: HeliParams, shape: tuple[int, ...] = ()
    ) -> None:
        self.config = config
        self.nominal = nominal
        self.shape = tuple(shape)
        self.h = config.threshold
        self.sigma = config.sigma * config.sigma_margin
        self.K = np.asarray(input_matrix(nominal), dtype=float)  # (2, 2)
        self.v_max = np.array([float(nominal.v_max_p), float(nominal.v_max_y)])
        self.b_nom = np.array([float(nominal.b_p), float(nominal.b_y)])
        self.reset()

    # -- state ----------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget everything; the next sample initialises the filters."""
        sh = self.shape
        n = self.config.window_samples
        self.k = 0
        self.t0: float | None = None
        self.t_prev: float | None = None
        self.theta = np.zeros(sh)
        self.psi_dr = np.zeros(sh)
        self.ref = np.zeros(sh + (2,))
        self.rates_prev = np.zeros(sh + (2,))
        self.y_prev = np.zeros(sh + (2,))
        self.rate_enc_f = np.zeros(sh + (2,))
        self.rate_gyro_f = np.zeros(sh + (2,))
        self.p0 = np.zeros(sh + (2,))
        self.integral = np.zeros(sh + (2,))
        self.r_model = np.zeros(sh + (2,))
        self.f_prev = np.zeros(sh + (2,))
        self.ring = np.zeros((n,) + sh + (6,))
        self.ring_sum = np.zeros(sh + (6,))
        self.detected = np.zeros(sh, dtype=bool)
        self.t_detect = np.full(sh, np.nan)
        self.fired = np.zeros(sh + (6,), dtype=bool)
        self.isolated = np.zeros(sh, dtype=bool)
        self.location = np.zeros(sh, dtype=int)
        self.model = np.zeros(sh, dtype=int)
        self.axes = np.zeros(sh + (2,), dtype=bool)
        self.bias = np.zeros(sh + (2,))
        # regressors through the observer lag, (..., 3 hypotheses, 2 rows, 2 params)
        self.phi_f = np.zeros(sh + (3, 2, 2))
        self.A = np.zeros(sh + (3, 2, 2))
        self.g = np.zeros(sh + (3, 2))
        self.rr = np.zeros(sh)
        self.theta_hat = np.zeros(sh + (3, 2))
        # sensor fit sums (..., 2 axes): Σw, Σr, Σr², Σx, Σx², Σxr, Στ, Στ², Στr
        self.sfit = np.zeros(sh + (2, 9))
        self.sensor_fit = np.zeros(sh + (3, 2))
        self.loss = np.zeros(sh + (2,))
        self.damping_delta = np.zeros(sh + (2,))

    # -- model ----------------------------------------------------------------------------
    def _momentum_and_force(self, theta, rates):
        """``p = [J_θ θ̇, J_ψ ψ̇]`` and the state part of ``ṗ`` (without ``K u``), N·m·s, N·m."""
        p = self.nominal
        x = np.stack(
            np.broadcast_arrays(theta, 0.0 * theta, rates[..., 0], rates[..., 1]), axis=-1
        )
        j_th, j_ps = inertia(p, theta)
        q_th, q_ps = generalized_forces(p, x)
        ml2 = p.m_heli * p.l_cm**2
        jdot = -2.0 * ml2 * np.sin(theta) * np.cos(theta) * rates[..., 0] * rates[..., 1]
        mom = np.stack([j_th * rates[..., 0], j_ps * rates[..., 1]], axis=-1)
        force = np.stack([-q_th, -q_ps + jdot], axis=-1)
        return mom, force

    # -- one sample -------------------------------------------------------------------------
    def update(self, t: float, y, gyro, accel, u_prev=None) -> FdiOutput:
        """One sample at stamp time ``t`` (s).

        Args:
            t: sample time, s (the measurement's stamp).
            y: (..., 2) measured angles [θ, ψ], rad (after any sensor fault).
            gyro: (..., 3) IMU angular rate [p, q, r], rad/s.
            accel: (..., 3) IMU specific force, m/s².
            u_prev: (..., 2) the command sent for the previous sample (held over
                ``[t_{k−1}, t_k)``), V; None at the first sample.

        Raises:
            ValueError: non-finite input, or ``t`` not after the previous sample.
        """
        cfg = self.config
        y = np.asarray(y, dtype=float)
        gyro = np.asarray(gyro, dtype=float)
        accel = np.asarray(accel, dtype=float)
        for name, arr in (('y', y), ('gyro', gyro), ('accel', accel)):
            if not np.all(np.isfinite(arr)):
                msg = f'non-finite {name} {arr.tolist()}'
                raise ValueError(msg)
        t = float(t)
        theta_acc = pitch_from_accel(accel)
        if self.t_prev is None:
            return self._first(t, y, gyro, theta_acc)
        dt = t - self.t_prev
        if not dt > 0:
            msg = f'sample time {t} s is not after the previous one ({self.t_prev} s)'
            raise ValueError(msg)
        u = np.zeros(self.shape + (2,)) if u_prev is None else np.asarray(u_prev, dtype=float)
        if not np.all(np.isfinite(u)):
            msg = f'non-finite command {u.tolist()}'
            raise ValueError(msg)
        self.k += 1

        # IMU pitch (complementary filter) and rates
        rates_q = euler_rates_from_gyro(gyro, self.theta)
        theta_pred = self.theta + 0.5 * dt * (self.rates_prev[..., 0] + rates_q[..., 0])
        a_c = min(1.0, dt / cfg.complementary_tau)
        self.theta = _lowpass(theta_pred, theta_acc, a_c)
        rates = euler_rates_from_gyro(gyro, self.theta)
        self.psi_dr = self.psi_dr + 0.5 * dt * (self.rates_prev[..., 1] + rates[..., 1])

        # 1-2: angle residuals (pitch absolute, yaw against the slow reference)
        raw = np.stack([y[..., 0] - self.theta, y[..., 1] - self.psi_dr], axis=-1)
        a_ref = min(1.0, dt / cfg.yaw_reference_tau)
        follow = ~self.detected
        ref_yaw = np.where(
            follow, _lowpass(self.ref[..., 1], raw[..., 1], a_ref), self.ref[..., 1]
        )
        self.ref = np.stack([np.zeros_like(ref_yaw), ref_yaw], axis=-1)
        r_angle = raw - self.ref

        # 3: rate residuals, same filter on both estimates
        a_r = min(1.0, dt / cfg.rate_filter_tau)
        self.rate_enc_f = _lowpass(self.rate_enc_f, (y - self.y_prev) / dt, a_r)
        self.rate_gyro_f = _lowpass(self.rate_gyro_f, 0.5 * (rates + self.rates_prev), a_r)
        r_rate = self.rate_enc_f - self.rate_gyro_f

        # 4: momentum observer (trapezoidal state part, exact zero-order hold of u)
        mom, force = self._momentum_and_force(self.theta, rates)
        ku = np.einsum('ij,...j->...i', self.K, u)
        self.integral = self.integral + dt * (ku + 0.5 * (self.f_prev + force) + self.r_model)
        self.r_model = cfg.observer_gain * (mom - self.p0 - self.integral)
        self.f_prev = force

        residual = np.concatenate([r_angle, r_rate, self.r_model], axis=-1)
        slot = self.k % self.ring.shape[0]
        self.ring_sum = self.ring_sum + residual - self.ring[slot]
        self.ring[slot] = residual
        if slot == 0:  # refresh the running sum now and then (no drift of rounding errors)
            self.ring_sum = self.ring.sum(axis=0)
        filled = self.k >= self.ring.shape[0]
        mean = self.ring_sum / self.ring.shape[0]
        stat = np.abs(mean) / self.sigma
        armed = filled and (t - self.t0) >= cfg.arm_time
        over = (stat > self.h) & armed
        alarm = np.any(over, axis=-1)

        # detection (latched) and isolation
        new = alarm & ~self.detected
        if np.any(new):
            self.t_detect = np.where(new, t, self.t_detect)
            self.detected = self.detected | new
            self.bias = np.where(new[..., None], mean[..., _ANGLE], self.bias)
            self.A = np.where(new[..., None, None, None], 0.0, self.A)
            self.g = np.where(new[..., None, None], 0.0, self.g)
            self.rr = np.where(new, 0.0, self.rr)
            self.sfit = np.where(new[..., None, None], 0.0, self.sfit)
        collecting = self.detected & ~self.isolated
        self.fired = self.fired | (over & collecting[..., None])
        decide = collecting & (t - self.t_detect >= cfg.isolation_window - 1e-9)
        if np.any(decide):
            self._isolate(decide)
        # a sensor fault reaching another axis later (a slow drift) adds that axis
        late = self.isolated & ~decide & ((self.location == 1) | (self.location == 2))
        if np.any(late):
            more = over[..., _ANGLE] | over[..., _RATE]
            self.axes = np.where(late[..., None], self.axes | more, self.axes)

        # regressors through the observer's lag (every sample, so they are ready at detection)
        phi = self._regressors(u, self.rates_prev)
        a_o = min(1.0, cfg.observer_gain * dt)
        self.phi_f = _lowpass(self.phi_f, phi, a_o)
        self._estimate(t, dt, raw, y)
        self.t_prev = t
        self.y_prev = y
        self.rates_prev = rates
        return self._output(t, residual, stat, alarm)

    def _first(self, t, y, gyro, theta_acc) -> FdiOutput:
        self.t0 = self.t_prev = t
        self.theta = np.broadcast_to(theta_acc, self.shape).astype(float)
        rates = euler_rates_from_gyro(gyro, self.theta)
        self.rates_prev = np.broadcast_to(rates, self.shape + (2,)).astype(float)
        self.psi_dr = np.broadcast_to(y[..., 1], self.shape).astype(float)
        self.ref = np.zeros(self.shape + (2,))
        self.ref[..., 1] = 0.0
        self.y_prev = np.broadcast_to(y, self.shape + (2,)).astype(float)
        self.rate_enc_f = np.zeros(self.shape + (2,))
        self.rate_gyro_f = np.zeros(self.shape + (2,))
        self.rate_gyro_f = np.broadcast_to(rates, self.shape + (2,)).astype(float)
        self.rate_enc_f = self.rate_gyro_f.copy()
        mom, force = self._momentum_and_force(self.theta, self.rates_prev)
        self.p0 = mom
        self.f_prev = force
        zero = np.zeros(self.shape + (6,))
        return self._output(t, zero, zero, np.zeros(self.shape, dtype=bool))

    def _regressors(self, u, rates):
        """Per hypothesis the matrix Φ with ``r = Φ θ``: (..., 3, 2, 2)."""
        sh = np.broadcast_shapes(np.shape(u)[:-1], self.shape)
        k = self.K
        am = -k * np.broadcast_to(u, sh + (2,))[..., None, :]  # −K diag(u)
        aa = np.broadcast_to(-k * self.v_max[None, :], sh + (2, 2))  # −K diag(V_max)
        r = np.broadcast_to(rates, sh + (2,))
        c = np.zeros(sh + (2, 2))
        c[..., 0, 0] = -r[..., 0]
        c[..., 1, 1] = -r[..., 1]
        return np.stack([am, aa, c], axis=-3)

    def _isolate(self, decide) -> None:
        sens = self.fired[..., _ANGLE] | self.fired[..., _RATE]  # (..., 2)
        mdl = np.any(self.fired[..., _MODEL], axis=-1)
        any_s = np.any(sens, axis=-1)
        loc = np.where(any_s & ~mdl, 1, np.where(any_s & mdl, 2, np.where(mdl, 3, 0)))
        self.location = np.where(decide, loc, self.location)
        axes = np.where((loc == 3)[..., None], self.fired[..., _MODEL], sens)
        self.axes = np.where(decide[..., None], axes, self.axes)
        self.isolated = self.isolated | decide

    def _estimate(self, t, dt, raw, y) -> None:
        cfg = self.config
        det = self.detected
        if not np.any(det):
            return
        lam = math.exp(-dt / cfg.estimate_tau)
        # actuator / component regression
        pf = self.phi_f
        r = self.r_model
        ata = np.einsum('...hki,...hkj->...hij', pf, pf)
        atr = np.einsum('...hki,...k->...hi', pf, r)
        d3 = det[..., None, None, None]
        self.A = np.where(d3, lam * self.A + ata, self.A)
        self.g = np.where(det[..., None, None], lam * self.g + atr, self.g)
        self.rr = np.where(det, lam * self.rr + np.sum(r * r, axis=-1), self.rr)
        ridge = 1e-9 + 1e-6 * np.trace(self.A, axis1=-2, axis2=-1)[..., None, None] * np.eye(2)
        th = np.linalg.solve(self.A + ridge, self.g[..., None])[..., 0]
        self.theta_hat = th
        rss = (
            self.rr[..., None]
            - 2.0 * np.sum(th * self.g, axis=-1)
            + np.einsum('...hi,...hij,...hj->...h', th, self.A, th)
        )
        rss = np.maximum(rss, 0.0)
        # physically impossible estimates rule a hypothesis out: a loss outside [0, 1]
        # (beyond a noise allowance) or a damping that would turn negative
        slack = cfg.min_loss
        bad_act = np.any((th[..., :2, :] < -slack) | (th[..., :2, :] > 1.0 + slack), axis=-1)
        bad_comp = np.any(th[..., 2, :] < -self.b_nom - cfg.min_damping, axis=-1)
        bad = np.concatenate([bad_act, bad_comp[..., None]], axis=-1)
        rss = np.where(bad, np.inf, rss)
        best = np.argmin(rss, axis=-1)
        # ties: prefer the earlier hypothesis (am, aa, component) when within tie_tolerance
        finite_max = np.max(np.where(np.isfinite(rss), rss, 0.0), axis=-1)
        tol = cfg.tie_tolerance * finite_max + 1e-18
        for h in (1, 0):
            better = rss[..., h] <= np.take_along_axis(rss, best[..., None], -1)[..., 0] + tol
            best = np.where(better, h, best)
        plant = det & self.isolated & (self.location >= 3)
        ready = plant & (t - self.t_detect >= cfg.estimate_min_time)
        est = np.take_along_axis(th, best[..., None, None], -2)[..., 0, :]
        is_comp = best == 2
        self.location = np.where(ready, np.where(is_comp, 4, 3), self.location)
        self.model = np.where(ready, np.where(is_comp, 0, best), self.model)
        loss = np.clip(est, 0.0, cfg.max_loss)
        self.loss = np.where((ready & ~is_comp)[..., None], loss, self.loss)
        self.damping_delta = np.where((ready & is_comp)[..., None], est, self.damping_delta)
        ax = np.where(is_comp[..., None], np.abs(est) >= cfg.min_damping, est >= cfg.min_loss)
        self.axes = np.where(ready[..., None], ax, self.axes)

        # sensor: tracked bias and model fit on isolated sensor axes
        a_b = min(1.0, dt / cfg.bias_tau)
        resid = raw - self.ref
        self.bias = np.where(det[..., None], _lowpass(self.bias, resid, a_b), self.bias)
        xhat = y - resid  # IMU angle estimate
        tau = np.broadcast_to(t - self.t_detect, self.shape)[..., None] * np.ones(2)
        w = np.ones_like(resid)
        terms = np.stack(
            [w, resid, resid**2, xhat, xhat**2, xhat * resid, tau, tau**2, tau * resid], axis=-1
        )
        self.sfit = np.where(det[..., None, None], lam * self.sfit + terms, self.sfit)
        s = self.sfit
        n, sr, srr, sx, sxx, sxr, st, stt, str_ = (s[..., i] for i in range(9))
        b_add = sr / np.maximum(n, 1e-12)
        rss_add = srr - sr * b_add
        b_mul = sxr / np.maximum(sxx, 1e-12)
        rss_mul = srr - sxr * b_mul
        det_t = n * stt - st * st
        safe = np.where(np.abs(det_t) > 1e-12, det_t, 1.0)
        d_rate = np.where(np.abs(det_t) > 1e-12, (n * str_ - st * sr) / safe, 0.0)
        c0 = (sr - d_rate * st) / np.maximum(n, 1e-12)
        rss_drift = srr - c0 * sr - d_rate * str_
        self.sensor_fit = np.stack([b_add, b_mul, d_rate], axis=-2)
        sens = det & self.isolated & ((self.location == 1) | (self.location == 2))
        # model choice on the faulty axes (summed); simpler model wins ties
        ax = self.axes
        ra = np.sum(np.where(ax, rss_add, 0.0), axis=-1)
        rm = np.sum(np.where(ax, rss_mul, 0.0), axis=-1)
        rd = np.sum(np.where(ax, rss_drift, 0.0), axis=-1)
        tol_s = cfg.tie_tolerance * np.maximum(ra, 1e-18) + 1e-12
        choice = np.where(
            rd < np.minimum(ra, rm) - 4.0 * tol_s, 2, np.where(rm < ra - tol_s, 1, 0)
        )
        self.model = np.where(sens, choice, self.model)

    def _output(self, t, residual, stat, alarm) -> FdiOutput:
        cfg = self.config
        applicable = self.isolated & (
            (self.location == 1)
            | ((self.location >= 3) & (t - self.t_detect >= cfg.estimate_min_time))
        )
        return FdiOutput(
            t=t,
            residual=residual,
            statistic=stat,
            threshold=self.h,
            alarm=alarm,
            detected=self.detected.copy(),
            t_detect=self.t_detect.copy(),
            isolated=self.isolated.copy(),
            location=self.location.copy(),
            model=self.model.copy(),
            axes=self.axes.copy(),
            bias=np.where(self.axes, self.bias, 0.0),
            sensor_fit=self.sensor_fit.copy(),
            loss=np.where(self.axes, self.loss, 0.0),
            damping_delta=np.where(self.axes, self.damping_delta, 0.0),
            theta_imu=self.theta.copy(),
            rates_imu=self.rates_prev.copy(),
            applicable=applicable,
        )
