"""Read a heli-ftc bag (rosbag2, MCAP or sqlite3) into NumPy arrays.

The result is a :class:`~heli_score.run.RunData`.

Pure module (no rclpy, no heli_interfaces import): messages are decoded from their CDR bytes,
the loop's types many rows at once (:mod:`heli_score.columns`, :mod:`heli_score.accumulate`),
with types from the bag's embedded definitions (:mod:`heli_score.typestore`). Indexed MCAP
(:mod:`heli_score.mcap_rows`) and sqlite3 (:mod:`heli_score.sqlite_rows`) files are read
directly; anything else through rosbags' generic reader. FaultState and FdiState messages
become documents (:mod:`heli_score.documents`).
"""

from __future__ import annotations

from pathlib import Path

from rosbags.rosbag2 import Reader
from rosbags.rosbag2.storage_mcap import McapReader
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader

from heli_common.contract import graph
from heli_score.accumulate import TopicColumns
from heli_score.documents import fault_rows, fdi_messages
from heli_score.mcap_rows import read_mcap
from heli_score.run import BagError, RunData
from heli_score.sqlite_rows import read_sqlite
from heli_score.typestore import bag_typestore

__all__ = ['TOPICS', 'read_run']

#: topic -> (role, expected type)
TOPICS = {
    graph.GROUND_TRUTH.name: ('truth', graph.JOINT_STATE),
    graph.MEASURED_JOINT_STATES.name: ('measured', graph.JOINT_STATE),
    graph.JOINT_STATES.name: ('encoder', graph.JOINT_STATE),
    graph.CONTROLLER_STATE_TOPIC.name: ('controller', graph.CONTROLLER_STATE),
    graph.VOLTAGE_CMD.name: ('voltage_cmd', graph.MOTOR_VOLTAGES),
    graph.MOTOR_VOLTAGES_TOPIC.name: ('motor_voltages', graph.MOTOR_VOLTAGES),
    graph.FAULT_STATE_TOPIC.name: ('fault_state', graph.FAULT_STATE),
    # controller fdi.mode monitor/active, heli_fdi_node
    graph.FDI_STATE_TOPIC.name: ('fdi_state', graph.FDI_STATE),
}


def read_run(path: str | Path) -> RunData:
    """Read the topics of :data:`TOPICS` from the bag folder ``path``.

    Indexed MCAP files and sqlite3 files are read directly; anything else (unindexed MCAP,
    per-message compression) through rosbags' generic reader. Memory: the returned arrays
    (allocated once, for the message counts of ``metadata.yaml``) plus a batch.

    Raises:
        BagError: the bag cannot be opened or read (missing, truncated, corrupt).
    """
    path = Path(path)
    run = RunData(path)
    try:
        reader = Reader(path)
        reader.open()
    except Exception as err:  # noqa: BLE001 - rosbags raises several kinds; all mean "unreadable"
        raise BagError(_why(err)) from err
    try:
        mine = [
            c for c in reader.connections if c.topic in TOPICS and c.msgtype == TOPICS[c.topic][1]
        ]
        wanted = {c.topic for c in mine}
        store = bag_typestore(mine, sorted({c.msgtype for c in mine}))
        # arrays are sized from the recorded counts, at most one message per 31 bytes of storage
        limit = sum(f.stat().st_size for f in path.iterdir() if f.is_file()) // 31 + 1
        hint = {
            t: min(limit, sum(c.msgcount for c in reader.connections if c.topic == t))
            for t in wanted
        }
        accs = {t: TopicColumns(TOPICS[t][1], store, hint[t]) for t in wanted}
        faults: list = []
        storages = getattr(reader.storage, 'storages', None)
        generic = storages is None or reader.storage.metadata.compression_mode == 'message'
        if not generic:
            for st in storages:
                conns = [
                    c
                    for c in st.connections
                    if c.topic in wanted and c.msgtype == TOPICS[c.topic][1]
                ]
                if isinstance(st, McapReader) and st.chunks:
                    read_mcap(st, conns, accs, run.counts)
                elif isinstance(st, Sqlite3Reader):
                    read_sqlite(st, conns, accs, run.counts)
                else:
                    for conn, bag_ts, raw in st.messages(conns):
                        accs[conn.topic].add_raw(raw)
                        run.counts[conn.topic] = run.counts.get(conn.topic, 0) + 1
        else:
            conns = [c for c in reader.connections if c.topic in wanted]
            for conn, bag_ts, raw in reader.messages(connections=conns):
                accs[conn.topic].add_raw(raw)
                run.counts[conn.topic] = run.counts.get(conn.topic, 0) + 1
        for topic, acc in accs.items():
            if acc.msgtype == graph.FAULT_STATE:
                faults = fault_rows(acc.messages(), store)
                continue
            if acc.msgtype == graph.FDI_STATE:
                run.fdi = fdi_messages(acc.messages(), store)
                continue
            s = acc.series()
            accs[topic] = None
            if len(s):
                run.series[TOPICS[topic][0]] = s
        run.faults = faults
    except BagError:
        raise
    except Exception as err:  # noqa: BLE001 - corrupt data surfaces as many exception types
        raise BagError(_why(err)) from err
    finally:
        try:
            reader.close()
        except Exception:  # noqa: BLE001
            pass
    return run


def _why(err: Exception) -> str:
    text = (str(err).strip() or type(err).__name__).splitlines()[0]
    return text
