"""Joint logs: CSV and ROS 2 bags read back what was written, the readers read files that
an independent writer made (rosbags' own Writer and typestore, a hand-written CSV) with
joints matched by name in any order, and every bad log gets a one-line LogError."""

import numpy as np
import pytest

from apfc.errors import LogError
from apfc.logs import JointLog, read_log, write_log

JOINTS = ("joint1", "joint2", "joint3")


def _log(samples=50, desired=True):
    rng = np.random.default_rng(7)
    t = 0.001 * np.arange(samples)
    arrays = [rng.normal(size=(samples, 3)) for _ in range(6)]
    return JointLog(JOINTS, t, *arrays[:3], *(arrays[3:] if desired else (None,) * 3),
                    estimate_names=("m", "I"), estimates=rng.normal(size=(samples, 2)))


@pytest.mark.parametrize("suffix", [".csv", ".mcap", ".db3"])
def test_written_log_reads_back_exactly(tmp_path, suffix):
    log = _log()
    path = write_log(tmp_path / f"run{suffix}", log)
    back = read_log(path, JOINTS)
    # Bags store integer nanoseconds: the time comes back to 1 ns.
    np.testing.assert_allclose(back.t, log.t, atol=1e-9 if suffix != ".csv" else 0)
    for field in ("position", "velocity", "effort", "desired_position", "desired_velocity",
                  "command_effort"):
        np.testing.assert_array_equal(getattr(back, field), getattr(log, field), err_msg=field)


def _independent_bag(path, storage, messages, topic="/joint_states"):
    """A bag written straight with rosbags' Writer and its Humble typestore."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    JointState = store.types["sensor_msgs/msg/JointState"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    plugin = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}[storage]
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        connection = writer.add_connection(topic, "sensor_msgs/msg/JointState", typestore=store)
        for stamp, names, position, velocity, effort in messages:
            message = JointState(
                header=Header(stamp=Time(sec=int(stamp), nanosec=int(round((stamp % 1) * 1e9))),
                              frame_id="base"),
                name=list(names), position=np.array(position, dtype=float),
                velocity=np.array(velocity, dtype=float), effort=np.array(effort, dtype=float))
            writer.write(connection, int(round(stamp * 1e9)),
                         store.serialize_cdr(message, "sensor_msgs/msg/JointState"))


def _shuffled_messages(count=40, effort=True, extra=None):
    """Messages whose joint order changes from one to the next; returns them and the
    arrays in JOINTS order."""
    rng = np.random.default_rng(3)
    t = 100.0 + 0.002 * np.arange(count)  # a driver's clock: any origin
    q, v, tau = (rng.normal(size=(count, 3)) for _ in range(3))
    messages = []
    for k in range(count):
        order = rng.permutation(3)
        names = [JOINTS[i] for i in order] + ([extra] if extra else [])
        pad = [0.0] if extra else []
        messages.append((t[k], names, list(q[k, order]) + pad, list(v[k, order]) + pad,
                         list(tau[k, order]) + pad if effort else []))
    return messages, t, q, v, tau


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_reader_reads_an_independently_written_bag_by_name(tmp_path, storage):
    messages, t, q, v, tau = _shuffled_messages()
    bag = tmp_path / "bag"
    _independent_bag(bag, storage, messages)
    storage_file = next(p for p in bag.iterdir() if p.suffix in (".mcap", ".db3"))
    for path in (bag, storage_file):  # the rosbag2 directory, and the storage file alone
        log = read_log(path, JOINTS)
        np.testing.assert_allclose(log.t, t, atol=1e-9)
        np.testing.assert_array_equal(log.position, q)
        np.testing.assert_array_equal(log.velocity, v)
        np.testing.assert_array_equal(log.effort, tau)


def test_reader_drops_locked_joints_and_refuses_unknown_ones(tmp_path):
    messages, *_ = _shuffled_messages(extra="finger")
    bag = tmp_path / "bag"
    _independent_bag(bag, "mcap", messages)
    assert read_log(bag, JOINTS, ignore=("finger",)).position.shape == (40, 3)
    with pytest.raises(LogError, match="unknown joint.*finger"):
        read_log(bag, JOINTS)


HAND_WRITTEN = (
    "joint2/effort, time, joint3/velocity,joint1/position,joint2/position,joint3/position,"
    "joint1/velocity,joint2/velocity,joint1/effort,joint3/effort\n") + """\
0.5,10.0,0.3,1.0,2.0,3.0,0.1,0.2,0.4,0.6
0.25,10.01,-0.3,1.5,2.5,3.5,-0.1,-0.2,-0.4,-0.6
"""


def test_reader_reads_a_hand_written_csv_in_any_column_order(tmp_path):
    path = tmp_path / "driver.csv"
    path.write_text(HAND_WRITTEN)
    log = read_log(path, JOINTS)
    np.testing.assert_array_equal(log.t, [10.0, 10.01])
    np.testing.assert_array_equal(log.position, [[1.0, 2.0, 3.0], [1.5, 2.5, 3.5]])
    np.testing.assert_array_equal(log.velocity, [[0.1, 0.2, 0.3], [-0.1, -0.2, -0.3]])
    np.testing.assert_array_equal(log.effort, [[0.4, 0.5, 0.6], [-0.4, 0.25, -0.6]])
    assert log.desired_position is None


def _one_line(error):
    text = str(error.value)
    assert "\n" not in text and "Traceback" not in text
    return text


@pytest.mark.parametrize("edit, expected", [
    (lambda s: s.replace("joint3/effort", "joint4/effort"), "joint3"),  # missing joint3
    (lambda s: s.replace("0.4,0.6\n0.25", "nan,0.6\n0.25"), "not a number|not finite"),
    (lambda s: s.replace("10.01", "10.0"), "time repeats"),
    (lambda s: s.replace("10.01", "9.0"), "time goes back"),
    (lambda s: s.replace("joint2/effort", "joint2/torque"), "unknown column"),
    (lambda s: "\n".join(",".join(c for c, h in zip(line.split(","), s.splitlines()[0].split(","))
                                  if "effort" not in h) for line in s.splitlines()) + "\n",
     "no effort"),
    (lambda s: s[:40], "not a readable CSV|no effort|no .time.|missing|unknown column|at least 2"),
])
def test_bad_csv_logs_get_one_line_errors(tmp_path, edit, expected):
    path = tmp_path / "bad.csv"
    path.write_text(edit(HAND_WRITTEN))
    with pytest.raises(LogError) as error:
        read_log(path, JOINTS)
    assert pytest.importorskip("re").search(expected, _one_line(error))


def test_bag_without_joint_states_or_effort_or_with_nan(tmp_path):
    messages, *_ = _shuffled_messages()
    _independent_bag(tmp_path / "other", "mcap", messages, topic="/robot/state")
    with pytest.raises(LogError, match="no /joint_states topic.*robot/state") as error:
        read_log(tmp_path / "other", JOINTS)
    _one_line(error)
    messages, *_ = _shuffled_messages(effort=False)
    _independent_bag(tmp_path / "no_effort", "mcap", messages)
    with pytest.raises(LogError, match="no effort field") as error:
        read_log(tmp_path / "no_effort", JOINTS)
    _one_line(error)
    messages, *_ = _shuffled_messages()
    messages[5][2][1] = float("nan")
    _independent_bag(tmp_path / "nan", "sqlite3", messages)
    with pytest.raises(LogError, match="position of joint.*not finite.*sample 5") as error:
        read_log(tmp_path / "nan", JOINTS)
    _one_line(error)
    messages, *_ = _shuffled_messages()
    messages[7] = (messages[6][0],) + messages[7][1:]
    _independent_bag(tmp_path / "repeat", "mcap", messages)
    with pytest.raises(LogError, match="time repeats at sample 7"):
        read_log(tmp_path / "repeat", JOINTS)


@pytest.mark.parametrize("suffix", [".mcap", ".db3"])
def test_corrupt_and_truncated_bags(tmp_path, suffix):
    good = write_log(tmp_path / f"good{suffix}", _log(samples=400))
    data = good.read_bytes()
    for name, content in (("truncated", data[: len(data) // 2]),
                          ("garbage", bytes(range(256)) * 20)):
        path = tmp_path / f"{name}{suffix}"
        path.write_bytes(content)
        with pytest.raises(LogError, match="not a readable ROS 2 bag|no /joint_states|no "
                                           "messages") as error:
            read_log(path, JOINTS)
        _one_line(error)


def test_missing_file_and_unknown_format(tmp_path):
    with pytest.raises(LogError, match="does not exist"):
        read_log(tmp_path / "none.mcap", JOINTS)
    (tmp_path / "x.txt").write_text("t\n")
    with pytest.raises(LogError, match="unknown format"):
        read_log(tmp_path / "x.txt", JOINTS)


def test_reference_kind_log_replays_a_recorded_motion(tmp_path):
    """[reference] kind = "log": the desired state of a log is the reference it was made
    from; the measured positions, smoothed, come back within the tracking error."""
    import tomllib

    from apfc import Scenario, simulate
    from apfc.logs import from_result
    from apfc.scenario.shipped import PAPER_SCARA

    scenario = Scenario.from_toml(PAPER_SCARA)
    result = simulate(scenario, "pid")
    log = write_log(tmp_path / "run.csv", from_result(result, scenario.reference_samples()))
    document = tomllib.loads(PAPER_SCARA.read_text())
    document["reference"] = {"kind": "log", "path": str(log), "source": "desired"}
    replay = Scenario.from_dict(document, source=tmp_path / "replay.toml").reference_samples()
    original = scenario.reference_samples()
    np.testing.assert_allclose(replay.q, original.q, atol=1e-12)
    np.testing.assert_allclose(replay.v, original.v, atol=1e-12)
    document["reference"] = {"kind": "log", "path": str(log), "source": "measured"}
    measured = Scenario.from_dict(document, source=tmp_path / "replay.toml").reference_samples()
    # inside: the zero-phase filter is exact to the tracking noise; its ends are padded
    assert np.abs(measured.q - result.q)[100:-100].max() < 1e-3
    document["timing"]["duration"] = 5.0
    with pytest.raises(ValueError, match="shorter than timing.duration"):
        Scenario.from_dict(document, source=tmp_path / "replay.toml")


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.integers(min_value=0, max_value=len(HAND_WRITTEN)),
       junk=st.text(alphabet=",.-+eE0123456789nai \n/xyz", max_size=30))
def test_fuzzed_csv_logs_read_or_fail_with_one_line(tmp_path, cut, junk):
    """Any mangled CSV is read, or refused with a LogError; nothing else escapes."""
    path = tmp_path / "fuzz.csv"
    path.write_text(HAND_WRITTEN[:cut] + junk + HAND_WRITTEN[cut:])
    try:
        read_log(path, JOINTS)
    except LogError as error:
        assert "\n" not in str(error)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(position=st.integers(min_value=0, max_value=10**6), value=st.integers(0, 255),
       suffix=st.sampled_from([".mcap", ".db3"]))
def test_fuzzed_bags_read_or_fail_with_one_line(tmp_path_factory, position, value, suffix):
    """A bag with one byte changed is read, or refused with a LogError."""
    directory = tmp_path_factory.mktemp("bag")
    good = write_log(directory / f"good{suffix}", _log(samples=30))
    data = bytearray(good.read_bytes())
    data[position % len(data)] = value
    path = directory / f"bad{suffix}"
    path.write_bytes(bytes(data))
    try:
        read_log(path, JOINTS)
    except LogError as error:
        assert "\n" not in str(error)


@pytest.mark.parametrize("suffix", [".mcap", ".csv"])
def test_simulate_writes_the_log_an_arm_driver_would(tmp_path, suffix, capsys):
    """apfc simulate --log: measured position and velocity, applied torque, the desired
    state and the estimates, by joint name, equal to the run's own logs."""
    from apfc import Scenario, simulate
    from apfc.cli import main
    from apfc.scenario.shipped import PAPER_SCARA

    path = tmp_path / f"run{suffix}"
    assert main(["simulate", str(PAPER_SCARA), "--controller", "adaptive", "--log", str(path),
                 "--out", str(tmp_path / "sim")]) == 0
    scenario = Scenario.from_toml(PAPER_SCARA)
    result = simulate(scenario, "adaptive")
    log = read_log(path, result.joint_names)
    np.testing.assert_allclose(log.t, result.t, atol=1e-9)
    np.testing.assert_array_equal(log.position, result.q_measured)
    np.testing.assert_array_equal(log.velocity, result.v_measured)
    np.testing.assert_array_equal(log.effort, result.tau_applied)
    np.testing.assert_array_equal(log.desired_position, result.q_d)
    np.testing.assert_array_equal(log.command_effort, result.tau)
    if suffix == ".csv":
        assert log.estimate_names[:2] == ("m", "I")
        np.testing.assert_array_equal(log.estimates, result.estimates)


def test_simulate_refuses_a_bad_log_name_before_running(tmp_path, capsys):
    from apfc.cli import main
    from apfc.scenario.shipped import PAPER_SCARA

    assert main(["simulate", str(PAPER_SCARA), "--log", str(tmp_path / "run.txt"),
                 "--out", str(tmp_path / "sim")]) == 2
    assert "unknown format" in capsys.readouterr().err
    assert not (tmp_path / "sim" / "paper_scara_adaptive_pinocchio.npz").exists()


def _mixed_bag(path, compressed, count=9000):
    """An MCAP bag written by rosbags' own Writer: /joint_states at one layout with a
    stretch of longer names in the middle, a second topic of another size interleaved,
    some receive times out of order, over several 1 MB chunks (zstd when compressed)."""
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    JointState = store.types["sensor_msgs/msg/JointState"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    rng = np.random.default_rng(5)
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if compressed:
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        states = writer.add_connection("/joint_states", "sensor_msgs/msg/JointState",
                                       typestore=store)
        other = writer.add_connection("/joint_states_desired", "sensor_msgs/msg/JointState",
                                      typestore=store)
        for k in range(count):
            stamp = 10**9 + 10**6 * k + (3 * 10**5 if k % 97 == 5 else 0)  # a few late
            names = list(JOINTS) if not 4000 <= k < 4100 else [n + "_long" for n in JOINTS]
            for connection, size in ((states, 3), (other, 2 + k % 3 // 2)):
                message = JointState(
                    header=Header(stamp=Time(sec=stamp // 10**9, nanosec=stamp % 10**9),
                                  frame_id=""), name=names[:size],
                    position=rng.normal(size=size), velocity=rng.normal(size=size),
                    effort=rng.normal(size=size))
                writer.write(connection, stamp,
                             store.serialize_cdr(message, "sensor_msgs/msg/JointState"))
    return next(path.glob("*.mcap"))


@pytest.mark.parametrize("compressed", [False, True])
def test_mcap_chunk_fast_path_equals_rosbags_iteration(tmp_path, compressed):
    """apfc.logs.bag's chunk reader yields, per topic, exactly the (time, bytes) that
    rosbags' own Reader.messages yields, in the same order."""
    from rosbags.rosbag2 import Reader

    from apfc.logs.bag import _mcap_chunk_messages

    path = _mixed_bag(tmp_path / "bag", compressed)
    with Reader(path) as reader:
        assert len(reader.storage.chunks) >= 3
        connections = list(reader.connections)
        fast = _mcap_chunk_messages(reader, connections)
        expected = {c.topic: [] for c in connections}
        for connection, timestamp, data in reader.messages(connections=connections):
            expected[connection.topic].append((timestamp, bytes(data)))
    for topic, items in expected.items():
        times, rows = fast[topic]
        assert list(times) == [t for t, _ in items], topic
        assert [bytes(r) for r in rows] == [d for _, d in items], topic
