"""The paper's Remarks 1–3: how large a law's switching gain must be to dominate a fault.

Pure NumPy (no rclpy). Each Remark reads ``ξ_i > |δ_i|``, ``δ_i`` the fault's term in the
sliding dynamics ṡ of axis i (eqs 43–52), evaluated here at the operating point
``x* = [r_θ, r_ψ, 0, 0]`` (at rest on the reference) on the nominal model the laws use
(controller.yaml ``model.*``). With a fault of magnitude ``m`` (``[m, m]`` or per axis) the term is
``δ_i = m · a_i``, and :func:`fault_coefficients` gives ``a_i``:

* sensor additive, Remark 1 (``ξ > |b/J|``, as printed; it is derived from eqs 41–42, the
  dynamics-side drift SPEC 7.3 rejects for the sensor fault of eq 17): ``a_i = 1/J_i``;
* sensor multiplicative: Remark 1 with the bias ``b·r_i``: ``a_i = |r_i|/J_i``;
* actuator multiplicative, Remark 2 (``ξ > l |q/J|``, eqs 45–48): ``a_i = |q_i(x*)|/J_i``;
* actuator additive (Remark 2 re-derived for ``u_f = u − l V_max``): ``a = |K V_max|/J``;
* component, Remark 3 (``ξ > |Φ θ̇ / J|``, eqs 49–52): ``a_i = |ẋ_i|/J_i`` (× B_nom for the
  multiplicative model, Φ = −φ B): θ̇ = ψ̇ = 0 at rest, so no bound.

Remark 2 is not sufficient as printed: with ``u_f = (1 − l) u`` the s-dynamics are
``ṡ = −(1 − l) ξ sgn(s) + l (c ė + r̈ + q/J)``, so :func:`conditions` adds the corrected
``ξ > l/(1 − l)·|q/J|`` (``docs/gains.md`` §4).

Which ξ a law compares: :func:`xi_equivalent` (ξ for the reaching law and the boundary layer,
1.1 ξ for the paper's super-twisting eq 30, ``z_max`` for Levant's, none for the PID).
``heli_montecarlo`` (the predicted tolerance beside the swept one) and ``heli_tune`` (the bounds
beside the tuned gains) both take them from here.

References
----------
The paper (``shared/paper``): Remarks 1–3 (section 4.4), eqs 11–14 (J, q), 17, 18, 41–52.
"""

from __future__ import annotations

from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np

from heli_model.model import HeliParams, generalized_forces, inertia, input_matrix

__all__ = [
    'Condition',
    'conditions',
    'fault_coefficients',
    'predicted_tolerance',
    'reference_at_rest',
    'xi_equivalent',
]


def xi_equivalent(law: str, values: Mapping[str, Any]) -> np.ndarray | None:
    """ξ the Remarks compare with, per axis [pitch, yaw] (rad/s²), from the gains in use.

    reaching_law, boundary_layer: ξ; paper_super_twisting: 1.1 ξ (the √ξ√|s| term vanishes on
    the surface); super_twisting: z_max, the largest constant perturbation its integral state
    can cancel (anti-windup bound); pid: None (no switching gain, the Remarks do not apply).

    Args:
        law: a law name of :data:`heli_smc_controller.laws.LAWS`.
        values: the controller's flattened parameters (``'<law>.xi'``, ``'super_twisting.z_max'``).
    """
    if law in ('reaching_law', 'boundary_layer'):
        return np.asarray(values[f'{law}.xi'], dtype=float)
    if law == 'paper_super_twisting':
        return 1.1 * np.asarray(values['paper_super_twisting.xi'], dtype=float)
    if law == 'super_twisting':
        return np.asarray(values['super_twisting.z_max'], dtype=float)
    return None


def reference_at_rest(values: Mapping[str, Any]) -> np.ndarray:
    """``[r_θ, r_ψ]`` (rad) the Remarks are evaluated at: the reference at rest after its step,
    ``reference.offset + reference.amplitude`` of the controller's parameters, shape (2,)."""
    return np.asarray(values['reference.offset'], dtype=float) + np.asarray(
        values['reference.amplitude'], dtype=float
    )


def fault_coefficients(
    fault: Mapping[str, Any],
    model: HeliParams,
    operating_point: Sequence[float],
    v_max: Sequence[float],
) -> tuple[np.ndarray | None, str]:
    """``a_i`` of the fault's term ``δ_i = m · a_i`` in the sliding dynamics, per axis.

    At ``x* = [r_θ, r_ψ, 0, 0]`` on ``model`` (see the module doc for each fault's ``a_i``).
    A Remark reads ``ξ_i > m · a_i``.

    Args:
        fault: one fault mapping (``target``, ``model``, ...), as a scenario file gives it.
        model: the nominal model (controller.yaml ``model.*``:
            :func:`heli_smc_controller.core.build_nominal`).
        operating_point: [r_θ, r_ψ], rad.
        v_max: [V_max,p, V_max,y], V: the voltage limits of the additive actuator fault
            (``u − l·V_max``).

    Returns:
        ``(a, remark)``: a, shape (2,) in rad/s² per unit magnitude (None: no Remark for the
        fault), and the condition as the reports print it.
    """
    key = (fault['target'], fault['model'])
    x = np.array([operating_point[0], operating_point[1], 0.0, 0.0])
    j = np.array(inertia(model, x[0]), dtype=float)
    q = np.abs(np.array(generalized_forces(model, x), dtype=float))
    if key == ('sensor', 'additive'):
        return 1.0 / j, 'Remark 1: ξ > |b/J|'
    if key == ('sensor', 'multiplicative'):
        return np.abs(x[:2]) / j, 'Remark 1 with b·r: ξ > |b r/J|'
    if key == ('actuator', 'multiplicative'):
        return q / j, 'Remark 2: ξ > l|q/J|'
    if key == ('actuator', 'additive'):
        kv = np.abs(input_matrix(model) @ np.array(v_max))
        return kv / j, 'Remark 2 for u − l·V_max: ξ > l|K V_max/J|'
    if key[0] == 'component':
        rates = np.abs(x[2:])
        scale = (
            np.array([float(model.b_p), float(model.b_y)]) if key[1] == 'multiplicative' else 1.0
        )
        return scale * rates / j, 'Remark 3: ξ > |Φ θ̇/J| (θ̇ = 0 at rest)'
    return None, f'no Remark for {key[0]} {key[1]}'


class Condition(NamedTuple):
    """One condition ``ξ_i > factor_i · a_i`` on a law's switching gain, both axes.

    Attributes:
        text: the condition as the reports print it.
        factor: shape (2,): the fault's magnitude ``m`` (the Remark as printed) or
            ``m/(1 − m)`` (the corrected actuator condition).
        a: shape (2,), rad/s² per unit magnitude (:func:`fault_coefficients`).
    """

    text: str
    factor: np.ndarray
    a: np.ndarray

    @property
    def required(self) -> np.ndarray:
        """The smallest ξ per axis that meets the condition, rad/s², shape (2,)."""
        return self.factor * self.a


def conditions(
    fault: Mapping[str, Any],
    model: HeliParams,
    operating_point: Sequence[float],
    v_max: Sequence[float],
) -> list[Condition]:
    """The conditions the Remarks set on ξ for one fault at its own magnitude.

    The Remark of :func:`fault_coefficients` with ``factor = m`` (``fault['magnitude']``); for
    the multiplicative actuator fault also the corrected ``ξ > l/(1 − l)·|q/J|``
    (``docs/gains.md`` §4). Empty when no Remark applies to the fault.
    """
    a, remark = fault_coefficients(fault, model, operating_point, v_max)
    if a is None:
        return []
    m = np.asarray(fault['magnitude'], dtype=float)
    out = [Condition(remark, m, a)]
    if (fault['target'], fault['model']) == ('actuator', 'multiplicative'):
        out.append(Condition('corrected: ξ > l/(1 − l)·|q/J|', m / (1.0 - m), a))
    return out


def predicted_tolerance(
    xi: np.ndarray | None,
    faults: Sequence[Mapping[str, Any]],
    model: HeliParams,
    operating_point: Sequence[float],
    v_max: Sequence[float],
) -> dict[str, Any]:
    """Largest magnitude ``m`` (``[m, m]``) the Remarks allow a law with switching gain ``xi``.

    With ``δ_i = m · a_i`` (:func:`fault_coefficients` of the first fault) the bound is
    ``m < min_i ξ_i / a_i``; an axis with ``a_i = 0`` puts no bound (inf).

    Args:
        xi: shape (2,), rad/s² (:func:`xi_equivalent`; None: a law without ξ).
        faults: a fault list of the scenario (its first fault is bounded; empty: fault-free).
        model, operating_point, v_max: as for :func:`fault_coefficients`.

    Returns:
        ``{'bound': float or inf or None (no fault, no Remark or no ξ), 'remark': str,
        'per_axis': [m_θ, m_ψ] or None}``.
    """
    if not faults:
        return {'bound': None, 'remark': '', 'per_axis': None}
    a, remark = fault_coefficients(faults[0], model, operating_point, v_max)
    if a is None:
        return {'bound': None, 'remark': remark, 'per_axis': None}
    if xi is None:
        return {'bound': None, 'remark': remark + ' (no ξ: n/a)', 'per_axis': None}
    with np.errstate(divide='ignore'):
        per_axis = np.where(a > 0, xi / np.where(a > 0, a, 1.0), np.inf)
    return {
        'bound': float(np.min(per_axis)),
        'remark': remark,
        'per_axis': [float(v) for v in per_axis],
    }
