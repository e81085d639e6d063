"""Console-script entry point: SIGINT and SIGTERM raise KeyboardInterrupt from the first line on
(:func:`heli_common.system.shutdown.batch_entry_point`), so a Ctrl-C while the modules import exits
130 too, without a traceback."""

from heli_common.system.shutdown import batch_entry_point

score = batch_entry_point('heli_score.cli:main', 'heli_score')
