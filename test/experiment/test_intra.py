"""heli_experiment.intra: intra-process delivery between composed rclpy nodes, over real DDS.

Small nodes in the test process, composed through :class:`IntraProcess` on a context of their
own and spun by rclpy's EventsExecutor as heli_stack spins them:

* a chain relayed inside the process reaches its readers with the same bytes and in the same
  order as through Fast DDS (the same nodes, not composed), and nothing is written to DDS;
* a keep-last 1 reader that falls behind gets the newest sample only, as a DDS reader does, and
  the overtaken ones are counted;
* a publish from another thread (the sim's realtime tick) returns before any callback runs:
  the callbacks run on the executor's thread, so a lock the publisher holds meanwhile (the
  sim's state lock) cannot deadlock them;
* a reader outside the process (another participant) gets every sample while the composed
  readers still get each exactly once (the DDS echo of their own samples dropped), and a
  sample from a publisher outside the process reaches the composed reader through DDS;
* a late transient-local reader gets the writer's history once, in order;
* nodes given back to DDS (``release``, heli_stack in realtime) are the plain classes again.
"""

from __future__ import annotations

import threading
import time

import pytest

pytestmark = pytest.mark.ros

N = 50


@pytest.fixture
def ctx(ros_env):
    import rclpy

    from heli_common.runtime.node_main import init

    context = rclpy.Context()
    init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    yield context
    rclpy.try_shutdown(context=context)


def _classes():
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from std_msgs.msg import String

    class Relay(Node):
        """/a -> /b, raw, like the injector's relay."""

        def __init__(self, **kw) -> None:
            super().__init__('relay', **kw)
            self.pub = self.create_publisher(String, '/b', 200)
            self.create_subscription(String, '/a', self.pub.publish, 200, raw=True)

    class Sink(Node):
        """Reads /a and /b raw, like the recorder; remembers order, bytes and thread."""

        def __init__(self, depth: int = 200, **kw) -> None:
            super().__init__('sink', **kw)
            self.got: list[tuple[str, bytes]] = []
            self.threads: set[int] = set()
            for topic in ('/a', '/b'):
                self.create_subscription(
                    String,
                    topic,
                    lambda d, t=topic: self._on(t, d),
                    QoSProfile(depth=depth),
                    raw=True,
                )

        def _on(self, topic: str, data: bytes) -> None:
            self.threads.add(threading.get_ident())
            self.got.append((topic, data))

    class Source(Node):
        def __init__(self, **kw) -> None:
            super().__init__('source', **kw)
            self.pub = self.create_publisher(String, '/a', 200)

    return Relay, Sink, Source, String


def _spin_until(executor, pred, timeout: float = 20.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end and not pred():
        executor.spin_once(timeout_sec=0.01)
    return pred()


def _graph(ctx, intra, sink_depth: int = 200):
    """Source, Relay, Sink on one EventsExecutor; composed when ``intra`` is given."""
    from rclpy.experimental.events_executor import EventsExecutor

    Relay, Sink, Source, _ = _classes()
    make = (lambda c: c) if intra is None else intra.compose
    ex = EventsExecutor(context=ctx)
    sink = make(Sink)(depth=sink_depth, context=ctx)
    relay = make(Relay)(context=ctx)
    source = make(Source)(context=ctx)
    for n in (sink, relay, source):
        ex.add_node(n)
    if intra is not None:
        intra.attach(ex)
        intra.enable()
    # every in-process reader matched in DDS too (what heli_stack's start-up waits for)
    assert _spin_until(
        ex,
        lambda: source.pub.get_subscription_count() == 2 and relay.pub.get_subscription_count(),
    )
    return ex, source, relay, sink


def _close(ex, *nodes) -> None:
    ex.shutdown()
    for n in nodes:
        n.destroy_node()


def _payloads(String, n: int) -> list[bytes]:
    from rclpy.serialization import serialize_message

    return [serialize_message(String(data=f'sample {i:04d}')) for i in range(n)]


def test_same_bytes_same_order_as_dds_and_no_dds_write(ctx):
    from heli_experiment.intra import IntraProcess

    *_, String = _classes()
    data = _payloads(String, N)
    orders = []
    for intra in (None, IntraProcess()):
        ex, source, relay, sink = _graph(ctx, intra)
        for d in data:  # a burst, as a lockstep step writes several topics in a row
            source.pub.publish(d)
        assert _spin_until(ex, lambda: len(sink.got) >= 2 * N), len(sink.got)
        ex.spin_once(timeout_sec=0.1)  # nothing more may come
        orders.append(list(sink.got))
        _close(ex, sink, relay, source)
        if intra is not None:
            assert intra.delivered == 3 * N  # relay and sink on /a, sink on /b
            assert intra.dds_writes == {}, intra.summary()
    dds, direct = orders
    assert [d for t, d in direct if t == '/a'] == data
    assert [d for t, d in direct if t == '/b'] == data
    assert direct == dds


def test_keep_last_reader_gets_the_newest_sample_only(ctx):
    from heli_experiment.intra import IntraProcess

    *_, String = _classes()
    data = _payloads(String, 5)
    got = {}
    for intra in (None, IntraProcess()):
        ex, source, relay, sink = _graph(ctx, intra, sink_depth=1)
        relay_ok = len(sink.got)
        for d in data:  # nobody spins meanwhile: the sink's reader keeps only the newest
            source.pub.publish(d)
        assert _spin_until(ex, lambda: any(t == '/a' for t, _ in sink.got[relay_ok:]))
        ex.spin_once(timeout_sec=0.2)
        got[intra is None] = [d for t, d in sink.got if t == '/a']
        _close(ex, sink, relay, source)
        if intra is not None:
            # /a: 4 of 5 overtaken in the sink; /b: the relay's 5 answers, 4 overtaken too
            assert intra.overtaken == 8, intra.summary()
    assert got[False] == got[True] == [data[-1]]


def test_callbacks_run_on_the_executor_thread_not_in_publish(ctx):
    from heli_experiment.intra import IntraProcess

    *_, String = _classes()
    intra = IntraProcess()
    ex, source, relay, sink = _graph(ctx, intra)
    state_lock = threading.Lock()  # as the sim's: held by its tick while it publishes
    answered = []

    def take_state_lock(_data) -> None:
        # the sim's command callback takes that lock (_accept_command): run inside the
        # publisher's call, this would deadlock; on the executor thread it waits a moment
        answered.append(state_lock.acquire(timeout=5.0))
        state_lock.release()

    relay.create_subscription(String, '/b', take_state_lock, 200, raw=True)
    errors = []

    def tick() -> None:
        try:
            for d in _payloads(String, N):
                with state_lock:
                    source.pub.publish(d)
                time.sleep(0.001)
        except Exception as err:  # noqa: BLE001 - reported below
            errors.append(err)

    t = threading.Thread(target=tick)
    t.start()
    assert _spin_until(ex, lambda: len(answered) == N and not t.is_alive(), 30.0), len(answered)
    t.join()
    executor_thread = threading.get_ident()
    _close(ex, sink, relay, source)
    assert not errors
    assert all(answered)
    assert sink.threads == {executor_thread}
    assert len([1 for topic, _ in sink.got if topic == '/a']) == N


def test_outside_reader_gets_every_sample_and_inside_readers_no_echo(ctx, ros_env):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from heli_common.runtime.node_main import init
    from heli_experiment.intra import IntraProcess

    *_, String = _classes()
    intra = IntraProcess()
    ex, source, relay, sink = _graph(ctx, intra)
    other = rclpy.Context()  # another participant: outside the composed process for DDS
    init(context=other, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('outside', context=other)
    oex = SingleThreadedExecutor(context=other)
    oex.add_node(node)
    seen = {'/a': [], '/b': []}
    for topic in seen:
        node.create_subscription(String, topic, seen[topic].append, 1000, raw=True)
    outside_pub = node.create_publisher(String, '/a', 10)
    try:
        assert _spin_until(
            ex,
            lambda: (
                source.pub.get_subscription_count() == 3
                and relay.pub.get_subscription_count() == 2
                and outside_pub.get_subscription_count() == 3
            ),
        )
        data = _payloads(String, N)
        for d in data:
            source.pub.publish(d)
            ex.spin_once(timeout_sec=0.0)
        end = time.monotonic() + 20.0
        while time.monotonic() < end and (len(seen['/a']) < N or len(seen['/b']) < N):
            ex.spin_once(timeout_sec=0.0)
            oex.spin_once(timeout_sec=0.005)
        for _ in range(50):  # every echo delivered and dropped
            ex.spin_once(timeout_sec=0.01)
        assert seen['/a'] == data and seen['/b'] == data
        assert [d for t, d in sink.got if t == '/a'] == data
        assert [d for t, d in sink.got if t == '/b'] == data
        assert intra.dds_writes == {'/a': N, '/b': N}
        # a sample from outside reaches the composed readers through DDS, once
        extra = _payloads(String, N + 1)[-1]
        outside_pub.publish(extra)
        assert _spin_until(ex, lambda: sink.got[-1] == ('/b', extra))
        for _ in range(20):
            ex.spin_once(timeout_sec=0.01)
        assert [d for t, d in sink.got if t == '/a'] == [*data, extra]
        assert [d for t, d in sink.got if t == '/b'] == [*data, extra]
    finally:
        oex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=other)
        _close(ex, sink, relay, source)


def test_late_joiner_gets_the_transient_local_history_once(ctx):
    """A transient-local reader subscribing late (the recorder on /heli/fault_state) gets the
    writer's history, in order and once, as through DDS: directly when it subscribes, its DDS
    copy dropped."""
    from rclpy.experimental.events_executor import EventsExecutor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile

    from heli_experiment.intra import IntraProcess

    *_, String = _classes()
    latched = QoSProfile(depth=5, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    data = _payloads(String, 4)
    got = {}
    for intra in (None, IntraProcess()):
        make = (lambda c: c) if intra is None else intra.compose
        ex = EventsExecutor(context=ctx)
        writer = make(Node)('state', context=ctx)
        reader = make(Node)('late', context=ctx)
        for n in (writer, reader):
            ex.add_node(n)
        if intra is not None:
            intra.attach(ex)
            intra.enable()
        pub = writer.create_publisher(String, '/state', latched)
        for d in data[:3]:
            pub.publish(d)
        box: list[bytes] = []
        sub = reader.create_subscription(String, '/state', box.append, latched, raw=True)
        if intra is not None:  # handed over at once, not whenever DDS completes the match
            assert intra.delivered == 3
        assert _spin_until(ex, lambda: len(box) >= 3 and sub.get_publisher_count() == 1)
        pub.publish(data[3])
        assert _spin_until(ex, lambda: len(box) >= 4)
        for _ in range(50):  # the DDS copy of the history, if any, arrives meanwhile
            ex.spin_once(timeout_sec=0.01)
        got[intra is None] = box
        _close(ex, writer, reader)
    assert got[True] == got[False] == data


def test_released_nodes_are_plain_dds_nodes(ctx):
    """heli_stack in realtime (``--intra-process auto``): the composed nodes given back to DDS
    publish and take exactly as the plain classes do, and what they create later stays plain."""
    from rclpy.experimental.events_executor import EventsExecutor
    from rclpy.publisher import Publisher

    from heli_experiment.intra import IntraProcess

    Relay, Sink, Source, String = _classes()
    intra = IntraProcess()
    ex = EventsExecutor(context=ctx)
    nodes = [intra.compose(c)(context=ctx) for c in (Sink, Relay, Source)]
    sink, relay, source = nodes
    typed: list = []
    typed_sub = relay.create_subscription(String, '/a', typed.append, 200)
    for n in nodes:
        ex.add_node(n)
    intra.release()
    late = relay.create_publisher(String, '/late', 10)
    assert 'publish' not in vars(source.pub) and 'publish' not in vars(late)
    assert source.pub.publish.__func__ is Publisher.publish
    assert typed_sub.callback == typed.append and not typed_sub.raw
    assert _spin_until(ex, lambda: source.pub.get_subscription_count() == 3)
    data = _payloads(String, N)
    for d in data:
        source.pub.publish(d)
    assert _spin_until(ex, lambda: len(sink.got) >= 2 * N and len(typed) == N)
    _close(ex, *nodes)
    assert [d for t, d in sink.got if t == '/a'] == data
    assert [m.data for m in typed] == [f'sample {i:04d}' for i in range(N)]
    assert intra.delivered == 0 and intra.dds_writes == {}
