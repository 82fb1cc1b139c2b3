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
import struct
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
            raw = _mcap_chunk_messages(reader, wanted)
            if raw is None:
                items = {JOINT_STATES: [], DESIRED: []}
                for connection, timestamp, data in reader.messages(connections=wanted):
                    items[connection.topic].append((timestamp, bytes(data)))
                raw = {topic: (np.array([t for t, _ in x], dtype=np.int64), [d for _, d in x])
                       for topic, x in items.items()}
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


# An MCAP record: opcode (uint8) and content length (uint64); a Message record's content
# starts with channel id (uint16), sequence (uint32), log time and publish time (uint64).
_RECORD_HEAD = 9
_MESSAGE_HEAD = 22
_MESSAGE = 0x05
_PATTERN_SAMPLE = 64  # records walked one by one to find a chunk's repeating layout


def _mcap_chunk_messages(reader, connections):
    """{topic: [(log time ns, data)]} of the connections' messages, read from an indexed
    MCAP file's chunks at once, or None where this fast path does not apply (a bag
    directory, an unchunked file, per-message compression: rosbags' own iteration then).

    rosbags' McapReader parses each record through a BytesIO and merges the chunks
    message by message (20 of the 25 s of reading a 221 s, 1 kHz SCARA log under the
    profiler). Here each chunk is decompressed by rosbags' own `decompress` (its CRC
    check included) and its records are located at once: a driver's stream repeats one
    layout of record sizes, so the offsets follow from the first records, and every
    predicted record's opcode and length is checked (vectorised) before it is used; a
    chunk that does not pass is walked record by record. The messages come out ordered
    by log time, as rosbags yields them."""
    from rosbags.rosbag2.storage_mcap import McapReader, decompress

    storage = getattr(reader, "storage", None)
    if not isinstance(storage, McapReader) or not storage.chunks or \
            getattr(reader, "compression_mode", None) == "message":
        return None
    topic_of = {c.id: c.topic for c in connections}
    out = {JOINT_STATES: [], DESIRED: []}
    bio = storage.bio
    for chunk in storage.chunks:
        if not any(chunk.channel_count.get(i, 0) for i in topic_of):
            continue
        # the chunk record: start and end time, size (uint64), crc (uint32), compression
        # (string), compressed size (uint64), then the records (as rosbags' msgsrc)
        bio.seek(chunk.chunk_start_offset + _RECORD_HEAD + 24)
        (crc,) = struct.unpack("<I", bio.read(4))
        bio.seek(chunk.chunk_start_offset + _RECORD_HEAD + 40 + len(chunk.compression))
        compressed = bio.read(chunk.compressed_size)
        if len(compressed) != chunk.compressed_size:
            raise ValueError("a chunk is truncated")
        data = decompress(compressed, chunk.compression, chunk.uncompressed_size, crc)
        offsets, lengths = _record_offsets(data)
        table = np.frombuffer(data, dtype=np.uint8)
        messages = offsets[table[offsets] == _MESSAGE]
        if not messages.size:
            continue
        lengths = lengths[table[offsets] == _MESSAGE]
        head = messages[:, None] + _RECORD_HEAD + np.arange(_MESSAGE_HEAD)
        heads = table[head]
        channel = heads[:, 0:2].copy().view("<u2")[:, 0]
        log_time = heads[:, 6:14].copy().view("<u8")[:, 0]
        start = messages + _RECORD_HEAD + _MESSAGE_HEAD
        sizes = lengths - _MESSAGE_HEAD
        for channel_id, topic in topic_of.items():
            mine = np.flatnonzero(channel == channel_id)
            if not mine.size:
                continue
            if np.all(sizes[mine] == sizes[mine[0]]):  # one layout: a (messages, bytes) table
                rows = table[start[mine, None] + np.arange(int(sizes[mine[0]]))]
            else:
                rows = [data[start[k]:start[k] + sizes[k]] for k in mine]
            out[topic].append((log_time[mine].astype(np.int64), rows))
    return {topic: _joined(pieces) for topic, pieces in out.items()}


def _joined(pieces):
    """One (times, rows) of a topic's per-chunk pieces, ordered by time (stable, as
    rosbags' merge); rows a 2-D uint8 table when every message has one size, else a list
    of bytes."""
    if not pieces:
        return np.zeros(0, dtype=np.int64), []
    times = np.concatenate([t for t, _ in pieces])
    if all(isinstance(r, np.ndarray) for _, r in pieces) and \
            len({r.shape[1] for _, r in pieces}) == 1:
        rows = np.vstack([r for _, r in pieces])
    else:
        rows = [bytes(x) for _, r in pieces for x in r]
    if np.any(np.diff(times) < 0):
        order = np.argsort(times, kind="stable")
        times = times[order]
        rows = rows[order] if isinstance(rows, np.ndarray) else [rows[k] for k in order]
    return times, rows


def _record_offsets(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """The offset and content length of every record in a decompressed MCAP chunk."""
    table = np.frombuffer(data, dtype=np.uint8)
    end = len(data)

    def walk(position, limit=None):
        offsets, lengths = [], []
        while position < end and (limit is None or len(offsets) < limit):
            if position + _RECORD_HEAD > end:
                raise ValueError("a chunk's record is truncated")
            (length,) = struct.unpack_from("<Q", data, position + 1)
            if position + _RECORD_HEAD + length > end:
                raise ValueError("a chunk's record is truncated")
            offsets.append(position)
            lengths.append(length)
            position += _RECORD_HEAD + length
        return offsets, lengths, position

    offsets, lengths, position = walk(0, _PATTERN_SAMPLE)
    sizes = [_RECORD_HEAD + n for n in lengths]
    period = next((p for p in range(1, len(sizes) // 2 + 1)
                   if all(sizes[i] == sizes[i % p] for i in range(len(sizes)))), None)
    if position < end and period is not None:
        cycle = sum(sizes[:period])
        within = np.cumsum([0] + sizes[:period - 1])
        cycles = (end - offsets[0]) // cycle
        predicted = (offsets[0] + cycle * np.arange(cycles)[:, None] + within).ravel()
        expected_length = np.tile(np.array(lengths[:period], dtype=np.uint64), cycles)
        expected_op = np.tile(table[np.array(offsets[:period])], cycles)
        ok = predicted.size > 0 and bool(np.all(table[predicted] == expected_op))
        if ok:
            fields = table[predicted[:, None] + 1 + np.arange(8)].copy().view("<u8")[:, 0]
            ok = bool(np.all(fields == expected_length))
        if ok:
            tail, tail_lengths, _ = walk(int(predicted[-1] + _RECORD_HEAD + expected_length[-1]))
            return (np.concatenate([predicted, np.array(tail, dtype=np.int64)]),
                    np.concatenate([expected_length.astype(np.int64),
                                    np.array(tail_lengths, dtype=np.int64)]))
    rest, rest_lengths, _ = walk(position)
    return (np.array(offsets + rest, dtype=np.int64),
            np.array(lengths + rest_lengths, dtype=np.int64))


class _Decoded:
    """JointState fields of many messages decoded at once (see _decoded)."""

    def __init__(self, stamps, received, name, position, velocity, effort):
        self.stamps, self.received, self.name = stamps, received, name
        self.position, self.velocity, self.effort = position, velocity, effort


def _decoded(store, items):
    """The messages of (receive times ns, rows: a uint8 table or a list of bytes)
    deserialized by rosbags, or, when every message has the layout of one from the middle
    (the same length, names and frame, only the stamp and the numbers differ, as a
    driver's stream does), that one by rosbags and the rest as array views at the offsets
    where its numbers are: the same values, without a Python object per message. The
    layout check compares every byte outside those fields."""
    times, rows = items
    count = len(times)

    def each():
        return [(int(t), store.deserialize_cdr(bytes(d), JOINT_STATE))
                for t, d in zip(times, rows)]

    if count < 2:
        return each()
    # The template is a message from the middle (the first often holds zeros, whose bytes
    # are not unique); its fields' offsets hold for all when the layout check passes.
    data0 = bytes(rows[count // 2])
    first = store.deserialize_cdr(data0, JOINT_STATE)
    size = len(data0)
    fields = []
    for values in (first.position, first.velocity, first.effort):
        blob = np.ascontiguousarray(values, dtype="<f8").tobytes()
        offset = data0.find(blob) if blob else -1
        if blob and (offset < 0 or data0.find(blob, offset + 1) >= 0):
            return each()
        fields.append((offset, len(values)))
    if data0[:2] not in (b"\x00\x01", b"\x00\x03"):  # little-endian CDR
        return each()
    if isinstance(rows, np.ndarray):
        if rows.shape[1] != size:
            return each()
        table = rows
    else:
        if any(len(d) != size for d in rows):  # one layout
            return each()
        table = np.frombuffer(b"".join(rows), dtype=np.uint8).reshape(count, size)
    fixed = np.ones(size, dtype=bool)
    fixed[4:12] = False  # header.stamp: sec (int32), nanosec (uint32) after the 4-byte header
    for offset, n in fields:
        if offset >= 0:
            fixed[offset:offset + 8 * n] = False
    reference = np.frombuffer(data0, dtype=np.uint8)[fixed]
    if not np.array_equal(table[:, fixed], np.broadcast_to(reference, (count, fixed.sum()))):
        return each()
    sec = table[:, 4:8].copy().view("<i4")[:, 0].astype(float)
    nanosec = table[:, 8:12].copy().view("<u4")[:, 0].astype(float)
    arrays = [table[:, o:o + 8 * n].copy().view("<f8") if o >= 0 else np.zeros((count, 0))
              for o, n in fields]
    received = 1e-9 * np.asarray(times, dtype=float)
    return _Decoded(sec + 1e-9 * nanosec, received, tuple(first.name), *arrays)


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
