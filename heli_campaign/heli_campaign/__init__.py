"""A simulation campaign of the heli-ftc suite, shared by the graph runner and the pure studies.

Modules: :mod:`.scenario` (scenario files: which cases run, their faults, checked before
anything starts) and :mod:`.equal_effort` (the paper's claims judged on the cases run at every
law's tuned gains). ``heli_experiment`` runs a scenario's cases as ROS graphs;
``heli_montecarlo`` and ``heli_tune`` read its faults and cases on the pure core. Pure
Python: nothing here imports rclpy or a node package.
"""
