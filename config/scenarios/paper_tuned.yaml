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
      surface.c: [9.73365597890751, 2.8941059707075656]
      reaching_law.xi: [25.06454617311281, 9.748584874142376]
  tags: {fault: none, law: reaching_law, gains: tuned}
- name: none__paper_super_twisting
  law: paper_super_twisting
  fault: none
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.758387007952425, 3.9640018961559433]
      paper_super_twisting.xi: [19.40614376931454, 7.434103629606542]
  tags: {fault: none, law: paper_super_twisting, gains: tuned}
- name: none__super_twisting
  law: super_twisting
  fault: none
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [8.769202386241657, 1.072348901583341]
      super_twisting.k1: [6.231817658997432, 5.961860678632638]
      super_twisting.k2: [19.509962894076555, 15.906684387473]
      super_twisting.z_max: [79.69363993590675, 26.550762465385628]
  tags: {fault: none, law: super_twisting, gains: tuned}
- name: none__boundary_layer
  law: boundary_layer
  fault: none
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.85537888646943, 6.606046658684363]
      boundary_layer.xi: [52.35889700349826, 16.257975905624974]
      boundary_layer.phi: [0.7750010090919498, 0.2822532695872083]
  tags: {fault: none, law: boundary_layer, gains: tuned}
- name: none__pid
  law: pid
  fault: none
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      pid.kp: [135.55391115872305, 46.07515823963565]
      pid.ki: [97.94707401552515, 73.50255020848772]
      pid.kd: [2.631018221830595, 2.7757690764293366]
  tags: {fault: none, law: pid, gains: tuned}
- name: sensor_additive__reaching_law
  law: reaching_law
  fault: sensor_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.73365597890751, 2.8941059707075656]
      reaching_law.xi: [25.06454617311281, 9.748584874142376]
  tags: {fault: sensor_additive, law: reaching_law, gains: tuned}
- name: sensor_additive__paper_super_twisting
  law: paper_super_twisting
  fault: sensor_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.758387007952425, 3.9640018961559433]
      paper_super_twisting.xi: [19.40614376931454, 7.434103629606542]
  tags: {fault: sensor_additive, law: paper_super_twisting, gains: tuned}
- name: sensor_additive__super_twisting
  law: super_twisting
  fault: sensor_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [8.769202386241657, 1.072348901583341]
      super_twisting.k1: [6.231817658997432, 5.961860678632638]
      super_twisting.k2: [19.509962894076555, 15.906684387473]
      super_twisting.z_max: [79.69363993590675, 26.550762465385628]
  tags: {fault: sensor_additive, law: super_twisting, gains: tuned}
- name: sensor_additive__boundary_layer
  law: boundary_layer
  fault: sensor_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.85537888646943, 6.606046658684363]
      boundary_layer.xi: [52.35889700349826, 16.257975905624974]
      boundary_layer.phi: [0.7750010090919498, 0.2822532695872083]
  tags: {fault: sensor_additive, law: boundary_layer, gains: tuned}
- name: sensor_additive__pid
  law: pid
  fault: sensor_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      pid.kp: [135.55391115872305, 46.07515823963565]
      pid.ki: [97.94707401552515, 73.50255020848772]
      pid.kd: [2.631018221830595, 2.7757690764293366]
  tags: {fault: sensor_additive, law: pid, gains: tuned}
- name: sensor_multiplicative__reaching_law
  law: reaching_law
  fault: sensor_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.73365597890751, 2.8941059707075656]
      reaching_law.xi: [25.06454617311281, 9.748584874142376]
  tags: {fault: sensor_multiplicative, law: reaching_law, gains: tuned}
- name: sensor_multiplicative__paper_super_twisting
  law: paper_super_twisting
  fault: sensor_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.758387007952425, 3.9640018961559433]
      paper_super_twisting.xi: [19.40614376931454, 7.434103629606542]
  tags: {fault: sensor_multiplicative, law: paper_super_twisting, gains: tuned}
- name: sensor_multiplicative__super_twisting
  law: super_twisting
  fault: sensor_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [8.769202386241657, 1.072348901583341]
      super_twisting.k1: [6.231817658997432, 5.961860678632638]
      super_twisting.k2: [19.509962894076555, 15.906684387473]
      super_twisting.z_max: [79.69363993590675, 26.550762465385628]
  tags: {fault: sensor_multiplicative, law: super_twisting, gains: tuned}
- name: sensor_multiplicative__boundary_layer
  law: boundary_layer
  fault: sensor_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.85537888646943, 6.606046658684363]
      boundary_layer.xi: [52.35889700349826, 16.257975905624974]
      boundary_layer.phi: [0.7750010090919498, 0.2822532695872083]
  tags: {fault: sensor_multiplicative, law: boundary_layer, gains: tuned}
- name: sensor_multiplicative__pid
  law: pid
  fault: sensor_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      pid.kp: [135.55391115872305, 46.07515823963565]
      pid.ki: [97.94707401552515, 73.50255020848772]
      pid.kd: [2.631018221830595, 2.7757690764293366]
  tags: {fault: sensor_multiplicative, law: pid, gains: tuned}
- name: actuator_additive__reaching_law
  law: reaching_law
  fault: actuator_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.73365597890751, 2.8941059707075656]
      reaching_law.xi: [25.06454617311281, 9.748584874142376]
  tags: {fault: actuator_additive, law: reaching_law, gains: tuned}
- name: actuator_additive__paper_super_twisting
  law: paper_super_twisting
  fault: actuator_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.758387007952425, 3.9640018961559433]
      paper_super_twisting.xi: [19.40614376931454, 7.434103629606542]
  tags: {fault: actuator_additive, law: paper_super_twisting, gains: tuned}
- name: actuator_additive__super_twisting
  law: super_twisting
  fault: actuator_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [8.769202386241657, 1.072348901583341]
      super_twisting.k1: [6.231817658997432, 5.961860678632638]
      super_twisting.k2: [19.509962894076555, 15.906684387473]
      super_twisting.z_max: [79.69363993590675, 26.550762465385628]
  tags: {fault: actuator_additive, law: super_twisting, gains: tuned}
- name: actuator_additive__boundary_layer
  law: boundary_layer
  fault: actuator_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.85537888646943, 6.606046658684363]
      boundary_layer.xi: [52.35889700349826, 16.257975905624974]
      boundary_layer.phi: [0.7750010090919498, 0.2822532695872083]
  tags: {fault: actuator_additive, law: boundary_layer, gains: tuned}
- name: actuator_additive__pid
  law: pid
  fault: actuator_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      pid.kp: [135.55391115872305, 46.07515823963565]
      pid.ki: [97.94707401552515, 73.50255020848772]
      pid.kd: [2.631018221830595, 2.7757690764293366]
  tags: {fault: actuator_additive, law: pid, gains: tuned}
- name: actuator_multiplicative__reaching_law
  law: reaching_law
  fault: actuator_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.73365597890751, 2.8941059707075656]
      reaching_law.xi: [25.06454617311281, 9.748584874142376]
  tags: {fault: actuator_multiplicative, law: reaching_law, gains: tuned}
- name: actuator_multiplicative__paper_super_twisting
  law: paper_super_twisting
  fault: actuator_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.758387007952425, 3.9640018961559433]
      paper_super_twisting.xi: [19.40614376931454, 7.434103629606542]
  tags: {fault: actuator_multiplicative, law: paper_super_twisting, gains: tuned}
- name: actuator_multiplicative__super_twisting
  law: super_twisting
  fault: actuator_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [8.769202386241657, 1.072348901583341]
      super_twisting.k1: [6.231817658997432, 5.961860678632638]
      super_twisting.k2: [19.509962894076555, 15.906684387473]
      super_twisting.z_max: [79.69363993590675, 26.550762465385628]
  tags: {fault: actuator_multiplicative, law: super_twisting, gains: tuned}
- name: actuator_multiplicative__boundary_layer
  law: boundary_layer
  fault: actuator_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.85537888646943, 6.606046658684363]
      boundary_layer.xi: [52.35889700349826, 16.257975905624974]
      boundary_layer.phi: [0.7750010090919498, 0.2822532695872083]
  tags: {fault: actuator_multiplicative, law: boundary_layer, gains: tuned}
- name: actuator_multiplicative__pid
  law: pid
  fault: actuator_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      pid.kp: [135.55391115872305, 46.07515823963565]
      pid.ki: [97.94707401552515, 73.50255020848772]
      pid.kd: [2.631018221830595, 2.7757690764293366]
  tags: {fault: actuator_multiplicative, law: pid, gains: tuned}
- name: component_additive__reaching_law
  law: reaching_law
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.73365597890751, 2.8941059707075656]
      reaching_law.xi: [25.06454617311281, 9.748584874142376]
  tags: {fault: component_additive, law: reaching_law, gains: tuned}
- name: component_additive__paper_super_twisting
  law: paper_super_twisting
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.758387007952425, 3.9640018961559433]
      paper_super_twisting.xi: [19.40614376931454, 7.434103629606542]
  tags: {fault: component_additive, law: paper_super_twisting, gains: tuned}
- name: component_additive__super_twisting
  law: super_twisting
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [8.769202386241657, 1.072348901583341]
      super_twisting.k1: [6.231817658997432, 5.961860678632638]
      super_twisting.k2: [19.509962894076555, 15.906684387473]
      super_twisting.z_max: [79.69363993590675, 26.550762465385628]
  tags: {fault: component_additive, law: super_twisting, gains: tuned}
- name: component_additive__boundary_layer
  law: boundary_layer
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.85537888646943, 6.606046658684363]
      boundary_layer.xi: [52.35889700349826, 16.257975905624974]
      boundary_layer.phi: [0.7750010090919498, 0.2822532695872083]
  tags: {fault: component_additive, law: boundary_layer, gains: tuned}
- name: component_additive__pid
  law: pid
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      pid.kp: [135.55391115872305, 46.07515823963565]
      pid.ki: [97.94707401552515, 73.50255020848772]
      pid.kd: [2.631018221830595, 2.7757690764293366]
  tags: {fault: component_additive, law: pid, gains: tuned}
- name: component_multiplicative__reaching_law
  law: reaching_law
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.73365597890751, 2.8941059707075656]
      reaching_law.xi: [25.06454617311281, 9.748584874142376]
  tags: {fault: component_multiplicative, law: reaching_law, gains: tuned}
- name: component_multiplicative__paper_super_twisting
  law: paper_super_twisting
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.758387007952425, 3.9640018961559433]
      paper_super_twisting.xi: [19.40614376931454, 7.434103629606542]
  tags: {fault: component_multiplicative, law: paper_super_twisting, gains: tuned}
- name: component_multiplicative__super_twisting
  law: super_twisting
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [8.769202386241657, 1.072348901583341]
      super_twisting.k1: [6.231817658997432, 5.961860678632638]
      super_twisting.k2: [19.509962894076555, 15.906684387473]
      super_twisting.z_max: [79.69363993590675, 26.550762465385628]
  tags: {fault: component_multiplicative, law: super_twisting, gains: tuned}
- name: component_multiplicative__boundary_layer
  law: boundary_layer
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      surface.c: [9.85537888646943, 6.606046658684363]
      boundary_layer.xi: [52.35889700349826, 16.257975905624974]
      boundary_layer.phi: [0.7750010090919498, 0.2822532695872083]
  tags: {fault: component_multiplicative, law: boundary_layer, gains: tuned}
- name: component_multiplicative__pid
  law: pid
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      pid.kp: [135.55391115872305, 46.07515823963565]
      pid.ki: [97.94707401552515, 73.50255020848772]
      pid.kd: [2.631018221830595, 2.7757690764293366]
  tags: {fault: component_multiplicative, law: pid, gains: tuned}
- name: moving__component_additive__reaching_law
  law: reaching_law
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      reference.profile: square
      surface.c: [9.73365597890751, 2.8941059707075656]
      reaching_law.xi: [25.06454617311281, 9.748584874142376]
  tags: {law: reaching_law, fault: component_additive, gains: tuned}
- name: moving__component_additive__paper_super_twisting
  law: paper_super_twisting
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      reference.profile: square
      surface.c: [9.758387007952425, 3.9640018961559433]
      paper_super_twisting.xi: [19.40614376931454, 7.434103629606542]
  tags: {law: paper_super_twisting, fault: component_additive, gains: tuned}
- name: moving__component_additive__super_twisting
  law: super_twisting
  fault: component_additive
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      reference.profile: square
      surface.c: [8.769202386241657, 1.072348901583341]
      super_twisting.k1: [6.231817658997432, 5.961860678632638]
      super_twisting.k2: [19.509962894076555, 15.906684387473]
      super_twisting.z_max: [79.69363993590675, 26.550762465385628]
  tags: {law: super_twisting, fault: component_additive, gains: tuned}
- name: moving__component_multiplicative__reaching_law
  law: reaching_law
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      reference.profile: square
      surface.c: [9.73365597890751, 2.8941059707075656]
      reaching_law.xi: [25.06454617311281, 9.748584874142376]
  tags: {law: reaching_law, fault: component_multiplicative, gains: tuned}
- name: moving__component_multiplicative__paper_super_twisting
  law: paper_super_twisting
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      reference.profile: square
      surface.c: [9.758387007952425, 3.9640018961559433]
      paper_super_twisting.xi: [19.40614376931454, 7.434103629606542]
  tags: {law: paper_super_twisting, fault: component_multiplicative, gains: tuned}
- name: moving__component_multiplicative__super_twisting
  law: super_twisting
  fault: component_multiplicative
  mode: lockstep
  duration: 50.0
  params:
    heli_smc_controller:
      reference.profile: square
      surface.c: [8.769202386241657, 1.072348901583341]
      super_twisting.k1: [6.231817658997432, 5.961860678632638]
      super_twisting.k2: [19.509962894076555, 15.906684387473]
      super_twisting.z_max: [79.69363993590675, 26.550762465385628]
  tags: {law: super_twisting, fault: component_multiplicative, gains: tuned}
