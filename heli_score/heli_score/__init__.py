"""Offline scoring of heli-ftc bags: ISE/IAE/ITSE/ITAE, step metrics,
chattering, tables and plots."""
