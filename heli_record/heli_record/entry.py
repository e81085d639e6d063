"""Console-script entry points: the stop handlers go in before the node modules are imported
(:func:`heli_common.system.shutdown.entry_point`), so a Ctrl-C during start-up exits cleanly
too."""

from heli_common.system.shutdown import entry_point

recorder = entry_point('heli_record.recorder:main')
