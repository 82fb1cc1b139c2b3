"""Joint logs as ROS 2 bags (MCAP or sqlite3), through the `rosbags` library.

Written with rosbags' rosbag2 Writer and the standard ROS 2 Humble typestore (the
definitions of sensor_msgs/msg/JointState, std_msgs/msg/Header and
builtin_interfaces/msg/Time are the same in Jazzy), so that Foxglove, PlotJuggler and
`ros2 bag` read the types from the file itself. The storage file is written at the path
given (`run.mcap`, `run.db3`); a rosbag2 directory (metadata.yaml beside the storage
file) is made by `ros2 bag reindex` on a directory that holds it, for tools that need one.

Each message's header.stamp is the sample time, and so is the bag's receive time
(nanoseconds). Topics: apfc.logs.JOINT_STATES, DESIRED and ESTIMATES.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from apfc.errors import LogError
from apfc.logs import DESIRED, ESTIMATES, JOINT_STATES, JointLog, match_names

JOINT_STATE = "sensor_msgs/msg/JointState"
BAG_VERSION = 8  # rosbag2 metadata version: read by Humble and later


def typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def write(path: Path, log: JointLog) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = typestore()
    JointState = store.types[JOINT_STATE]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    plugin = StoragePlugin.MCAP if path.suffix.lower() == ".mcap" else StoragePlugin.SQLITE3
    names = list(log.joint_names)
    empty = np.zeros(0)
    stamps = np.round(log.t * 1e9).astype(np.int64)
    # rosbags writes a bag directory; the storage file in it is moved to `path`.
    with tempfile.TemporaryDirectory(dir=path.parent) as scratch:
        directory = Path(scratch) / path.stem
        with Writer(directory, version=BAG_VERSION, storage_plugin=plugin) as writer:
            topics = [(writer.add_connection(JOINT_STATES, JOINT_STATE, typestore=store),
                       names, log.position, log.velocity, log.effort)]
            if log.desired_position is not None:
                topics.append((writer.add_connection(DESIRED, JOINT_STATE, typestore=store),
                               names, log.desired_position, log.desired_velocity,
                               log.command_effort))
            if log.estimates is not None:
                topics.append((writer.add_connection(ESTIMATES, JOINT_STATE, typestore=store),
                               list(log.estimate_names), log.estimates, None, None))
            topics = [(c, labels, *(None if x is None else np.ascontiguousarray(x, dtype=np.float64)
                                    for x in arrays)) for c, labels, *arrays in topics]
            for k, stamp in enumerate(stamps):
                header = Header(stamp=Time(sec=int(stamp // 1_000_000_000),
                                           nanosec=int(stamp % 1_000_000_000)), frame_id="")
                for connection, labels, position, velocity, effort in topics:
                    message = JointState(
                        header=header, name=labels, position=position[k],
                        velocity=empty if velocity is None else velocity[k],
                        effort=empty if effort is None else effort[k])
                    writer.write(connection, int(stamp), store.serialize_cdr(message, JOINT_STATE))
        storage = next(directory.glob(f"*{path.suffix}"))
        shutil.move(storage, path)


def read(path: Path, joints: tuple[str, ...], ignore: tuple[str, ...],
         desired: bool = True) -> JointLog:
    from rosbags.rosbag2 import Reader

    where = f"log {path}"
    store = typestore()
    try:
        with Reader(path) as reader:
            by_topic = {c.topic: c for c in reader.connections}
            if JOINT_STATES not in by_topic:
                raise LogError(f"{where}: no {JOINT_STATES} topic (it has "
                               f"{', '.join(sorted(by_topic)) or 'none'})")
            for topic in (JOINT_STATES, DESIRED):
                if topic in by_topic and by_topic[topic].msgtype != JOINT_STATE:
                    raise LogError(f"{where}: {topic} carries {by_topic[topic].msgtype}, "
                                   f"not {JOINT_STATE}")
            topics = (JOINT_STATES, DESIRED) if desired else (JOINT_STATES,)
            wanted = [by_topic[t] for t in topics if t in by_topic]
            raw = {JOINT_STATES: [], DESIRED: []}
            for connection, timestamp, data in reader.messages(connections=wanted):
                raw[connection.topic].append((timestamp, bytes(data)))
            messages = {topic: _decoded(store, items) for topic, items in raw.items()}
    except LogError:
        raise
    except Exception as error:  # rosbags, sqlite3, mcap, CDR: a corrupt or truncated file
        text = " ".join(str(error).split()) or type(error).__name__
        raise LogError(f"{where}: not a readable ROS 2 bag ({text})") from None
    states = messages[JOINT_STATES]
    if not states:
        raise LogError(f"{where}: {JOINT_STATES} has no messages")
    t, position, velocity, effort = _arrays(states, joints, ignore, f"{where}, {JOINT_STATES}",
                                            require_effort=True)
    desired = {}
    if messages[DESIRED]:
        t_d, q_d, v_d, tau_d = _arrays(messages[DESIRED], joints, ignore,
                                       f"{where}, {DESIRED}", require_effort=False)
        if t_d.shape == t.shape and np.array_equal(t_d, t):
            desired = {"desired_position": q_d, "desired_velocity": v_d,
                       "command_effort": tau_d}
    return JointLog(joint_names=joints, t=t, position=position, velocity=velocity,
                    effort=effort, source=str(path), **desired)


class _Decoded:
    """JointState fields of many messages decoded at once (see _decoded)."""

    def __init__(self, stamps, received, name, position, velocity, effort):
        self.stamps, self.received, self.name = stamps, received, name
        self.position, self.velocity, self.effort = position, velocity, effort


def _decoded(store, items):
    """The messages deserialized by rosbags, or, when every message has the layout of the
    first (the same length, names and frame, only the stamp and the numbers differ, as a
    driver's stream does), the first one by rosbags and the rest as array views at the
    offsets where the first one's numbers are: the same values, without a Python object
    per message. The layout check compares every byte outside those fields."""
    if len(items) < 2:
        return [(t, store.deserialize_cdr(d, JOINT_STATE)) for t, d in items]
    # The template is a message from the middle (the first often holds zeros, whose bytes
    # are not unique); its fields' offsets hold for all when the layout check passes.
    template = items[len(items) // 2][1]
    first = store.deserialize_cdr(template, JOINT_STATE)
    data0 = template
    size = len(data0)
    fields = []
    for values in (first.position, first.velocity, first.effort):
        blob = np.ascontiguousarray(values, dtype="<f8").tobytes()
        offset = data0.find(blob) if blob else -1
        if blob and (offset < 0 or data0.find(blob, offset + 1) >= 0):
            return [(t, store.deserialize_cdr(d, JOINT_STATE)) for t, d in items]
        fields.append((offset, len(values)))
    if data0[:2] not in (b"\x00\x01", b"\x00\x03") or \
            any(len(d) != size for _, d in items):  # little-endian CDR, one layout
        return [(t, store.deserialize_cdr(d, JOINT_STATE)) for t, d in items]
    table = np.frombuffer(b"".join(d for _, d in items), dtype=np.uint8).reshape(len(items), size)
    fixed = np.ones(size, dtype=bool)
    fixed[4:12] = False  # header.stamp: sec (int32), nanosec (uint32) after the 4-byte header
    for offset, count in fields:
        if offset >= 0:
            fixed[offset:offset + 8 * count] = False
    reference = np.frombuffer(data0, dtype=np.uint8)[fixed]
    if not np.array_equal(table[:, fixed], np.broadcast_to(reference, (len(items), fixed.sum()))):
        return [(t, store.deserialize_cdr(d, JOINT_STATE)) for t, d in items]
    sec = table[:, 4:8].copy().view("<i4")[:, 0].astype(float)
    nanosec = table[:, 8:12].copy().view("<u4")[:, 0].astype(float)
    arrays = [table[:, o:o + 8 * c].copy().view("<f8") if o >= 0 else np.zeros((len(items), 0))
              for o, c in fields]
    received = np.array([t for t, _ in items], dtype=float)
    return _Decoded(sec + 1e-9 * nanosec, 1e-9 * received, tuple(first.name), *arrays)


def _arrays(messages, joints, ignore, where, require_effort):
    if isinstance(messages, _Decoded):
        return _arrays_decoded(messages, joints, ignore, where, require_effort)
    return _arrays_each(messages, joints, ignore, where, require_effort)


def _arrays_decoded(m, joints, ignore, where, require_effort):
    order = match_names(m.name, joints, ignore, f"{where}, message 0")
    size = len(m.name)
    if m.position.shape[1] != size:
        raise LogError(f"{where}: {m.position.shape[1]} positions for {size} names")
    if m.velocity.shape[1] != size:
        raise LogError(f"{where}: no velocity field in every message")
    effort = m.effort[:, order] if m.effort.shape[1] == size else None
    if require_effort and effort is None:
        raise LogError(f"{where}, message 0: no effort field (the applied torque; it has "
                       f"{m.effort.shape[1]} values for {size} joints)")
    t = m.stamps if np.any(m.stamps != 0) else m.received
    return t, m.position[:, order], m.velocity[:, order], effort


def _arrays_each(messages, joints, ignore, where, require_effort):
    """(t, position, velocity, effort) of JointState messages; joints matched by name in
    each message (a message may order them its own way). The time is header.stamp, or the
    bag's time when every stamp is zero."""
    count, n = len(messages), len(joints)
    position = np.empty((count, n))
    velocity = np.empty((count, n))
    effort = np.empty((count, n)) if require_effort else None
    stamps = np.empty(count)
    received = np.empty(count)
    have_velocity = have_effort = True
    order_cache: dict[tuple, list[int]] = {}
    for k, (timestamp, message) in enumerate(messages):
        key = tuple(message.name)
        order = order_cache.get(key)
        if order is None:
            order = order_cache[key] = match_names(key, joints, ignore,
                                                   f"{where}, message {k}")
        size = len(key)
        if len(message.position) != size:
            raise LogError(f"{where}, message {k}: {len(message.position)} positions for "
                           f"{size} names")
        position[k] = np.asarray(message.position)[order]
        if len(message.velocity) == size and have_velocity:
            velocity[k] = np.asarray(message.velocity)[order]
        else:
            have_velocity = False
        if require_effort:
            if len(message.effort) != size:
                raise LogError(f"{where}, message {k}: no effort field (the applied torque; "
                               f"it has {len(message.effort)} values for {size} joints)")
            effort[k] = np.asarray(message.effort)[order]
        elif len(message.effort) == size and have_effort:
            effort = np.empty((count, n)) if effort is None else effort
            effort[k] = np.asarray(message.effort)[order]
        else:
            have_effort = False
        stamps[k] = message.header.stamp.sec + 1e-9 * message.header.stamp.nanosec
        received[k] = 1e-9 * timestamp
    if not have_velocity:
        raise LogError(f"{where}: no velocity field in every message")
    t = stamps if np.any(stamps != 0) else received
    if not have_effort and not require_effort:
        effort = None
    return t, position, velocity, effort
