# Written by heli_tune (make tune): the cases of config/scenarios/paper.yaml with every law at its tuned gains
# (config/gains/<law>.yaml). Run: heli_experiment config/scenarios/paper_tuned.yaml --out runs/paper_tuned
name: paper_tuned
description: Table 2 of the paper, all five laws, plus component faults on a moving reference. Every law at its
  heli_tune gains (config/gains/).
faults:
  none: []
  sensor_additive:
  - target: sensor
    model: additive
    magnitude: [0.2, 0.2]
    start: 25.0
  sensor_multiplicative:
  - target: sensor
    model: multiplicative
    magnitude: [0.2, 0.2]
    start: 25.0
  actuator_additive:
  - target: actuator
    model: additive
    magnitude: [0.3, 0.3]
    start: 25.0
  actuator_multiplicative:
  - target: actuator
    model: multiplicative
    magnitude: [0.3, 0.3]
    start: 25.0
  component_additive:
  - target: component
    model: additive
    magnitude: [0.5, 0.5]
    start: 25.0
  component_multiplicative:
  - target: component
    model: multiplicative
    magnitude: [0.5, 0.5]
    start: 25.0
cases:
- name: none__reaching_law
  law: reaching_law
  fault: none
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [14.218458370041885, 4.0227261172713815]
      reaching_law.xi: [28.59560697581421, 10.335122399747862]
  tags: {fault: none, law: reaching_law, gains: tuned}
- name: none__paper_super_twisting
  law: paper_super_twisting
  fault: none
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [22.70004548531344, 4.839608092210987]
      paper_super_twisting.xi: [21.51463052732156, 7.2066190544748165]
  tags: {fault: none, law: paper_super_twisting, gains: tuned}
- name: none__super_twisting
  law: super_twisting
  fault: none
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [10.348588442273432, 14.20810913414257]
      super_twisting.k1: [7.872980098386335, 3.648983019013245]
      super_twisting.k2: [22.560663851321724, 7.4895900367796155]
      super_twisting.z_max: [63.973098876605064, 49.0536784795289]
  tags: {fault: none, law: super_twisting, gains: tuned}
- name: none__boundary_layer
  law: boundary_layer
  fault: none
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [25.385907548220572, 14.100667212117092]
      boundary_layer.xi: [48.43546881221347, 12.463827654495345]
      boundary_layer.phi: [0.9627372697357105, 0.19038239715935748]
  tags: {fault: none, law: boundary_layer, gains: tuned}
- name: none__pid
  law: pid
  fault: none
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      pid.kp: [118.10270149512877, 89.12382605096033]
      pid.ki: [358.8002610560133, 97.0976639507836]
      pid.kd: [1.99610232322684, 0.9972253717508177]
  tags: {fault: none, law: pid, gains: tuned}
- name: sensor_additive__reaching_law
  law: reaching_law
  fault: sensor_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [14.218458370041885, 4.0227261172713815]
      reaching_law.xi: [28.59560697581421, 10.335122399747862]
  tags: {fault: sensor_additive, law: reaching_law, gains: tuned}
- name: sensor_additive__paper_super_twisting
  law: paper_super_twisting
  fault: sensor_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [22.70004548531344, 4.839608092210987]
      paper_super_twisting.xi: [21.51463052732156, 7.2066190544748165]
  tags: {fault: sensor_additive, law: paper_super_twisting, gains: tuned}
- name: sensor_additive__super_twisting
  law: super_twisting
  fault: sensor_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [10.348588442273432, 14.20810913414257]
      super_twisting.k1: [7.872980098386335, 3.648983019013245]
      super_twisting.k2: [22.560663851321724, 7.4895900367796155]
      super_twisting.z_max: [63.973098876605064, 49.0536784795289]
  tags: {fault: sensor_additive, law: super_twisting, gains: tuned}
- name: sensor_additive__boundary_layer
  law: boundary_layer
  fault: sensor_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [25.385907548220572, 14.100667212117092]
      boundary_layer.xi: [48.43546881221347, 12.463827654495345]
      boundary_layer.phi: [0.9627372697357105, 0.19038239715935748]
  tags: {fault: sensor_additive, law: boundary_layer, gains: tuned}
- name: sensor_additive__pid
  law: pid
  fault: sensor_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      pid.kp: [118.10270149512877, 89.12382605096033]
      pid.ki: [358.8002610560133, 97.0976639507836]
      pid.kd: [1.99610232322684, 0.9972253717508177]
  tags: {fault: sensor_additive, law: pid, gains: tuned}
- name: sensor_multiplicative__reaching_law
  law: reaching_law
  fault: sensor_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [14.218458370041885, 4.0227261172713815]
      reaching_law.xi: [28.59560697581421, 10.335122399747862]
  tags: {fault: sensor_multiplicative, law: reaching_law, gains: tuned}
- name: sensor_multiplicative__paper_super_twisting
  law: paper_super_twisting
  fault: sensor_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [22.70004548531344, 4.839608092210987]
      paper_super_twisting.xi: [21.51463052732156, 7.2066190544748165]
  tags: {fault: sensor_multiplicative, law: paper_super_twisting, gains: tuned}
- name: sensor_multiplicative__super_twisting
  law: super_twisting
  fault: sensor_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [10.348588442273432, 14.20810913414257]
      super_twisting.k1: [7.872980098386335, 3.648983019013245]
      super_twisting.k2: [22.560663851321724, 7.4895900367796155]
      super_twisting.z_max: [63.973098876605064, 49.0536784795289]
  tags: {fault: sensor_multiplicative, law: super_twisting, gains: tuned}
- name: sensor_multiplicative__boundary_layer
  law: boundary_layer
  fault: sensor_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [25.385907548220572, 14.100667212117092]
      boundary_layer.xi: [48.43546881221347, 12.463827654495345]
      boundary_layer.phi: [0.9627372697357105, 0.19038239715935748]
  tags: {fault: sensor_multiplicative, law: boundary_layer, gains: tuned}
- name: sensor_multiplicative__pid
  law: pid
  fault: sensor_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      pid.kp: [118.10270149512877, 89.12382605096033]
      pid.ki: [358.8002610560133, 97.0976639507836]
      pid.kd: [1.99610232322684, 0.9972253717508177]
  tags: {fault: sensor_multiplicative, law: pid, gains: tuned}
- name: actuator_additive__reaching_law
  law: reaching_law
  fault: actuator_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [14.218458370041885, 4.0227261172713815]
      reaching_law.xi: [28.59560697581421, 10.335122399747862]
  tags: {fault: actuator_additive, law: reaching_law, gains: tuned}
- name: actuator_additive__paper_super_twisting
  law: paper_super_twisting
  fault: actuator_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [22.70004548531344, 4.839608092210987]
      paper_super_twisting.xi: [21.51463052732156, 7.2066190544748165]
  tags: {fault: actuator_additive, law: paper_super_twisting, gains: tuned}
- name: actuator_additive__super_twisting
  law: super_twisting
  fault: actuator_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [10.348588442273432, 14.20810913414257]
      super_twisting.k1: [7.872980098386335, 3.648983019013245]
      super_twisting.k2: [22.560663851321724, 7.4895900367796155]
      super_twisting.z_max: [63.973098876605064, 49.0536784795289]
  tags: {fault: actuator_additive, law: super_twisting, gains: tuned}
- name: actuator_additive__boundary_layer
  law: boundary_layer
  fault: actuator_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [25.385907548220572, 14.100667212117092]
      boundary_layer.xi: [48.43546881221347, 12.463827654495345]
      boundary_layer.phi: [0.9627372697357105, 0.19038239715935748]
  tags: {fault: actuator_additive, law: boundary_layer, gains: tuned}
- name: actuator_additive__pid
  law: pid
  fault: actuator_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      pid.kp: [118.10270149512877, 89.12382605096033]
      pid.ki: [358.8002610560133, 97.0976639507836]
      pid.kd: [1.99610232322684, 0.9972253717508177]
  tags: {fault: actuator_additive, law: pid, gains: tuned}
- name: actuator_multiplicative__reaching_law
  law: reaching_law
  fault: actuator_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [14.218458370041885, 4.0227261172713815]
      reaching_law.xi: [28.59560697581421, 10.335122399747862]
  tags: {fault: actuator_multiplicative, law: reaching_law, gains: tuned}
- name: actuator_multiplicative__paper_super_twisting
  law: paper_super_twisting
  fault: actuator_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [22.70004548531344, 4.839608092210987]
      paper_super_twisting.xi: [21.51463052732156, 7.2066190544748165]
  tags: {fault: actuator_multiplicative, law: paper_super_twisting, gains: tuned}
- name: actuator_multiplicative__super_twisting
  law: super_twisting
  fault: actuator_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [10.348588442273432, 14.20810913414257]
      super_twisting.k1: [7.872980098386335, 3.648983019013245]
      super_twisting.k2: [22.560663851321724, 7.4895900367796155]
      super_twisting.z_max: [63.973098876605064, 49.0536784795289]
  tags: {fault: actuator_multiplicative, law: super_twisting, gains: tuned}
- name: actuator_multiplicative__boundary_layer
  law: boundary_layer
  fault: actuator_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [25.385907548220572, 14.100667212117092]
      boundary_layer.xi: [48.43546881221347, 12.463827654495345]
      boundary_layer.phi: [0.9627372697357105, 0.19038239715935748]
  tags: {fault: actuator_multiplicative, law: boundary_layer, gains: tuned}
- name: actuator_multiplicative__pid
  law: pid
  fault: actuator_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      pid.kp: [118.10270149512877, 89.12382605096033]
      pid.ki: [358.8002610560133, 97.0976639507836]
      pid.kd: [1.99610232322684, 0.9972253717508177]
  tags: {fault: actuator_multiplicative, law: pid, gains: tuned}
- name: component_additive__reaching_law
  law: reaching_law
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [14.218458370041885, 4.0227261172713815]
      reaching_law.xi: [28.59560697581421, 10.335122399747862]
  tags: {fault: component_additive, law: reaching_law, gains: tuned}
- name: component_additive__paper_super_twisting
  law: paper_super_twisting
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [22.70004548531344, 4.839608092210987]
      paper_super_twisting.xi: [21.51463052732156, 7.2066190544748165]
  tags: {fault: component_additive, law: paper_super_twisting, gains: tuned}
- name: component_additive__super_twisting
  law: super_twisting
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [10.348588442273432, 14.20810913414257]
      super_twisting.k1: [7.872980098386335, 3.648983019013245]
      super_twisting.k2: [22.560663851321724, 7.4895900367796155]
      super_twisting.z_max: [63.973098876605064, 49.0536784795289]
  tags: {fault: component_additive, law: super_twisting, gains: tuned}
- name: component_additive__boundary_layer
  law: boundary_layer
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [25.385907548220572, 14.100667212117092]
      boundary_layer.xi: [48.43546881221347, 12.463827654495345]
      boundary_layer.phi: [0.9627372697357105, 0.19038239715935748]
  tags: {fault: component_additive, law: boundary_layer, gains: tuned}
- name: component_additive__pid
  law: pid
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      pid.kp: [118.10270149512877, 89.12382605096033]
      pid.ki: [358.8002610560133, 97.0976639507836]
      pid.kd: [1.99610232322684, 0.9972253717508177]
  tags: {fault: component_additive, law: pid, gains: tuned}
- name: component_multiplicative__reaching_law
  law: reaching_law
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [14.218458370041885, 4.0227261172713815]
      reaching_law.xi: [28.59560697581421, 10.335122399747862]
  tags: {fault: component_multiplicative, law: reaching_law, gains: tuned}
- name: component_multiplicative__paper_super_twisting
  law: paper_super_twisting
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [22.70004548531344, 4.839608092210987]
      paper_super_twisting.xi: [21.51463052732156, 7.2066190544748165]
  tags: {fault: component_multiplicative, law: paper_super_twisting, gains: tuned}
- name: component_multiplicative__super_twisting
  law: super_twisting
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [10.348588442273432, 14.20810913414257]
      super_twisting.k1: [7.872980098386335, 3.648983019013245]
      super_twisting.k2: [22.560663851321724, 7.4895900367796155]
      super_twisting.z_max: [63.973098876605064, 49.0536784795289]
  tags: {fault: component_multiplicative, law: super_twisting, gains: tuned}
- name: component_multiplicative__boundary_layer
  law: boundary_layer
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [25.385907548220572, 14.100667212117092]
      boundary_layer.xi: [48.43546881221347, 12.463827654495345]
      boundary_layer.phi: [0.9627372697357105, 0.19038239715935748]
  tags: {fault: component_multiplicative, law: boundary_layer, gains: tuned}
- name: component_multiplicative__pid
  law: pid
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      pid.kp: [118.10270149512877, 89.12382605096033]
      pid.ki: [358.8002610560133, 97.0976639507836]
      pid.kd: [1.99610232322684, 0.9972253717508177]
  tags: {fault: component_multiplicative, law: pid, gains: tuned}
- name: moving__component_additive__reaching_law
  law: reaching_law
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      reference.profile: square
      surface.c: [14.218458370041885, 4.0227261172713815]
      reaching_law.xi: [28.59560697581421, 10.335122399747862]
  tags: {law: reaching_law, fault: component_additive, gains: tuned}
- name: moving__component_additive__paper_super_twisting
  law: paper_super_twisting
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      reference.profile: square
      surface.c: [22.70004548531344, 4.839608092210987]
      paper_super_twisting.xi: [21.51463052732156, 7.2066190544748165]
  tags: {law: paper_super_twisting, fault: component_additive, gains: tuned}
- name: moving__component_additive__super_twisting
  law: super_twisting
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      reference.profile: square
      surface.c: [10.348588442273432, 14.20810913414257]
      super_twisting.k1: [7.872980098386335, 3.648983019013245]
      super_twisting.k2: [22.560663851321724, 7.4895900367796155]
      super_twisting.z_max: [63.973098876605064, 49.0536784795289]
  tags: {law: super_twisting, fault: component_additive, gains: tuned}
- name: moving__component_multiplicative__reaching_law
  law: reaching_law
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      reference.profile: square
      surface.c: [14.218458370041885, 4.0227261172713815]
      reaching_law.xi: [28.59560697581421, 10.335122399747862]
  tags: {law: reaching_law, fault: component_multiplicative, gains: tuned}
- name: moving__component_multiplicative__paper_super_twisting
  law: paper_super_twisting
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      reference.profile: square
      surface.c: [22.70004548531344, 4.839608092210987]
      paper_super_twisting.xi: [21.51463052732156, 7.2066190544748165]
  tags: {law: paper_super_twisting, fault: component_multiplicative, gains: tuned}
- name: moving__component_multiplicative__super_twisting
  law: super_twisting
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      reference.profile: square
      surface.c: [10.348588442273432, 14.20810913414257]
      super_twisting.k1: [7.872980098386335, 3.648983019013245]
      super_twisting.k2: [22.560663851321724, 7.4895900367796155]
      super_twisting.z_max: [63.973098876605064, 49.0536784795289]
  tags: {law: super_twisting, fault: component_multiplicative, gains: tuned}
