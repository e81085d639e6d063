# Active fault-tolerant control (heli_fdi, issue 10): the paper's six faults plus a sensor drift,
# passive (FDI running, compensation off) and active (compensation on), on the paper's step and on
# a square reference (damping faults act only while moving, SPEC 7.5). Same format as paper.yaml
# (heli_experiment/heli_experiment/scenario.py); the fault definitions are paper.yaml's.
#
# For the graph runs the lead still has to wire (see docs/fdi.md, "Wiring"): the sim publishing
# /heli/imu (imu.* from heli_fdi/config/imu.yaml), the controller's compensation hook
# (parameter fdi.compensation), and heli_fdi_node started by the runner (it is not in NODES yet,
# so its parameters cannot be given here). Until then the same matrix runs on the pure core:
#   heli_fdi_eval --out runs/fdi
name: active
description: FDI and compensation, passive vs active, the paper's faults plus drift, step and square.
defaults:
  mode: lockstep
  duration: 35.0
faults:
  none: []
  sensor_additive:          [{target: sensor,    model: additive,       magnitude: [0.2, 0.2], start: 25.0}]
  sensor_multiplicative:    [{target: sensor,    model: multiplicative, magnitude: [0.2, 0.2], start: 25.0}]
  actuator_additive:        [{target: actuator,  model: additive,       magnitude: [0.3, 0.3], start: 25.0}]
  actuator_multiplicative:  [{target: actuator,  model: multiplicative, magnitude: [0.3, 0.3], start: 25.0}]
  component_additive:       [{target: component, model: additive,       magnitude: [0.5, 0.5], start: 25.0}]
  component_multiplicative: [{target: component, model: multiplicative, magnitude: [0.5, 0.5], start: 25.0}]
  # beyond the paper: a bias growing at 0.02 rad/s from 25 s (0.2 rad after 10 s)
  sensor_drift:             [{target: sensor,    model: drift,          magnitude: [0.02, 0.02], start: 25.0}]
matrix:
  fault: [none, sensor_additive, sensor_multiplicative, actuator_additive, actuator_multiplicative,
          component_additive, component_multiplicative, sensor_drift]
  reference:
    - {name: step}
    - {name: square, params: {heli_smc_controller: {reference.profile: square}}}
  # passive: compensation off (the paper's laws alone); active: on (needs the controller hook)
  compensation:
    - {name: passive, params: {heli_smc_controller: {fdi.compensation: false}}}
    - {name: active, params: {heli_smc_controller: {fdi.compensation: true}}}
  law: [super_twisting]
