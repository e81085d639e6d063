# Table 2 of the paper as printed: sample-sum form (SPEC 6), [theta, psi] per metric.
# "Supertwisting SMC" in the paper is eq 30, i.e. our law `paper_super_twisting` (SPEC 7.2).
# Fault keys: <target>_<model>; fault switched on at step 5000 (t = 25 s) of 10 000.
paper_super_twisting:
  sensor_additive:            {ISE: [2.56e3, 852.40], IAE: [1.43e3, 810.60], ITSE: [1.15e7, 1.10e6], ITAE: [6.06e6, 2.11e6]}
  actuator_additive:          {ISE: [1.67e3, 1.59e4], IAE: [1.84e3, 6.29e3], ITSE: [4.91e6, 9.03e7], ITAE: [6.36e6, 3.33e7]}
  component_additive:         {ISE: [2.09e3, 681.72], IAE: [1.45e3, 729.62], ITSE: [9.03e6, 1.36e5], ITAE: [5.62e6, 8.15e5]}
  sensor_multiplicative:      {ISE: [4.06e3, 990.42], IAE: [2.17e3, 895.56], ITSE: [1.84e7, 3.39e5], ITAE: [8.73e6, 1.03e6]}
  actuator_multiplicative:    {ISE: [690.27, 798.31], IAE: [687.16, 695.30], ITSE: [1.42e5, 1.33e5], ITAE: [4.81e5, 6.96e5]}
  component_multiplicative:   {ISE: [6.17e3, 1.41e3], IAE: [4.27e3, 1.86e3], ITSE: [3.23e7, 4.27e6], ITAE: [2.27e7, 7.69e6]}
reaching_law:
  sensor_additive:            {ISE: [2.84e3, 1.44e3], IAE: [2.44e3, 1.89e3], ITSE: [1.25e7, 2.73e6], ITAE: [1.10e7, 6.82e6]}
  actuator_additive:          {ISE: [2.48e3, 2.55e4], IAE: [2.58e3, 8.11e3], ITSE: [1.10e7, 1.50e8], ITAE: [1.11e7, 4.42e7]}
  component_additive:         {ISE: [3.57e3, 890.19], IAE: [2.62e3, 1.01e3], ITSE: [1.57e7, 2.33e5], ITAE: [1.04e7, 1.35e6]}
  sensor_multiplicative:      {ISE: [4.92e3, 1.97e3], IAE: [2.77e3, 1.62e3], ITSE: [2.22e7, 9.08e5], ITAE: [1.11e7, 1.79e6]}
  actuator_multiplicative:    {ISE: [1.09e3, 1.83e3], IAE: [1.40e3, 1.83e3], ITSE: [4.60e5, 7.70e5], ITAE: [1.51e6, 2.10e6]}
  component_multiplicative:   {ISE: [6.94e3, 1.98e3], IAE: [4.99e3, 2.55e3], ITSE: [4.09e7, 5.99e6], ITAE: [3.07e7, 1.08e7]}
