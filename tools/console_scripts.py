"""setup.py helper: the console scripts of heli-ftc, written so Ctrl-C is safe from their start.

``setup.py install`` (what colcon runs for an ament_python package) writes each console script
as setuptools' "EASY-INSTALL-ENTRY-SCRIPT" wrapper, which imports ``importlib.metadata``
(zipfile, email, csv, ...) and reads the distribution's metadata before it imports the entry
point's module: 60-100 ms of every start-up (0.2-0.4 s on the loaded 2-core machine) in which a
Ctrl-C ends in a KeyboardInterrupt traceback through the wrapper's ``from importlib.metadata
import distribution`` (17 in 90 SIGINTs sent 0-1.5 s into heli_sim_node, heli_record and
heli_fault, measured; none with this wrapper).

The wrapper written here instead (the one pip writes for a wheel, plus three lines) blocks SIGINT
and SIGTERM first, with the ``_signal`` module the interpreter loaded during its own start-up,
so no Python code runs before the mask is in; then it imports the entry point. A heli-ftc entry
point (:func:`heli_common.system.shutdown.entry_point` and ``batch_entry_point``) installs its stop
handlers and unblocks both signals before its heavy imports: a signal sent meanwhile waits,
pending, and is then handled as the executable documents. Any other entry point gets the
signals unblocked at once. What remains is the interpreter's own start-up (site, ``.pth`` files).

Each ``setup.py`` loads this file with :func:`runpy.run_path` and passes ``cmdclass=CMDCLASS``.
"""

from __future__ import annotations

from setuptools.command.install_scripts import install_scripts as _install_scripts

__all__ = ['CMDCLASS', 'wrapper']

TEMPLATE = """\
{shebang}
# heli-ftc console script {name} = {target}
# (tools/console_scripts.py: SIGINT and SIGTERM wait until the entry point's handlers are in)
import _signal

_signal.pthread_sigmask(_signal.SIG_BLOCK, (_signal.SIGINT, _signal.SIGTERM))
import sys

from {module} import {name_in_module}

if __name__ == '__main__':
    if not getattr({name_in_module}, 'stop_handlers_first', False):
        _signal.pthread_sigmask(_signal.SIG_UNBLOCK, (_signal.SIGINT, _signal.SIGTERM))
    sys.exit({call}())
"""


def wrapper(shebang: str, name: str, target: str) -> str:
    """The script text of console script ``name`` for entry point ``target`` (``mod:attr``)."""
    module, _, attr = target.replace(' ', '').partition(':')
    first = attr.split('.')[0]
    return TEMPLATE.format(
        shebang=shebang,
        name=name,
        target=target.strip(),
        module=module,
        name_in_module=first,
        call=attr,
    )


class install_scripts(_install_scripts):
    """setuptools' ``install_scripts`` with :func:`wrapper` for the console scripts."""

    def write_script(self, script_name, contents, mode='t', *ignored):
        targets = {}
        for line in (self.distribution.entry_points or {}).get('console_scripts', []):
            name, _, target = line.partition('=')
            targets[name.strip()] = target.strip()
        if script_name in targets and 'EASY-INSTALL-ENTRY-SCRIPT' in contents:
            shebang = contents.splitlines()[0]
            contents = wrapper(shebang, script_name, targets[script_name])
        return super().write_script(script_name, contents, mode, *ignored)


CMDCLASS = {'install_scripts': install_scripts}
