"""Sliding-mode control laws (reaching law, super-twisting),
baselines, reference profiles, rate estimation."""
