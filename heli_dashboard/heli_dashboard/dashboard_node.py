"""ROS 2 node ``heli_dashboard``: the live web view of the graph, and ``/heli/markers``.

A *viewer*, not a loop node (README "Realtime on a busy machine"):

* normal scheduling for every thread (no ``realtime.priority``);
* the loop's topics (``/heli/ground_truth``, ``/heli/measured_joint_states``,
  ``/heli/controller_state``, ``/heli/motor_voltages``, ``/heli/fdi_state``) are read by
  best-effort keep-last-1 readers of a node that no executor spins: a timer at ``page.rate``
  takes the newest sample of each (the decimation: nothing is handled per 200 Hz sample in
  Python, and the writers never wait for this reader, nor resend to it);
* the web server (:mod:`heli_dashboard.server`) runs in a thread of its own; the node hands it
  ready JSON texts, and takes fault requests from it through a queue that the same timer
  drains, so every rclpy call stays in the executor's thread;
* a page that goes away, or this process killed with -9, leaves the graph as it was (a
  best-effort reader that vanishes costs the writers nothing).

Published: ``/heli/markers`` (visualization_msgs/MarkerArray, frame ``markers.frame``) at
``markers.rate`` from the ground truth, with the reference pose as a ghost, only while someone
subscribes and the ground truth is fresh (markers live 0.5 s, so a stopped sim shows as gone
in RViz and Foxglove too).

Fault requests from the page are parsed and checked by
:func:`heli_fault_injector.request.fault_from_fields` (``heli_fault``'s parser and the
injector's own check) before anything is sent; then they go to the injector's own services
``/heli/fault_injector/inject`` and ``/clear``: the page can call nothing else in the graph.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import queue
import sys
import time
from concurrent.futures import Future
from typing import Any

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from heli_common.contract import graph
from heli_common.contract.params import ParamSpec, package_defaults
from heli_common.runtime import node_main
from heli_common.runtime.node_main import HeliNode, declare_described
from heli_common.runtime.qos import profile
from heli_common.wire.conversions import stamp_to_ns
from heli_dashboard import rig
from heli_dashboard.server import WebServer, allowed_host_names, is_loopback

NODE_NAME = 'heli_dashboard'
MARKERS_TOPIC = '/heli/markers'

SPECS = [
    ParamSpec(
        'http.host', 'address the page is served on (127.0.0.1: this machine only)', read_only=True
    ),
    ParamSpec(
        'http.port',
        'TCP port of the page (1-65535; 0 = any free port)',
        min=0,
        max=65535,
        read_only=True,
    ),
    ParamSpec('http.allowed_hosts', 'extra Host names the page may be opened by', read_only=True),
    ParamSpec(
        'page.rate',
        'Hz: newest samples read and sent to the pages (5-60)',
        min=5.0,
        max=60.0,
        read_only=True,
    ),
    ParamSpec(
        'page.window', 's of plant time on the charts (2-300)', min=2.0, max=300.0, read_only=True
    ),
    ParamSpec(
        'stale_after',
        "s without a node's data before it shows as missing (0.05-10)",
        min=0.05,
        max=10.0,
        read_only=True,
    ),
    ParamSpec(
        'markers.rate',
        'Hz of /heli/markers (0 = off, at most 30)',
        min=0.0,
        max=30.0,
        read_only=True,
    ),
    ParamSpec('markers.frame', 'frame_id of /heli/markers', read_only=True),
    ParamSpec('v_max.pitch', 'V, pitch voltage limit drawn on the chart', min=0.0, read_only=True),
    ParamSpec('v_max.yaw', 'V, yaw voltage limit drawn on the chart', min=0.0, read_only=True),
    ParamSpec(
        'inject_timeout',
        "s to wait for the injector's answer (0.5-60)",
        min=0.5,
        max=60.0,
        read_only=True,
    ),
]

#: the loop's topics, read by polling: key -> (topic, type module, type name, node that writes)
POLLED = {
    'truth': (graph.GROUND_TRUTH.name, 'sensor_msgs.msg', 'JointState'),
    'measured': (graph.MEASURED_JOINT_STATES.name, 'sensor_msgs.msg', 'JointState'),
    'ctl': (graph.CONTROLLER_STATE_TOPIC.name, 'heli_interfaces.msg', 'ControllerState'),
    'volts': (graph.MOTOR_VOLTAGES_TOPIC.name, 'heli_interfaces.msg', 'MotorVoltages'),
    'fdi': (graph.FDI_STATE_TOPIC.name, 'heli_interfaces.msg', 'FdiState'),
}
#: the nodes shown on the page: (label, node name, the data that says it runs)
WATCHED = (
    ('sim', graph.SIM_NODE, 'truth'),
    ('injector', graph.INJECTOR_NODE, 'measured'),
    ('controller', graph.CONTROLLER_NODE, 'ctl'),
)
#: a viewer's reader: the writer never waits for it and keeps nothing for it
VIEWER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
_MAX_QUEUED = 8  # fault requests waiting for the executor thread


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _pair(values) -> list[float | None]:
    return [_finite(float(v)) for v in list(values)[:2]]


class DashboardNode(HeliNode):
    """The dashboard: polls the loop's newest samples, serves the page, publishes markers."""

    def __init__(self, parameter_overrides: list[Parameter] | None = None) -> None:
        super().__init__(NODE_NAME, parameter_overrides=parameter_overrides or [])
        from sensor_msgs.msg import TimeReference
        from std_msgs.msg import Float64, UInt64
        from visualization_msgs.msg import MarkerArray

        from heli_interfaces.msg import FaultState
        from heli_interfaces.srv import ClearFaults, InjectFault

        self._srv_types = (InjectFault, ClearFaults)
        defaults = package_defaults('heli_dashboard', 'dashboard.yaml', NODE_NAME)
        self._v = declare_described(self, SPECS, defaults)
        log = self.get_logger()
        host = str(self._v['http.host'])
        if not is_loopback(host):
            log.warning(
                f'http.host {host}: anyone who can reach this machine on port '
                f'{self._v["http.port"]} can watch the graph and inject faults (the page has no '
                'login); use 127.0.0.1 unless that is what you want'
            )
        self._t0_wall = time.time()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)

        # the loop's topics: a node no executor spins, read by the poll timer
        self._reader = rclpy.create_node(
            f'{NODE_NAME}_reader',
            context=self.context,
            start_parameter_services=False,
            enable_rosout=False,
        )
        self._polled = {}
        for key, (topic, module, name) in POLLED.items():
            cls = getattr(__import__(module, fromlist=[name]), name)
            self._polled[key] = self._reader.create_subscription(
                cls, topic, lambda m: None, VIEWER_QOS
            )
        self._latest: dict[str, Any] = {}
        self._seen: dict[str, float] = {}  # monotonic s of the newest take per key
        self._last_stamp: dict[str, int] = {}

        # slow topics: callbacks in the executor thread
        self._health: dict[str, Any] = {
            'missed_periods': None,
            'late_answers': None,
            'tick_gap_ms': None,
        }
        self._offset_ns: int | None = None  # wall - plant, from the sim's time reference
        self._faults: list[dict] = []
        self._faults_stamp: float | None = None
        latched = profile(graph.LATCHED)
        sim = graph.SIM_NODE
        self.create_subscription(
            UInt64,
            graph.private_name(sim, graph.SIM_MISSED_PERIODS),
            lambda m: self._set_health('missed_periods', int(m.data)),
            latched,
        )
        self.create_subscription(
            UInt64,
            graph.private_name(sim, graph.SIM_LATE_ANSWERS),
            lambda m: self._set_health('late_answers', int(m.data)),
            latched,
        )
        self.create_subscription(
            Float64,
            graph.private_name(sim, graph.SIM_TICK_GAP),
            lambda m: self._set_health('tick_gap_ms', _finite(m.data * 1e3)),
            latched,
        )
        self.create_subscription(
            TimeReference,
            graph.private_name(sim, graph.SIM_TIME_REFERENCE),
            self._on_time_reference,
            latched,
        )
        self.create_subscription(
            FaultState,
            graph.FAULT_STATE_TOPIC.name,
            self._on_fault_state,
            profile(graph.FAULT_STATE_TOPIC.qos),
        )

        # the injector's services, the only ones the page can reach
        self._inject_cli = self.create_client(InjectFault, graph.INJECT_SERVICE)
        self._clear_cli = self.create_client(ClearFaults, graph.CLEAR_SERVICE)
        self._requests: queue.SimpleQueue = queue.SimpleQueue()
        self._pending: list[tuple[Any, Future, float, str]] = []

        self._markers_pub = None
        self._marker_type = MarkerArray
        if self._v['markers.rate'] > 0:
            self._markers_pub = self.create_publisher(
                MarkerArray, MARKERS_TOPIC, profile(graph.QosSpec(1))
            )
            self.create_timer(
                1.0 / self._v['markers.rate'], self._publish_markers, clock=self._steady
            )

        # node status and the state message
        self._status: dict[str, dict] = {}
        self._names: set[str] = set()
        self._fdi_writers: list[str] = []
        self._fdi_node = graph.FDI_NODE  # who wrote /heli/fdi_state last seen
        self._state_text = ''
        self._state_dirty = True
        self._cpu = (time.monotonic(), time.process_time(), None)
        self._frames = 0

        self._server = WebServer(
            host=host,
            port=int(self._v['http.port']),
            allowed=allowed_host_names(host, list(self._v['http.allowed_hosts'] or [])),
            on_inject=self._web_inject,
            on_clear=self._web_clear,
            greeting=self._greeting,
            on_refused=lambda line: self.get_logger().warning(
                f'refused: {line}', throttle_duration_sec=1.0
            ),
        )
        self._server.start()  # OSError: the port is taken (main says so in one line)
        shown = f'[{host}]' if ':' in host else host
        self.url = (
            f'http://{"127.0.0.1" if host in ("0.0.0.0", "") else shown}:{self._server.port}/'
        )
        self.create_timer(1.0 / self._v['page.rate'], self._poll, clock=self._steady)
        self.create_timer(0.5, self._refresh_state, clock=self._steady)
        self._refresh_graph()
        log.info(f'dashboard on {self.url} (page rate {self._v["page.rate"]:g} Hz)')
        self.ready()

    # -- ROS side (executor thread) ----------------------------------------------------------
    def _set_health(self, key: str, value) -> None:
        self._health[key] = value
        self._state_dirty = True

    def _on_time_reference(self, msg) -> None:
        self._offset_ns = stamp_to_ns(msg.header.stamp) - stamp_to_ns(msg.time_ref)

    def _on_fault_state(self, msg) -> None:
        self._faults = [
            {
                'id': int(f.id),
                'active': bool(f.active),
                'target': f.description.target,
                'model': f.description.model,
                'magnitude': _pair(f.description.magnitude),
                'start': _finite(f.description.start),
                'duration': _finite(f.description.duration),
                'seed': int(f.description.seed),
            }
            for f in msg.faults
        ]
        self._faults_stamp = time.time()
        self._state_dirty = True
        self._refresh_state(force=True)

    def _take(self) -> None:
        now = time.monotonic()
        for key, sub in self._polled.items():
            newest = None
            with sub.handle:
                while True:
                    got = sub.handle.take_message(sub.msg_type, sub.raw)
                    if got is None:
                        break
                    newest = got[0]
            if newest is not None:
                self._latest[key] = newest
                self._seen[key] = now

    def _fresh(self, key: str, now: float) -> bool:
        return now - self._seen.get(key, -math.inf) < self._v['stale_after']

    def _plant_now(self) -> float | None:
        """Plant time now, s: from the sim's time reference, else the newest sample's stamp
        moved on by the wall time since it was read (so the charts scroll when data stops)."""
        if self._offset_ns is not None:
            return (time.time_ns() - self._offset_ns) * 1e-9
        truth = self._latest.get('truth')
        if truth is None:
            return None
        return stamp_to_ns(truth.header.stamp) * 1e-9 + (time.monotonic() - self._seen['truth'])

    def _new(self, key: str, now: float):
        """The newest sample of ``key`` if it is fresh and not sent yet."""
        msg = self._latest.get(key)
        if msg is None or not self._fresh(key, now):
            return None
        ns = stamp_to_ns(msg.header.stamp)
        if self._last_stamp.get(key) == ns:
            return None
        self._last_stamp[key] = ns
        return msg

    def _poll(self) -> None:
        self._take()
        self._serve_requests()
        if not self._server.clients:
            return
        now = time.monotonic()
        frame: dict[str, Any] = {'k': 'frame', 't': self._plant_now(), 'w': time.time()}
        if self._offset_ns is not None:
            frame['off'] = self._offset_ns * 1e-9
        ctl = self._latest.get('ctl') if self._fresh('ctl', now) else None
        truth = self._new('truth', now)
        if truth is not None:
            meas = self._latest.get('measured') if self._fresh('measured', now) else None
            frame['a'] = [
                stamp_to_ns(truth.header.stamp) * 1e-9,
                *_pair(truth.position),
                *(_pair(meas.position) if meas is not None else [None, None]),
                *(_pair(ctl.reference) if ctl is not None else [None, None]),
            ]
        volts = self._new('volts', now)
        if volts is not None:
            frame['v'] = [
                stamp_to_ns(volts.header.stamp) * 1e-9,
                _finite(volts.pitch),
                _finite(volts.yaw),
                *(_pair(ctl.command) if ctl is not None else [None, None]),
            ]
        new_ctl = self._new('ctl', now)
        if new_ctl is not None:
            frame['s'] = [stamp_to_ns(new_ctl.header.stamp) * 1e-9, *_pair(new_ctl.sliding)]
            frame['age'] = _finite(new_ctl.measurement_age * 1e3)
            frame['law'] = new_ctl.law
        self._frames += 1
        self._server.broadcast(json.dumps(frame, separators=(',', ':')))
        if self._state_dirty:
            self._refresh_state(force=True)

    def _refresh_graph(self) -> None:
        try:
            self._names = {n for n, _ in self.get_node_names_and_namespaces()}
            writers = self.get_publishers_info_by_topic(graph.FDI_STATE_TOPIC.name)
            self._fdi_writers = sorted({w.node_name for w in writers})
        except Exception:  # noqa: BLE001 - the graph can be read again next time
            pass

    def _node_status(self, now: float, wall: float) -> dict[str, dict]:
        out = {}
        keys = list(WATCHED)
        if 'fdi' in self._seen or self._fdi_writers:
            # the controller (fdi.mode monitor or active) or heli_fdi_node
            keys.append(('fdi', ' + '.join(self._fdi_writers) or self._fdi_node, 'fdi'))
            self._fdi_node = keys[-1][1]
        for label, name, key in keys:
            fresh = self._fresh(key, now)
            prev = self._status.get(label)
            state = 'live' if fresh else 'missing'
            if prev is not None and prev['state'] == state:
                since = prev['since']
            elif fresh:
                since = wall
            elif key in self._seen:
                since = wall - (now - self._seen[key])
            else:
                since = self._t0_wall
            topic = POLLED[key][0]
            if fresh:
                why = f'{topic} flowing'
            elif key not in self._seen:
                why = f'no {topic} yet'
            else:
                why = f'no {topic} for {now - self._seen[key]:.1f} s'
            if not fresh:
                why += (
                    f'; {name} is still listed in the graph (stopped, paused, hung or killed)'
                    if name in self._names
                    else f'; {name} is not in the graph'
                )
            out[label] = {'state': state, 'since': since, 'node': name, 'why': why}
        return out

    def _fdi_summary(self, now: float) -> dict | None:
        msg = self._latest.get('fdi')
        if msg is None:
            return None
        return {
            'fresh': self._fresh('fdi', now),
            'mode': msg.mode,
            'alarm': bool(msg.alarm),
            'detected': bool(msg.detected),
            'isolated': bool(msg.isolated),
            'location': msg.location,
            'model': msg.model,
            'axes': [bool(a) for a in msg.axes],
            'compensating': bool(msg.compensating),
            'bias': _pair(msg.bias),
            'loss': _pair(msg.loss),
            'damping_delta': _pair(msg.damping_delta),
            'sensor_additive': _pair(msg.sensor_additive),
        }

    def _refresh_state(self, force: bool = False) -> None:
        now, wall = time.monotonic(), time.time()
        self._refresh_graph()
        mono0, cpu0, share = self._cpu
        if now - mono0 >= 2.0:
            share = (time.process_time() - cpu0) / (now - mono0)
            self._cpu = (now, time.process_time(), share)
        ctl = self._latest.get('ctl') if self._fresh('ctl', now) else None
        self._status = self._node_status(now, wall)
        state = {
            'k': 'state',
            'wall': wall,
            'nodes': self._status,
            'health': {
                **self._health,
                'measurement_age_ms': _finite(ctl.measurement_age * 1e3) if ctl else None,
                'law': ctl.law if ctl else None,
                'dashboard_cpu': share,
                'pages': len(self._server.clients),
                'skipped_frames': self._server.skipped,
            },
            'faults': self._faults,
            'faults_at': self._faults_stamp,
            'fdi': self._fdi_summary(now),
        }
        self._state_text = json.dumps(state, separators=(',', ':'))
        self._state_dirty = False
        self._server.broadcast(self._state_text, 'state')

    def _publish_markers(self) -> None:
        pub = self._markers_pub
        now = time.monotonic()
        if pub is None or pub.get_subscription_count() == 0 or not self._fresh('truth', now):
            return
        truth = self._latest['truth']
        ctl = self._latest.get('ctl') if self._fresh('ctl', now) else None
        pitch, yaw = (float(v) for v in list(truth.position)[:2])
        parts = [('rig', p) for p in rig.rig_parts(pitch, yaw)]
        if ctl is not None:
            rp, ry = (float(v) for v in ctl.reference)
            parts += [('reference', p) for p in rig.rig_parts(rp, ry, ghost=True, with_base=False)]
        pub.publish(self._marker_array(parts))

    def _marker_array(self, parts):
        from builtin_interfaces.msg import Duration
        from visualization_msgs.msg import Marker

        stamp = self.get_clock().now().to_msg()
        arr = self._marker_type()
        for i, (ns, p) in enumerate(parts):
            m = Marker()
            m.header.frame_id = str(self._v['markers.frame'])
            m.header.stamp = stamp
            m.ns = ns
            m.id = i
            m.type = Marker.CYLINDER if p.shape == 'cylinder' else Marker.CUBE
            m.action = Marker.ADD
            m.pose.position.x, m.pose.position.y, m.pose.position.z = p.position
            o = m.pose.orientation
            o.x, o.y, o.z, o.w = p.orientation
            m.scale.x, m.scale.y, m.scale.z = p.scale
            m.color.r, m.color.g, m.color.b, m.color.a = p.color
            m.lifetime = Duration(sec=0, nanosec=500_000_000)
            arr.markers.append(m)
        return arr

    # -- fault requests: parsed in the web thread, sent from the executor thread -------------
    def _web_inject(self, body: Any) -> Future | dict:
        from heli_fault_injector.faults import FaultError
        from heli_fault_injector.request import fault_from_fields

        try:
            spec = fault_from_fields(body)
        except FaultError as err:
            return {'ok': False, 'sent': False, 'message': str(err)}
        return self._queue('inject', spec)

    def _web_clear(self, body: Any) -> Future | dict:
        from heli_fault_injector.request import parse_ids

        if not isinstance(body, dict) or set(body) - {'ids'}:
            return {'ok': False, 'sent': False, 'message': 'a clear request is {"ids": [...]}'}
        try:
            ids = parse_ids(body.get('ids', []))
        except ValueError as err:
            return {'ok': False, 'sent': False, 'message': str(err)}
        return self._queue('clear', ids)

    def _queue(self, kind: str, payload) -> Future | dict:
        if self._requests.qsize() >= _MAX_QUEUED:
            return {'ok': False, 'sent': False, 'message': 'busy: too many requests at once'}
        fut: Future = Future()
        self._requests.put((kind, payload, fut))
        return fut

    def _serve_requests(self) -> None:
        InjectFault, ClearFaults = self._srv_types
        while True:
            try:
                kind, payload, fut = self._requests.get_nowait()
            except queue.Empty:
                break
            cli, service = (
                (self._inject_cli, graph.INJECT_SERVICE)
                if kind == 'inject'
                else (self._clear_cli, graph.CLEAR_SERVICE)
            )
            if not cli.service_is_ready():
                fut.set_result(
                    {
                        'ok': False,
                        'sent': False,
                        'message': f'{service} is not available: is heli_fault_injector running?',
                    }
                )
                continue
            if kind == 'inject':
                from heli_fault_injector.msgs import description_msg

                req = InjectFault.Request(fault=description_msg(payload))
            else:
                req = ClearFaults.Request(ids=list(payload))
            deadline = time.monotonic() + float(self._v['inject_timeout'])
            self._pending.append((cli.call_async(req), fut, deadline, service))
        still = []
        for rfut, fut, deadline, service in self._pending:
            if rfut.done():
                res = rfut.result()
                out = {'ok': bool(res.success), 'sent': True, 'message': res.message}
                if hasattr(res, 'id'):
                    out['id'] = int(res.id)
                fut.set_result(out)
            elif time.monotonic() > deadline:
                fut.set_result(
                    {
                        'ok': False,
                        'sent': True,
                        'message': f'no answer from {service} within '
                        f'{self._v["inject_timeout"]:g} s (the request may still apply)',
                    }
                )
            else:
                still.append((rfut, fut, deadline, service))
        self._pending = still

    # -- web side (server thread) ------------------------------------------------------------
    def _greeting(self) -> list[str]:
        from heli_fault_injector.faults import MAGNITUDE_DOC, MODELS, TARGETS

        hello = {
            'k': 'hello',
            'window': float(self._v['page.window']),
            'rate': float(self._v['page.rate']),
            'stale_after': float(self._v['stale_after']),
            'v_max': [float(self._v['v_max.pitch']), float(self._v['v_max.yaw'])],
            'targets': list(TARGETS),
            'models': {t: list(m) for t, m in MODELS.items()},
            'magnitude_doc': {f'{t} {m}': d for (t, m), d in MAGNITUDE_DOC.items()},
            'domain': self.context.get_domain_id(),
        }
        texts = [json.dumps(hello)]
        if self._state_text:
            texts.append(self._state_text)
        return texts

    def close(self) -> None:
        """Stop the web server (the pages see the socket close)."""
        self._server.stop()

    def destroy_node(self) -> None:
        self._reader.destroy_node()
        super().destroy_node()


DESCRIPTION = (
    'The live view of the graph on this ROS domain: a web page (angles, voltages, sliding '
    "variables, the rig, loop health, FDI, a fault panel through the injector's services) on "
    'http://127.0.0.1:8080 by default, and /heli/markers for RViz and Foxglove.'
)


def build_parser(prog: str | None) -> argparse.ArgumentParser:
    lines = [f'  {s.name}: {s.description}' for s in SPECS]
    parser = argparse.ArgumentParser(
        prog=prog,
        description=DESCRIPTION,
        epilog='parameters (set with --ros-args -p NAME:=VALUE or --params-file FILE):\n'
        + '\n'.join(lines)
        + '\n\n--host and --port set http.host and http.port. Serving on anything but '
        'loopback lets anyone on the network inject faults.',
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument('--host', help='address to serve on (default 127.0.0.1)')
    parser.add_argument('--port', type=int, help='TCP port (default 8080; 0 = any free port)')
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    prog = os.path.basename(argv[0]) if argv else 'heli_dashboard'
    parser = build_parser(prog)
    args = parser.parse_args(rclpy.utilities.remove_ros_args(argv)[1:])
    overrides = []
    if args.host is not None:
        if not args.host.strip():
            parser.error('--host must not be empty')
        overrides.append(Parameter('http.host', value=args.host.strip()))
    if args.port is not None:
        if not 0 <= args.port <= 65535:
            parser.error(f'--port must lie in 0-65535, got {args.port}')
        overrides.append(Parameter('http.port', value=args.port))
    node_main.init(argv)
    executor = node_main.make_executor()
    node = None
    try:
        node = DashboardNode(overrides)
        executor.add_node(node)
        print(f'heli_dashboard: open {node.url}', flush=True)
        node_main.spin(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (KeyError, ValueError, ParameterException) as err:
        print(f'{prog}: {node_main.start_error(err)}', file=sys.stderr)
        node_main.settle_discovery()
        return 2
    except OSError as err:
        print(f'{prog}: cannot serve the page: {err.strerror or err}', file=sys.stderr)
        node_main.settle_discovery()
        return 2
    finally:
        if node is not None:
            node.close()
        node_main.teardown(executor, [node])
    return 0
