"""Sensor, actuator and component fault injection between plant and controller."""
