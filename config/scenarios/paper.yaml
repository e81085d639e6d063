# The paper's suite (SPEC 6): start at the origin, reference [1, 2] rad, 200 Hz, 10 000 steps
# (50 s), fault switched on at step 5 000 (t = 25 s); fault-free plus the six faults, for each of
# the five laws, in lockstep mode (deterministic). Then the component faults again with a moving
# reference (SPEC 7.5: damping does nothing while the helicopter holds still).
name: paper
description: Table 2 of the paper, all five laws, plus component faults on a moving reference.
defaults:
  mode: lockstep
  duration: 50.0
faults:
  none: []
  sensor_additive:          [{target: sensor,    model: additive,       magnitude: [0.2, 0.2], start: 25.0}]
  sensor_multiplicative:    [{target: sensor,    model: multiplicative, magnitude: [0.2, 0.2], start: 25.0}]
  actuator_additive:        [{target: actuator,  model: additive,       magnitude: [0.3, 0.3], start: 25.0}]
  actuator_multiplicative:  [{target: actuator,  model: multiplicative, magnitude: [0.3, 0.3], start: 25.0}]
  # The paper gives both component faults as "B = 0.5 B_nom". Multiplicative: phi = 0.5. Additive
  # (eq 49, B = B_nom + Phi): Phi = -0.5 B_nom would make both faults the same run, so the additive
  # case takes Phi = +0.5 N·m·s/rad on each axis (damping up), which matches the paper's remark
  # that the multiplicative fault is the more disruptive one.
  component_additive:       [{target: component, model: additive,       magnitude: [0.5, 0.5], start: 25.0}]
  component_multiplicative: [{target: component, model: multiplicative, magnitude: [0.5, 0.5], start: 25.0}]
matrix:
  fault: [none, sensor_additive, sensor_multiplicative, actuator_additive, actuator_multiplicative,
          component_additive, component_multiplicative]
  law: [reaching_law, paper_super_twisting, super_twisting, boundary_layer, pid]
cases:
  - {name: moving__component_additive__reaching_law, law: reaching_law, fault: component_additive,
     params: {heli_smc_controller: {reference.profile: square}}}
  - {name: moving__component_additive__paper_super_twisting, law: paper_super_twisting, fault: component_additive,
     params: {heli_smc_controller: {reference.profile: square}}}
  - {name: moving__component_additive__super_twisting, law: super_twisting, fault: component_additive,
     params: {heli_smc_controller: {reference.profile: square}}}
  - {name: moving__component_multiplicative__reaching_law, law: reaching_law, fault: component_multiplicative,
     params: {heli_smc_controller: {reference.profile: square}}}
  - {name: moving__component_multiplicative__paper_super_twisting, law: paper_super_twisting, fault: component_multiplicative,
     params: {heli_smc_controller: {reference.profile: square}}}
  - {name: moving__component_multiplicative__super_twisting, law: super_twisting, fault: component_multiplicative,
     params: {heli_smc_controller: {reference.profile: square}}}
