"""Monte-Carlo robustness studies and fault-magnitude sweeps of the heli-ftc laws
(pure NumPy core).

Modules: :mod:`.batch` (the batched closed loop), :mod:`.perturb` (the ±p % parameter draw),
:mod:`.inputs` (what a study reads: plant, controller, faults, settings), :mod:`.scoring` (the
tolerance criterion and per-run metrics), :mod:`.montecarlo` (the Monte-Carlo study),
:mod:`.sweeps` (fault-magnitude sweeps beside the Remarks 1–3 bounds of
:mod:`heli_smc_controller.remarks`), :mod:`.parallel` (a study's work units on an engine),
:mod:`.report` (JSON, Markdown, PNG) and :mod:`.cli` (``heli_montecarlo``). None imports rclpy.
"""
