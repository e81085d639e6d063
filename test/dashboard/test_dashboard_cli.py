"""heli_dashboard as a process, no graph needed: --help, bad command lines and a taken port
in one line with exit 2, the warning of a non-loopback bind, Ctrl-C exits 0, the page and its
files served, /heli/markers published (frame world, the parts) once the ground truth flows."""

from __future__ import annotations

import http.client
import re
import signal
import socket
import subprocess

import pytest

from heli_common.system.procs import NodeProcess

pytestmark = pytest.mark.ros


def _run(args, env, timeout=60):
    return subprocess.run(
        ['heli_dashboard', *args], env=env, capture_output=True, text=True, timeout=timeout
    )


def test_help_names_host_port_and_the_parameters(ros_env):
    out = _run(['--help'], ros_env)
    assert out.returncode == 0, out.stderr
    for word in ('--host', '--port', 'http.port', 'page.rate', 'markers.rate', 'inject faults'):
        assert word in out.stdout, word


@pytest.mark.parametrize(
    'args,words',
    [
        (['--port', '70000'], '--port must lie in 0-65535'),
        (['--port', 'x'], "invalid int value: 'x'"),
        (['--host', ' '], '--host must not be empty'),
        (['--ros-args', '-p', 'page.rate:=500.0'], 'page.rate out of range'),
    ],
)
def test_bad_command_line_is_one_line_and_exit_2(ros_env, args, words):
    out = _run(args, ros_env)
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert words in out.stderr and 'Traceback' not in out.stderr, out.stderr


def test_a_taken_port_is_one_line_and_exit_2(ros_env):
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        s.listen()
        out = _run(['--port', str(s.getsockname()[1])], ros_env)
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert 'cannot serve the page' in out.stderr and 'Traceback' not in out.stderr, out.stderr


def _get(port: int, path: str):
    conn = http.client.HTTPConnection('127.0.0.1', port, timeout=5)
    conn.request('GET', path)
    r = conn.getresponse()
    out = (r.status, dict(r.getheaders()), r.read())
    conn.close()
    return out


def test_serves_the_page_and_stops_on_ctrl_c(ros_env, tmp_path):
    proc = NodeProcess(
        'heli_dashboard', ['--port', '0'], env=ros_env, log_path=tmp_path / 'dash.log'
    )
    try:
        assert proc.wait_for_output('open http', 30), proc.output()
        port = int(re.search(r'open http://127\.0\.0\.1:(\d+)/', proc.output()).group(1))
        status, headers, body = _get(port, '/')
        assert status == 200 and b'heli-ftc' in body
        assert headers['X-Frame-Options'] == 'DENY'
        assert "frame-ancestors 'none'" in headers['Content-Security-Policy']
        for path in ('/static/dashboard.js', '/static/vendor/uPlot.iife.min.js'):
            assert _get(port, path)[0] == 200, path
        assert _get(port, '/static/../dashboard_node.py')[0] in (403, 404)
        assert 'anyone' not in proc.output()  # loopback: no warning
    finally:
        proc.send_signal(signal.SIGINT)
        code = proc.stop()
    assert code == 0, proc.output()
    assert 'Traceback' not in proc.output()


def test_wildcard_bind_warns_that_anyone_can_inject(ros_env, tmp_path):
    proc = NodeProcess(
        'heli_dashboard',
        ['--host', '0.0.0.0', '--port', '0'],
        env=ros_env,
        log_path=tmp_path / 'dash.log',
    )
    try:
        assert proc.wait_for_output('open http', 30), proc.output()
        assert 'anyone who can reach this machine' in proc.output()
        assert 'inject faults' in proc.output()
    finally:
        code = proc.stop()
    assert code == 0, proc.output()


def test_markers_from_the_ground_truth(ros_env, tmp_path, probe):
    """A JointState on /heli/ground_truth in, the rig on /heli/markers out (frame world)."""
    from sensor_msgs.msg import JointState
    from visualization_msgs.msg import Marker, MarkerArray

    proc = NodeProcess(
        'heli_dashboard', ['--port', '0'], env=ros_env, log_path=tmp_path / 'dash.log'
    )
    try:
        got = probe.collect(MarkerArray, '/heli/markers', 10)
        pub = probe.node.create_publisher(JointState, '/heli/ground_truth', 10)
        assert probe.spin_until(lambda: pub.get_subscription_count() > 0, 30), proc.output()

        def send():
            msg = JointState(name=['pitch', 'yaw'], position=[0.5, 1.0], velocity=[0.0, 0.0])
            msg.header.stamp = probe.node.get_clock().now().to_msg()
            pub.publish(msg)
            return bool(got)

        assert probe.spin_until(lambda: send() or probe.spin_for(0.02), 30), proc.output()
    finally:
        code = proc.stop()
    assert code == 0, proc.output()
    arr = got[-1]
    names = {m.ns for m in arr.markers}
    assert names == {'rig'}  # no controller: no reference ghost
    assert len(arr.markers) == 6
    assert all(m.header.frame_id == 'world' for m in arr.markers)
    types = {m.type for m in arr.markers}
    assert types == {Marker.CYLINDER, Marker.CUBE}
    rotor = arr.markers[4]  # rotor_pitch: front, lifted by the 0.5 rad pitch
    assert rotor.pose.position.z > 0.36 + 0.1
