"""Console-script entry points: the stop handlers go in before the player module is imported
(:func:`heli_common.system.shutdown.entry_point`), so a Ctrl-C during start-up exits cleanly
too."""

from heli_common.system.shutdown import entry_point

play = entry_point('heli_play.player:main')
