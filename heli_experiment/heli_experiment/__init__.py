"""Experiment runner: starts the node graph, records, injects the scenario faults,
scores, reports."""
