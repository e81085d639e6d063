"""Read a heli-ftc bag (rosbag2, MCAP or sqlite3) into NumPy arrays.

The result is a :class:`~heli_score.run.RunData`.

Pure module (no rclpy, no heli_interfaces import): the bag is opened and its topics read by
:class:`heli_bag.read.BagReader` (indexed MCAP and sqlite3 files directly, anything else through
rosbags' generic reader), with types from the bag's embedded definitions
(:func:`heli_bag.typestore.bag_typestore`); the loop's types are decoded from their CDR bytes
many rows at once (:mod:`heli_score.columns`, :mod:`heli_score.accumulate`). FaultState and
FdiState messages become documents (:mod:`heli_score.documents`).
"""

from __future__ import annotations

from pathlib import Path

from heli_bag.errors import BagCorruptError, BagError, why
from heli_bag.read import BagReader
from heli_bag.typestore import bag_typestore
from heli_common.contract import graph
from heli_score.accumulate import TopicColumns
from heli_score.documents import fault_rows, fdi_messages
from heli_score.run import RunData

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

    Memory: the returned arrays (allocated once, for the message counts of ``metadata.yaml``)
    plus a batch.

    Raises:
        heli_bag.errors.BagReadError: the bag cannot be opened or read (missing, truncated,
            corrupt); the message names the bag.
    """
    path = Path(path)
    run = RunData(path)
    with BagReader(path) as bag:
        try:
            mine = [
                c for c in bag.connections if c.topic in TOPICS and c.msgtype == TOPICS[c.topic][1]
            ]
            wanted = {c.topic: c.msgtype for c in mine}
            store = bag_typestore(mine, sorted({c.msgtype for c in mine}))
            # arrays are sized from the recorded counts, at most one message per 31 bytes
            limit = sum(f.stat().st_size for f in path.iterdir() if f.is_file()) // 31 + 1
            hint = {t: min(limit, bag.count(t)) for t in wanted}
            accs = {t: TopicColumns(TOPICS[t][1], store, hint[t]) for t in wanted}
            bag.read(wanted, accs, run.counts)
            faults: list = []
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
            raise BagCorruptError(f'{path}: corrupt bag: {why(err)}') from err
    return run
