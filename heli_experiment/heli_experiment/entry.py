"""Console-script entry points: the stop handlers go in before the node modules are imported
(:func:`heli_common.system.shutdown.entry_point`), so a Ctrl-C during start-up exits cleanly too.
heli_experiment also stops when the process that started it dies (``supervisor``)."""

from heli_common.system.shutdown import entry_point

experiment = entry_point('heli_experiment.cli:main', supervisor=True)
stack = entry_point('heli_experiment.stack:main')
