"""heli_common.system.ddsconfig and heli_common.system.rtsched: the DDS set-up of every process,
and which threads may run at realtime priority.

The pure parts are checked on dictionaries and names; one process test checks what a real
rclpy participant does with the default set-up: UDP on 127.0.0.1 only, no shared memory, and
Fast DDS's housekeeping threads at normal scheduling even when created by a SCHED_FIFO thread
(the profile's thread settings, honoured by Fast DDS 2.14).
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from heli_common.system import ddsconfig
from heli_common.system.rtsched import (
    DDS_HOUSEKEEPING,
    DISCOVERY_RX,
    OTHER,
    USER_RX,
    thread_kind,
    thread_table,
)


@pytest.mark.parametrize(
    ('name', 'domain', 'kind'),
    [
        ('dds.udp.7411', 0, USER_RX),  # participant 0, user unicast
        ('dds.shm.7413', 0, USER_RX),  # participant 1
        ('dds.udp.7410', 0, DISCOVERY_RX),  # participant 0, discovery unicast
        ('dds.udp.7400', 0, DISCOVERY_RX),  # discovery multicast
        ('dds.udp.7401', 0, USER_RX),  # user-data multicast
        ('dds.udp.26665', 77, USER_RX),  # 7400 + 250 * 77 + 11 + 2 * 2
        ('dds.udp.26664', 77, DISCOVERY_RX),
        ('dds.udp.7002', 77, DISCOVERY_RX),  # not a port of this domain's data
        ('dds.asyn.0.0', 0, DDS_HOUSEKEEPING),
        ('dds.ev.0', 0, DDS_HOUSEKEEPING),
        ('dds.shm.wdog', 0, DDS_HOUSEKEEPING),
        ('python', 0, OTHER),
        ('heli_sim_tick', 0, OTHER),
    ],
)
def test_thread_kinds_from_names_and_rtps_ports(name, domain, kind):
    assert thread_kind(name, domain) == kind


def test_thread_table_reads_this_process():
    table = thread_table()
    me = [t for t in table if t.tid == os.getpid()]
    assert me and me[0].policy == os.sched_getscheduler(0)
    assert all(t.cpu_ticks >= 0 for t in table)


def _env(**kw):
    return {k: v for k, v in kw.items() if v is not None}


def test_default_is_udp_on_loopback_through_the_subnet_range():
    env = _env(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    setup = ddsconfig.configure(env)
    assert setup.transport == 'udp'
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == ddsconfig.profile_path('udp')
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'  # rmw leaves transports alone
    # an unset range is localhost as well; a child inheriting the set-up keeps it
    assert ddsconfig.configure({}).transport == 'udp'
    child = dict(env)
    assert ddsconfig.configure(child) == setup and child == env


def test_fastdds_transport_and_other_ranges_keep_their_transports():
    env = _env(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', HELI_DDS_TRANSPORT='fastdds')
    assert ddsconfig.configure(env).transport == 'fastdds'
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == ddsconfig.profile_path('fastdds')
    # a child of a udp parent asking for fastdds gets the localhost range back
    parent = {}
    ddsconfig.configure(parent)
    child = dict(parent, HELI_DDS_TRANSPORT='fastdds')
    ddsconfig.configure(child)
    assert child['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    subnet = _env(ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET')
    assert ddsconfig.configure(subnet).transport == 'fastdds'
    assert subnet['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'


def test_a_profile_of_the_users_own_is_left_alone(tmp_path):
    env = _env(FASTRTPS_DEFAULT_PROFILES_FILE=str(tmp_path / 'mine.xml'))
    setup = ddsconfig.configure(env)
    assert setup.profile is None and 'user profile' in setup.describe()
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(tmp_path / 'mine.xml')
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def test_an_unknown_transport_is_refused_with_the_choices():
    with pytest.raises(ValueError, match="HELI_DDS_TRANSPORT='tcp': expected one of udp, fastdds"):
        ddsconfig.configure({'HELI_DDS_TRANSPORT': 'tcp'})


_PARTICIPANT = """
import os, subprocess, sys, time
os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))  # a FIFO parent: the worst case
from heli_common.runtime.node_main import init
import rclpy
init()
node = rclpy.create_node('heli_test_ddsconfig')
time.sleep(0.5)
from heli_common.system.rtsched import thread_table
for t in thread_table():
    print('T', t.name, int(t.realtime))
ss = subprocess.run(['ss', '-ulpn'], capture_output=True, text=True).stdout
for line in ss.splitlines():
    if f'pid={os.getpid()},' in line:
        print('S', line.split()[3])
node.destroy_node()
rclpy.try_shutdown()
"""


@pytest.mark.ros
def test_a_default_participant_is_udp_on_loopback_with_housekeeping_at_normal_priority(ros_env):
    env = {k: v for k, v in ros_env.items() if k != 'FASTRTPS_DEFAULT_PROFILES_FILE'}
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    out = subprocess.run(
        [sys.executable, '-c', _PARTICIPANT], env=env, capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr[-2000:]
    threads = [line.split()[1:] for line in out.stdout.splitlines() if line.startswith('T ')]
    sockets = [line.split()[1] for line in out.stdout.splitlines() if line.startswith('S ')]
    names = [name for name, _ in threads]
    assert not [n for n in names if n.startswith('dds.shm')], names  # no shared memory
    assert any(n.startswith('dds.udp.') for n in names), names
    assert sockets and all(s.startswith('127.0.0.1:') for s in sockets), sockets
    domain = int(env['ROS_DOMAIN_ID'])
    for name, rt in threads:
        if thread_kind(name, domain) == DDS_HOUSEKEEPING and name != 'dds.shm.wdog':
            assert rt == '0', f'{name} inherited realtime priority'


def test_the_shell_exports_of_env_sh():
    env = {k: v for k, v in os.environ.items() if k not in ('FASTRTPS_DEFAULT_PROFILES_FILE',)}
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    run = lambda e: subprocess.run(  # noqa: E731
        [sys.executable, '-m', 'heli_common.system.ddsconfig'],
        env=e,
        capture_output=True,
        text=True,
    )
    out = run(env)
    assert out.returncode == 0, out.stderr
    assert 'export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET' in out.stdout
    assert f'export FASTRTPS_DEFAULT_PROFILES_FILE={ddsconfig.profile_path("udp")}' in out.stdout
    bad = run(dict(env, HELI_DDS_TRANSPORT='tcp'))
    assert bad.returncode == 2 and 'expected one of udp, fastdds' in bad.stderr and not bad.stdout
