"""A simulation campaign of the heli-ftc suite, shared by the graph runner and the pure studies.

Modules: :mod:`.scenario` (scenario files: which cases run, their faults, checked before
anything starts), :mod:`.engine` (where independent work units run: this process, a process
pool or a Dask cluster, local or remote) and :mod:`.equal_effort` (the paper's claims judged on
the cases run at every law's tuned gains). ``heli_experiment`` runs a scenario's cases as ROS
graphs (on the engine with ``--scheduler``); ``heli_montecarlo`` and ``heli_tune`` read its
faults and cases and run their batches and candidates on the engine. Pure Python: nothing here
imports rclpy or another heli_* package.
"""
