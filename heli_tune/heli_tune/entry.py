"""Console-script entry point: SIGINT and SIGTERM raise KeyboardInterrupt from the first line on
(:func:`heli_common.system.shutdown.batch_entry_point`), so a Ctrl-C while the modules import exits
130 too, without a traceback."""

from heli_common.system.shutdown import batch_entry_point

tune = batch_entry_point('heli_tune.cli:main', 'heli_tune')
