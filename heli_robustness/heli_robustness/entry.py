"""Console-script entry points: SIGINT and SIGTERM raise KeyboardInterrupt from the first line on
(:func:`heli_common.system.shutdown.batch_entry_point`), so a Ctrl-C while the modules import exits
130 too, without a traceback."""

from heli_common.system.shutdown import batch_entry_point

montecarlo = batch_entry_point('heli_robustness.cli:main', 'heli_montecarlo')
fdi_eval = batch_entry_point('heli_robustness.fdi_eval:main', 'heli_fdi_eval')
