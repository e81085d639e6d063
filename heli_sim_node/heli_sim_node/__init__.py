"""Nonlinear 2-DOF helicopter plant (paper eqs 7-15)
with encoders, damping and disturbance input."""
