# A few seconds of the paper's setup with one fault: what the end-to-end test runs.
name: smoke
defaults:
  mode: lockstep
  duration: 4.0
faults:
  sensor_additive: [{target: sensor, model: additive, magnitude: [0.2, 0.2], start: 2.0}]
matrix:
  fault: [sensor_additive]
  law: [super_twisting]
