# Active fault-tolerant control (heli_fdi, issue 10): passive vs active on the paper's six faults
# plus a sensor drift, super_twisting, lockstep (deterministic), step reference [1, 2] rad; the
# two damping faults again on the square reference (SPEC 7.5: damping does nothing at rest).
#   passive = controller fdi.mode monitor: heli_fdi's detector runs inside the controller and its
#             state is recorded (/heli/fdi_state), the control is the paper's law alone
#   active  = fdi.mode active: the same, plus the compensation of the isolated fault
# The sim publishes the body IMU (imu.* in heli_sim_node/config/sim.yaml, on by default); the
# injector relays it to /heli/imu. Faults at 5 s and 12 s runs (7 s after the fault; the paper's
# 25 s / 50 s would cost 4x the CPU for the same steady state). The report gains a
# "Passive vs active" table (heli_experiment/report.py) from the metrics' fdi section.
#   heli_experiment config/scenarios/active.yaml --out runs/active      (20 cases, ~10 min here)
name: active
description: FDI and compensation, passive vs active, the paper's faults plus drift (issue 10).
defaults:
  mode: lockstep
  duration: 12.0
faults:
  none: []
  sensor_additive:          [{target: sensor,    model: additive,       magnitude: [0.2, 0.2], start: 5.0}]
  sensor_multiplicative:    [{target: sensor,    model: multiplicative, magnitude: [0.2, 0.2], start: 5.0}]
  actuator_additive:        [{target: actuator,  model: additive,       magnitude: [0.3, 0.3], start: 5.0}]
  actuator_multiplicative:  [{target: actuator,  model: multiplicative, magnitude: [0.3, 0.3], start: 5.0}]
  component_additive:       [{target: component, model: additive,       magnitude: [0.5, 0.5], start: 5.0}]
  component_multiplicative: [{target: component, model: multiplicative, magnitude: [0.5, 0.5], start: 5.0}]
  # beyond the paper: a bias growing at 0.02 rad/s from 5 s (0.14 rad at the end)
  sensor_drift:             [{target: sensor,    model: drift,          magnitude: [0.02, 0.02], start: 5.0}]
matrix:
  fault: [none, sensor_additive, sensor_multiplicative, actuator_additive, actuator_multiplicative,
          component_additive, component_multiplicative, sensor_drift]
  law: [super_twisting]
  ftc:
    - {name: passive, params: {heli_smc_controller: {fdi.mode: monitor}}}
    - {name: active, params: {heli_smc_controller: {fdi.mode: active}}}
cases:
  - {name: square__component_additive__passive, law: super_twisting, fault: component_additive,
     tags: {fault: component_additive, law: super_twisting, ftc: passive, reference: square},
     params: {heli_smc_controller: {fdi.mode: monitor, reference.profile: square}}}
  - {name: square__component_additive__active, law: super_twisting, fault: component_additive,
     tags: {fault: component_additive, law: super_twisting, ftc: active, reference: square},
     params: {heli_smc_controller: {fdi.mode: active, reference.profile: square}}}
  - {name: square__component_multiplicative__passive, law: super_twisting, fault: component_multiplicative,
     tags: {fault: component_multiplicative, law: super_twisting, ftc: passive, reference: square},
     params: {heli_smc_controller: {fdi.mode: monitor, reference.profile: square}}}
  - {name: square__component_multiplicative__active, law: super_twisting, fault: component_multiplicative,
     tags: {fault: component_multiplicative, law: super_twisting, ftc: active, reference: square},
     params: {heli_smc_controller: {fdi.mode: active, reference.profile: square}}}
