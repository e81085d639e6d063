"""Equal tuning effort: robust gains for every heli-ftc law on the batched pure closed loop.

Modules: :mod:`.envelope` (the envelope of plants and faults, one candidate's score),
:mod:`.search` (ranges, the seeded Optuna study, storage), :mod:`.run` (all laws, overlays,
Monte-Carlo shares), :mod:`.report` (overlays, Markdown, JSON, PNG) and :mod:`.cli`
(``heli_tune``). None imports rclpy.
"""
