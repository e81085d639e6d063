"""Intra-process delivery between the nodes of one ``heli_stack`` process.

rclpy has no intra-process path: a message that one node of the process publishes for another
goes through Fast DDS (write, the in-process delivery to the reader, an executor event, the
take), about as much work per message as the whole lockstep step's Python. rclcpp solves this
for composed nodes with its intra-process manager; this module is the same idea for the stack's
rclpy nodes, without changing the node classes:

* :meth:`IntraProcess.compose` derives from each node class a class whose
  ``create_publisher``/``create_subscription``/``destroy_*`` register the entities here (the
  node's own code, QoS, callbacks and topics are untouched; the entities are still real DDS
  ones, so graph queries, matched counts and readers outside the process see them as before);
* a publish on a topic that readers of this process subscribe to hands the serialized message
  to each of them whose QoS the DDS match accepts (reliability, durability), into a keep-last
  inbox of the reader's depth (a sample that a newer one overtook is replaced and counted, as a
  keep-last DDS reader replaces it), and appends one delivery token per reader to one FIFO for
  the process. That FIFO is the order in which Fast DDS would have queued the readers' events
  (one per reader at the write, in write order), so the callbacks run in the same order as
  through DDS;
* the callbacks run on the executor's thread, never inside the publisher's call: a task
  (``executor.create_task``) takes up to :attr:`IntraProcess.batch` tokens at a time from the
  FIFO and calls each reader's callback with its oldest sample, then hands the executor back
  (its timers, services and DDS readers get their turn) and continues in a new task. A callback
  that publishes only appends to the FIFO: no re-entrancy, no lock held while a callback runs;
* the DDS write happens as before whenever a reader outside the process is matched (the
  writer's matched count exceeds its in-process readers: a ``ros2 topic echo``, a dashboard),
  and always for transient-local writers, whose late joiners outside get the history from DDS;
  a late joiner of this process gets the writer's history directly when it subscribes (DDS
  would send it a moment later, whenever the match completes). rclcpp's DDS readers then ignore
  local publications (rmw's
  ``ignore_local_publications``), which rclpy does not expose: the readers of this process
  receive that write too, and recognise it as the echo of a sample they already got by its
  bytes (each writer's samples arrive in order) and drop it;
* readers whose callback takes the message info, and messages arriving from other processes,
  go through DDS as before.

References:
    rclcpp's intra-process manager (``rclcpp/experimental/intra_process_manager.hpp``) and
    ``Publisher::publish``: in-process readers first, the DDS write only when
    ``get_subscription_count() > get_intra_process_subscription_count()``.
"""

from __future__ import annotations

import functools
import inspect
import struct
import threading
from collections import deque
from typing import Any, Callable

from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

__all__ = ['IntraProcess']

#: echoes remembered per (reader, writer): a DDS echo that is never taken (overwritten in a
#: keep-last DDS reader) is dropped with the older ones when a later echo of the writer arrives
_ECHOES = 1024
#: rosgraph_msgs/Clock: CDR encapsulation header, then builtin_interfaces/Time (int32, uint32)
_CLOCK = struct.Struct('<4xiI')


def _clock_decoder(msg_type: Any) -> Callable[[bytes], Any] | None:
    """A decoder for rosgraph_msgs/Clock, the one typed message of the lockstep loop (every
    sim-time node's TimeSource reads it each step): a third of ``deserialize_message``'s time."""
    if getattr(msg_type, '__module__', '').split('.')[0] != 'rosgraph_msgs':
        return None
    if msg_type.__name__ != 'Clock':
        return None

    def decode(data: bytes):
        if len(data) != _CLOCK.size:
            return deserialize_message(data, msg_type)
        msg = msg_type()
        msg.clock.sec, msg.clock.nanosec = _CLOCK.unpack(data)
        return msg

    return decode


def _one_argument(callback: Callable) -> bool:
    """Whether rclpy would call ``callback`` with the message only (as its Subscription does)."""
    try:
        inspect.signature(callback).bind(object())
    except TypeError:
        return False
    return True


class _Reader:
    """A subscription of this process as the intra-process path sees it."""

    __slots__ = (
        'topic',
        'callback',
        'msg_type',
        'raw',
        'reliable',
        'latched',
        'inbox',
        'echoes',
        'alive',
        'overtaken',
        'sub',
        'decode',
        'lock',
    )

    def __init__(self, callback: Callable, msg_type: Any, raw: bool, lock) -> None:
        self.lock = lock  # the manager's: the echoes are filled by the publishing thread
        self.callback = callback
        self.msg_type = msg_type
        self.raw = raw
        self.topic = ''
        self.reliable = self.latched = False
        self.inbox: deque = deque()
        #: writer id -> serialized samples this reader got directly and will also get from DDS
        self.echoes: dict[int, deque] = {}
        self.alive = True
        self.overtaken = 0
        self.sub = None
        #: CDR bytes -> what the callback takes; None: the bytes themselves (raw subscription)
        self.decode: Callable[[bytes], Any] | None = (
            None if raw else (_clock_decoder(msg_type) or self._deserialize)
        )

    def bind(self, sub) -> None:
        qos = sub.qos_profile
        self.sub = sub
        self.topic = sub.topic_name
        self.reliable = qos.reliability == ReliabilityPolicy.RELIABLE
        self.latched = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
        self.inbox = deque(maxlen=max(int(qos.depth), 1))

    def _deserialize(self, data: bytes):
        return deserialize_message(data, self.msg_type)

    def from_dds(self, data: bytes) -> None:
        """The DDS callback: drop the echo of a sample delivered directly, pass on the rest."""
        if self.echoes and self._is_echo(data):
            return
        decode = self.decode
        self.callback(data if decode is None else decode(data))

    def _is_echo(self, data: bytes) -> bool:
        with self.lock:
            for echoes in self.echoes.values():
                if not echoes:
                    continue
                if echoes[0] == data:
                    echoes.popleft()
                    return True
                try:
                    i = echoes.index(data)
                except ValueError:
                    continue
                for _ in range(i + 1):  # the writer's older echoes were overwritten in DDS
                    echoes.popleft()
                return True
        return False


class _Writer:
    __slots__ = ('pub', 'handle', 'topic', 'msg_type', 'reliable', 'latched', 'readers', 'history')

    def __init__(self, pub: Publisher) -> None:
        qos = pub.qos_profile
        self.pub = pub
        self.handle = pub.handle  # the rcl publisher: its matched count per publish
        self.topic = pub.topic_name
        self.msg_type = pub.msg_type
        self.reliable = qos.reliability == ReliabilityPolicy.RELIABLE
        self.latched = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
        #: the readers of this process that DDS would match with this writer
        self.readers: list[_Reader] = []
        #: transient-local: the samples a late joiner gets (the writer's keep-last depth)
        self.history = deque(maxlen=max(int(qos.depth), 1)) if self.latched else None

    def accepts(self, r: _Reader) -> bool:
        return (
            r.msg_type is self.msg_type
            and (self.reliable or not r.reliable)
            and (self.latched or not r.latched)
        )


class IntraProcess:
    """The intra-process manager of one process: see the module docstring.

    Usage: build the nodes from :meth:`compose` (``manager.compose(SimNode)(...)``), then
    :meth:`attach` the executor that spins them and :meth:`enable`, or :meth:`release` them;
    until then every message goes through DDS as without it (so a choice made once the nodes
    exist, for example from the sim's mode, takes effect without rebuilding anything).

    Args:
        batch: tokens a delivery task handles before it hands the executor back, so timers and
            services wait at most that many callbacks.
    """

    def __init__(self, batch: int = 128) -> None:
        self.batch = batch
        self.enabled = False
        self.released = False
        self._executor = None
        self._readers: dict[str, list[_Reader]] = {}
        self._writers: dict[str, list[_Writer]] = {}
        self._by_sub: dict[int, _Reader] = {}
        self._by_pub: dict[int, _Writer] = {}
        self._queue: deque[_Reader] = deque()
        self._lock = threading.Lock()  # FIFO, inboxes and the task flag: publisher vs executor
        self._scheduled = False
        #: counters, for the log line at exit and the tests
        self.delivered = 0
        self._overtaken_gone = 0  # of readers destroyed since
        #: topic -> writes that also went through DDS (a reader outside the process, latched)
        self.dds_writes: dict[str, int] = {}

    # -- set-up ------------------------------------------------------------------------------
    def compose(self, cls: type) -> type:
        """``cls`` with its publishers and subscriptions registered here (same behaviour)."""
        manager = self

        class Composed(cls):
            def create_publisher(self, msg_type, topic, qos_profile, **kwargs):
                pub = super().create_publisher(msg_type, topic, qos_profile, **kwargs)
                if not manager.released:
                    manager._add_writer(pub)
                return pub

            def create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
                raw = bool(kwargs.pop('raw', False))
                # released, or the callback wants the message info: DDS only
                if manager.released or not _one_argument(callback):
                    return super().create_subscription(
                        msg_type, topic, callback, qos_profile, raw=raw, **kwargs
                    )
                reader = _Reader(callback, msg_type, raw, manager._lock)
                sub = super().create_subscription(
                    msg_type, topic, reader.from_dds, qos_profile, raw=True, **kwargs
                )
                manager._add_reader(reader, sub)
                return sub

            def destroy_subscription(self, subscription) -> bool:
                manager._remove_reader(subscription)
                return super().destroy_subscription(subscription)

            def destroy_publisher(self, publisher) -> bool:
                manager._remove_writer(publisher)
                return super().destroy_publisher(publisher)

        Composed.__name__ = Composed.__qualname__ = cls.__name__
        Composed.__module__ = cls.__module__
        Composed.__doc__ = cls.__doc__
        return Composed

    def attach(self, executor) -> None:
        """The executor whose thread runs the callbacks (``create_task``: rclpy's executors,
        the EventsExecutor included)."""
        self._executor = executor

    def enable(self) -> None:
        """Deliver directly from now on (needs :meth:`attach`). A sample already written to DDS
        reaches the readers from DDS: it was not delivered directly, so it is no echo."""
        if self._executor is None:
            raise RuntimeError('IntraProcess.enable() before attach()')
        self.enabled = True

    def release(self) -> None:
        """Give the nodes back to DDS for good: publishers and subscription callbacks as rclpy
        made them, nothing registered from now on (heli_stack in realtime)."""
        if self.enabled:
            raise RuntimeError('IntraProcess.release() after enable()')
        with self._lock:
            self.released = True
            for w in self._by_pub.values():
                del w.pub.publish  # the class's publish again
            for r in self._by_sub.values():
                r.sub.callback = r.callback
                r.sub.raw = r.raw
            self._by_pub.clear()
            self._by_sub.clear()
            self._readers.clear()
            self._writers.clear()

    def idle(self) -> bool:
        """No delivery waiting."""
        with self._lock:
            return not self._queue

    @property
    def overtaken(self) -> int:
        """Samples replaced in a keep-last inbox before their reader got them (all readers)."""
        return self._overtaken_gone + sum(r.overtaken for r in self._by_sub.values())

    def summary(self) -> str:
        """One line: deliveries, overtaken samples, the writes that also went through DDS."""
        dds = ', '.join(f'{t} {n}' for t, n in sorted(self.dds_writes.items())) or 'none'
        return (
            f'intra-process: {self.delivered} deliveries, {self.overtaken} overtaken in '
            f'keep-last readers; also written to DDS (readers outside the process, or '
            f'transient-local): {dds}'
        )

    # -- registry ----------------------------------------------------------------------------
    def _add_writer(self, pub: Publisher) -> None:
        w = _Writer(pub)
        with self._lock:
            w.readers = [r for r in self._readers.get(w.topic, ()) if w.accepts(r)]
            self._writers.setdefault(w.topic, []).append(w)
            self._by_pub[id(pub)] = w
        # an instance attribute: the node's ``self._pub.publish(...)`` comes here
        pub.publish = functools.partial(self._publish, w)

    def _remove_writer(self, pub: Publisher) -> None:
        with self._lock:
            w = self._by_pub.pop(id(pub), None)
            if w is not None:
                self._writers[w.topic].remove(w)
                for r in self._readers.get(w.topic, ()):
                    r.echoes.pop(id(w), None)

    def _add_reader(self, reader: _Reader, sub) -> None:
        reader.bind(sub)
        start = False
        with self._lock:
            self._readers.setdefault(reader.topic, []).append(reader)
            self._by_sub[id(sub)] = reader
            for w in self._writers.get(reader.topic, ()):
                if not w.accepts(reader):
                    continue
                w.readers = [*w.readers, reader]
                if self.enabled and reader.latched and w.history:
                    # a late joiner: the writer's history now, in order, before anything newer
                    # (DDS would send it a little later, as the match completes: that copy is
                    # an echo, dropped), so a recorder records the same states run after run
                    echoes = reader.echoes.setdefault(id(w), deque(maxlen=_ECHOES))
                    for data in w.history:
                        reader.inbox.append(data)
                        self._queue.append(reader)
                        echoes.append(data)
                    self.delivered += len(w.history)
                    start = not self._scheduled
                    self._scheduled = True
        if start:
            self._executor.create_task(self._pump)

    def _remove_reader(self, sub) -> None:
        with self._lock:
            reader = self._by_sub.pop(id(sub), None)
            if reader is None:
                return
            reader.alive = False
            reader.inbox.clear()
            self._overtaken_gone += reader.overtaken
            self._readers[reader.topic].remove(reader)
            for w in self._writers.get(reader.topic, ()):
                if reader in w.readers:
                    w.readers = [r for r in w.readers if r is not reader]

    # -- the hot path ------------------------------------------------------------------------
    def _publish(self, w: _Writer, msg) -> None:
        readers = w.readers
        if w.history is None and (not self.enabled or not readers):
            Publisher.publish(w.pub, msg)
            return
        if type(msg) is bytes:
            data = msg
        elif isinstance(msg, bytes):
            data = bytes(msg)
        elif isinstance(msg, w.msg_type):
            data = serialize_message(msg)
        else:
            raise TypeError(f'Expected {w.msg_type}, got {type(msg)}')
        if w.history is not None:
            # kept for late joiners of this process, and written to DDS as these bytes, which
            # their DDS copy of the history is then recognised by
            with self._lock:
                w.history.append(data)
            if not self.enabled or not readers:
                Publisher.publish(w.pub, data)
                return
        queue = self._queue
        with self._lock:
            for r in readers:
                inbox = r.inbox
                if len(inbox) == inbox.maxlen:
                    r.overtaken += 1
                inbox.append(data)
                queue.append(r)
            start = not self._scheduled
            self._scheduled = True
            self.delivered += len(readers)
        if start:
            self._executor.create_task(self._pump)
        # as rclcpp: through DDS too while a reader outside the process is matched (the count
        # includes the readers of this process, whose DDS readers match as well)
        if w.latched or w.handle.get_subscription_count() > len(readers):
            key = id(w)
            with self._lock:
                for r in readers:
                    echoes = r.echoes.get(key)
                    if echoes is None:
                        echoes = r.echoes[key] = deque(maxlen=_ECHOES)
                    echoes.append(data)
                self.dds_writes[w.topic] = self.dds_writes.get(w.topic, 0) + 1
            Publisher.publish(w.pub, data)

    def _pump(self) -> None:
        """Run up to :attr:`batch` deliveries in FIFO order, then yield to the executor.

        Each token is taken when its turn comes, and its reader's sample from the reader's inbox
        then, as a DDS take would be, so a sample that a callback of the same run published is
        seen the same way. The FIFO is a deque (atomic appends and pops): publishers append
        under the lock, and the empty FIFO is found under it before the task ends, so no token
        is left without a task to run it.
        """
        queue = self._queue
        popleft = queue.popleft
        for _ in range(self.batch):
            try:
                r = popleft()
            except IndexError:
                with self._lock:
                    if not queue:
                        self._scheduled = False
                        return
                continue
            inbox = r.inbox
            if inbox and r.alive:  # empty: overtaken, an earlier token took the newest
                decode = r.decode
                try:
                    data = inbox.popleft()
                    r.callback(data if decode is None else decode(data))
                except BaseException:
                    self._resume()  # the tokens after it stay queued, as DDS events would
                    raise
        self._executor.create_task(self._pump)  # more to do: the executor's other work first

    def _resume(self) -> None:
        """A callback raised: a new task for what is still queued."""
        with self._lock:
            self._scheduled = bool(self._queue)
        if self._scheduled:
            self._executor.create_task(self._pump)
