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


def read(path: Path, joints: tuple[str, ...], ignore: tuple[str, ...]) -> JointLog:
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
            wanted = [by_topic[t] for t in (JOINT_STATES, DESIRED) if t in by_topic]
            messages = {JOINT_STATES: [], DESIRED: []}
            for connection, timestamp, data in reader.messages(connections=wanted):
                message = store.deserialize_cdr(data, JOINT_STATE)
                messages[connection.topic].append((timestamp, message))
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


def _arrays(messages, joints, ignore, where, require_effort):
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
