"""heli_dashboard without ROS: the Host/Origin rules, the shared fault-request parser, the rig's
geometry, and the page's files (vendored, offline: nothing fetched from another site)."""

from __future__ import annotations

import hashlib
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from heli_dashboard import rig, server
from heli_fault_injector.faults import FaultError, FaultSpec
from heli_fault_injector.request import fault_from_fields, parse_ids, parse_number, parse_seed

ROOT = Path(__file__).resolve().parents[2]
WEB = ROOT / 'heli_dashboard' / 'heli_dashboard' / 'web'


# -- Host and Origin --------------------------------------------------------------------------
def test_loopback_bind_allows_only_loopback_names_with_the_port():
    allowed = server._with_port(server.allowed_host_names('127.0.0.1'), 8080)
    for ok in ('127.0.0.1:8080', 'localhost:8080', '[::1]:8080', 'LOCALHOST:8080'):
        assert server.host_allowed(ok, allowed), ok
    for bad in ('127.0.0.1:8081', 'evil.example:8080', 'evil.example', '', None, '127.0.0.1'):
        assert not server.host_allowed(bad, allowed), bad


def test_origin_must_be_this_dashboard():
    allowed = server._with_port(server.allowed_host_names('127.0.0.1'), 8080)
    assert server.origin_allowed('http://127.0.0.1:8080', allowed)
    assert server.origin_allowed('http://localhost:8080', allowed)
    for bad in (
        None,
        '',
        'null',
        'http://evil.example',
        'http://evil.example:8080',
        'http://127.0.0.1:9999',
        'https://127.0.0.1:8080',
        'http://127.0.0.1:8080.evil.example',
        'file://',
    ):
        assert not server.origin_allowed(bad, allowed), bad


def test_extra_and_wildcard_hosts():
    names = server.allowed_host_names('127.0.0.1', ['rig-pc.lab '])
    assert 'rig-pc.lab' in names
    wild = server.allowed_host_names('0.0.0.0')
    assert set(server.LOOPBACK_HOSTS) <= wild and len(wild) > len(server.LOOPBACK_HOSTS)
    assert server.is_loopback('127.0.0.1') and server.is_loopback('::1')
    assert not server.is_loopback('0.0.0.0') and not server.is_loopback('192.0.2.1')


# -- the shared parser (heli_fault's and the dashboard's) --------------------------------------
def test_valid_request_as_typed_in_the_page():
    spec = fault_from_fields(
        {'target': 'sensor', 'model': 'additive', 'magnitude': ['0.2', '0.2'], 'start': '0'}
    )
    assert spec == FaultSpec.create('sensor', 'additive', [0.2, 0.2])


@pytest.mark.parametrize(
    'fields,match',
    [
        ({'target': 'sensor', 'model': 'additive', 'magnitude': ['nan', '0']}, 'finite'),
        ({'target': 'sensor', 'model': 'additive', 'magnitude': ['abc', '0']}, 'not a number'),
        ({'target': 'sensor', 'model': 'additive', 'magnitude': ['0.2']}, '2 values'),
        ({'target': 'sensor', 'model': 'additive', 'magnitude': [1, 2, 3]}, '2 values'),
        ({'target': 'sensor', 'model': 'additive', 'magnitude': '0.2 0.2'}, 'a list'),
        ({'target': 'wing', 'model': 'additive', 'magnitude': [0, 0]}, 'unknown target'),
        ({'target': 'sensor', 'model': 'stuck', 'magnitude': [1, 0]}, 'does not apply'),
        ({'target': 'sensor', 'model': 'additive', 'magnitude': [1.5, 0]}, r'\[0, 1\]'),
        ({'target': 'sensor', 'model': 'additive', 'magnitude': [0, 0], 'x': 1}, 'unknown field'),
        ({'target': 'sensor', 'magnitude': [0, 0]}, 'model is missing'),
        ({'target': 1, 'model': 'additive', 'magnitude': [0, 0]}, 'must be text'),
        ({'target': 'sensor', 'model': 'additive', 'magnitude': [True, 0]}, 'not a number'),
        ({'target': 'sensor', 'model': 'noise', 'magnitude': [0, 0], 'seed': '1.5'}, 'seed'),
        ({'target': 'sensor', 'model': 'noise', 'magnitude': [0, 0], 'seed': -1}, 'seed'),
        ({'target': 'sensor', 'model': 'additive', 'magnitude': [0, 0], 'duration': '-1'}, 'dur'),
        ({'target': 'sensor', 'model': 'additive', 'magnitude': [0, 0], 'start': 'inf'}, 'start'),
    ],
)
def test_bad_request_is_refused_with_a_message(fields, match):
    with pytest.raises(FaultError, match=match):
        fault_from_fields(fields)


def test_refusal_text_is_the_injectors_own():
    """The injector answers str(FaultError) of FaultSpec.create: the same text."""
    with pytest.raises(FaultError) as here:
        fault_from_fields({'target': 'sensor', 'model': 'additive', 'magnitude': ['1.5', '0']})
    with pytest.raises(FaultError) as injector:
        FaultSpec.create('sensor', 'additive', [1.5, 0.0], 0.0, 0.0, 0)
    assert str(here.value) == str(injector.value)


def test_number_seed_and_ids():
    assert math.isnan(parse_number('nan')) and parse_number(' 2 ') == 2.0
    with pytest.raises(ValueError, match="not a number: 'x'"):
        parse_number('x')
    assert parse_seed('7') == 7 and parse_seed(3.0) == 3
    assert parse_ids([]) == [] and parse_ids([1, '2']) == [1, 2]
    for bad in ('1', [-1], [1.5], [None], [True]):
        with pytest.raises(ValueError):
            parse_ids(bad)


def test_heli_fault_keeps_its_number_parsing():
    from heli_fault_injector.cli import build_parser

    p = build_parser('heli_fault')
    args = p.parse_args(['inject', '--target', 'x', '--model', 'y', '--magnitude', 'nan', '1'])
    assert math.isnan(args.magnitude[0]) and args.magnitude[1] == 1.0
    out = subprocess.run(
        [sys.executable, '-m', 'heli_fault_injector.cli', 'inject', '--target', 'sensor',
         '--model', 'additive', '--magnitude', 'abc', '0'],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert out.returncode == 2 and "not a number: 'abc'" in out.stderr, out.stderr


# -- the rig ----------------------------------------------------------------------------------
def _part(parts, name):
    return next(p for p in parts if p.name == name)


def test_positive_pitch_lifts_the_front_rotor_and_yaw_turns_it_counter_clockwise():
    level = _part(rig.rig_parts(0.0, 0.0), 'rotor_pitch').position
    assert level[0] > 0.2 and abs(level[1]) < 1e-12
    up = _part(rig.rig_parts(0.5, 0.0), 'rotor_pitch').position
    assert up[2] > level[2] + 0.1 and up[0] < level[0]
    turned = _part(rig.rig_parts(0.0, math.pi / 2), 'rotor_pitch').position
    assert abs(turned[0]) < 1e-9 and turned[1] > 0.2
    back = _part(rig.rig_parts(0.5, 0.0), 'rotor_yaw').position
    assert back[2] < rig.PIVOT_HEIGHT and back[0] < 0


def test_parts_have_unit_quaternions_and_the_ghost_has_no_base():
    parts = rig.rig_parts(1.0, 2.0)
    assert [p.name for p in parts][0] == 'base' and len(parts) == 6
    for p in parts:
        assert math.isclose(sum(c * c for c in p.orientation), 1.0, rel_tol=1e-12), p.name
    ghost = rig.rig_parts(1.0, 2.0, ghost=True, with_base=False)
    assert 'base' not in [p.name for p in ghost] and all(p.color[3] < 1 for p in ghost)


# -- the page's files ---------------------------------------------------------------------------
def test_vendored_files_are_the_pinned_ones():
    readme = (WEB / 'vendor' / 'README.md').read_text()
    rows = re.findall(r'\| `([^`]+)` \| [^|]+ \| ([\d.]+) \| `([0-9a-f]{64})` \|', readme)
    assert {name for name, _, _ in rows} == {'uPlot.iife.min.js', 'uPlot.min.css'}
    for name, version, digest in rows:
        data = (WEB / 'vendor' / name).read_bytes()
        assert hashlib.sha256(data).hexdigest() == digest, name
    assert '(v1.6.32)' in (WEB / 'vendor' / 'uPlot.iife.min.js').read_text()[:200]


def test_page_loads_nothing_from_another_site():
    for name in ('index.html', 'dashboard.js', 'dashboard.css'):
        text = (WEB / name).read_text()
        assert not re.search(r'(src|href)\s*=\s*["\'](https?:)?//', text), name
        assert 'cdn' not in text.lower(), name
    html = (WEB / 'index.html').read_text()
    assert '/static/vendor/uPlot.iife.min.js' in html
    assert '<script>' not in html  # the CSP allows this origin's script files only


# -- the Foxglove layout and the RViz config ----------------------------------------------------
CONFIG = ROOT / 'heli_dashboard' / 'config'


def _field_exists(path: str) -> bool:
    """``/topic.field[i]`` names a field of the topic's message type."""
    from heli_common.contract import graph

    topic, _, field = path.partition('.')
    field = re.sub(r'\[\d+\]$', '', field)
    msgtype = graph.TOPICS[topic].msgtype
    text = {
        'sensor_msgs/msg/JointState': 'position velocity effort name header',
        'heli_interfaces/msg/MotorVoltages': 'pitch yaw header',
    }.get(msgtype)
    if text is None:  # one of ours: read its .msg file
        name = msgtype.split('/')[-1]
        text = (ROOT / 'heli_interfaces' / 'msg' / f'{name}.msg').read_text()
    return re.search(rf'\b{re.escape(field)}\b', text) is not None


def test_foxglove_layout_shows_the_markers_the_angles_the_voltages_and_the_faults():
    import json

    layout = json.loads((CONFIG / 'foxglove_layout.json').read_text())
    panels = layout['configById']
    three_d = [v for k, v in panels.items() if k.startswith('3D!')]
    assert three_d and three_d[0]['topics']['/heli/markers']['visible']
    assert three_d[0]['followTf'] == 'world'
    paths = [p['value'] for k, v in panels.items() if k.startswith('Plot!') for p in v['paths']]
    assert '/heli/ground_truth.position[0]' in paths and '/heli/motor_voltages.yaw' in paths
    for path in paths:
        assert _field_exists(path), path
    assert any(v.get('topicPath') == '/heli/fault_state' for v in panels.values())

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node['first']) + leaves(node['second'])

    assert sorted(leaves(layout['layout'])) == sorted(panels)


def test_rviz_config_shows_the_markers_in_frame_world():
    import yaml

    doc = yaml.safe_load((CONFIG / 'heli.rviz').read_text())
    vm = doc['Visualization Manager']
    assert vm['Global Options']['Fixed Frame'] == 'world'
    arrays = [d for d in vm['Displays'] if d['Class'] == 'rviz_default_plugins/MarkerArray']
    assert arrays and arrays[0]['Topic']['Value'] == '/heli/markers'
    assert arrays[0]['Topic']['Reliability Policy'] == 'Reliable'  # what the node offers
