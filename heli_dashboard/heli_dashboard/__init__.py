"""heli_dashboard: the live view of the running graph (a web page) and ``/heli/markers``."""
