"""Monte-Carlo robustness studies and fault-magnitude sweeps of the heli-ftc laws
(pure NumPy core).

Modules: :mod:`.batch` (the batched closed loop), :mod:`.perturb` (the ±p % parameter draw),
:mod:`.study` (Monte-Carlo runs, tolerance criterion, sweeps, the Remarks 1–3 bounds),
:mod:`.report` (JSON, Markdown, PNG) and :mod:`.cli` (``heli_montecarlo``). None imports rclpy.
"""
