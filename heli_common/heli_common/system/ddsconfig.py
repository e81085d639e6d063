"""The DDS set-up of every heli-ftc process: transport and Fast DDS thread settings. No rclpy.

:func:`configure` runs before ``rclpy.init`` (``node_main.init`` calls it). It chooses the
Fast DDS participant profile by ``HELI_DDS_TRANSPORT``:

* ``udp`` (default): UDP on 127.0.0.1 only (``config/fastdds_udp_loopback.xml``). For a
  localhost discovery range (``ROS_AUTOMATIC_DISCOVERY_RANGE`` unset or ``LOCALHOST``) rmw is
  given the ``SUBNET`` range, because Jazzy's rmw_fastrtps imposes shared memory plus UDP on a
  ``LOCALHOST`` participant whatever the profile says; the profile keeps discovery and data on
  the loopback interface just the same (no multicast, initial peer 127.0.0.1). Why UDP: a reader
  killed with ``kill -9`` costs shared-memory writers for the 20 s of its lease, and a joining
  reader's shared-memory port is opened inside the writer's ``publish`` (benchmarks/results.md,
  section 8).
* ``fastdds``: the transports rmw and Fast DDS choose themselves (shared memory and UDP), with
  the housekeeping threads' settings only (``config/fastdds_threads.xml``).

Both profiles pin Fast DDS's housekeeping threads (asynchronous writer, events, discovery
server, security log) to normal scheduling (:mod:`heli_common.system.rtsched`). A profile of the
user's own (``FASTRTPS_DEFAULT_PROFILES_FILE``, ``FASTDDS_DEFAULT_PROFILES_FILE`` or a
``DEFAULT_FASTRTPS_PROFILES.xml`` in the working directory) is left alone, and so is a discovery
range other than ``LOCALHOST`` (then only the thread settings are added).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import MutableMapping

__all__ = ['TRANSPORTS', 'DdsSetup', 'configure', 'profile_path']

#: values of ``HELI_DDS_TRANSPORT``
TRANSPORTS = ('udp', 'fastdds')
_PROFILES = {'udp': 'fastdds_udp_loopback.xml', 'fastdds': 'fastdds_threads.xml'}
_USER_FILE_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


@dataclass(frozen=True)
class DdsSetup:
    """What :func:`configure` chose: transport name, profile file (None: the user's own)."""

    transport: str
    profile: str | None
    discovery_range: str

    def describe(self) -> str:
        if self.profile is None:
            return f'DDS: the user profile, discovery range {self.discovery_range}'
        return f'DDS: {self.transport} transport, profile {self.profile}'


def profile_path(transport: str) -> str:
    """The installed profile file of ``transport`` (one of :data:`TRANSPORTS`)."""
    from heli_common.contract.params import package_config_path

    return str(package_config_path('heli_common', _PROFILES[transport]))


def configure(environ: MutableMapping[str, str] | None = None) -> DdsSetup:
    """Set the environment that rmw_fastrtps reads at ``rclpy.init`` (module docstring).

    Idempotent: a child process that inherits a configured environment keeps it, or switches it
    when its own ``HELI_DDS_TRANSPORT`` differs.

    Raises:
        ValueError: ``HELI_DDS_TRANSPORT`` is not one of :data:`TRANSPORTS`.
    """
    env = os.environ if environ is None else environ
    transport = env.get('HELI_DDS_TRANSPORT', '') or 'udp'
    if transport not in TRANSPORTS:
        msg = f'HELI_DDS_TRANSPORT={transport!r}: expected one of {", ".join(TRANSPORTS)}'
        raise ValueError(msg)
    ours = {t: profile_path(t) for t in TRANSPORTS}
    given = next((env[v] for v in _USER_FILE_VARS if env.get(v)), None)
    discovery = env.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '') or 'LOCALHOST'
    if given is not None and given not in ours.values():
        env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', discovery)
        return DdsSetup(transport, None, discovery)
    if given is None and Path('DEFAULT_FASTRTPS_PROFILES.xml').is_file():
        env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', discovery)
        return DdsSetup(transport, None, discovery)
    if given == ours['udp']:
        discovery = 'LOCALHOST'  # inherited from a configured parent: loopback it was
    if discovery == 'LOCALHOST' and transport == 'udp':
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'  # rmw leaves the transports alone
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = ours['udp']
    else:
        transport = 'fastdds'
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = ours['fastdds']
    env.pop('FASTDDS_DEFAULT_PROFILES_FILE', None)
    return DdsSetup(transport, env['FASTRTPS_DEFAULT_PROFILES_FILE'], discovery)


def main() -> int:
    """``python -m heli_common.system.ddsconfig``: the set-up as shell ``export`` lines, for a
    shell whose other ROS 2 programs (``ros2 topic echo``) should use the nodes' transport too:
    ``eval "$(python -m heli_common.system.ddsconfig)"``. Not needed for them to talk to the
    nodes."""
    import shlex
    import sys

    env = dict(os.environ)
    try:
        configure(env)
    except ValueError as err:
        print(f'heli-ftc: {err}', file=sys.stderr)
        return 2
    for var in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'FASTRTPS_DEFAULT_PROFILES_FILE'):
        if var in env and env[var] != os.environ.get(var):
            print(f'export {var}={shlex.quote(env[var])}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
