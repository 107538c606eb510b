"""The ``recorder`` executable writes complete, valid rosbag2 (MCAP) bags.

Known counts of several standard message types are published by a plain test node while
the installed ``recorder`` runs as a subprocess; after SIGINT the bag is read back with
rosbags and, independently, walked record by record as MCAP, and the payloads are decoded
with rclpy's own deserializer.
"""
from __future__ import annotations

import pytest

rclpy = pytest.importorskip("rclpy")
pytestmark = pytest.mark.ros

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.event_handler import PublisherEventCallbacks  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from ruamel.yaml import YAML  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Bool, Float64MultiArray  # noqa: E402

from mdslip_ros import bag  # noqa: E402
from mdslip_ros.recorder_node import request_qos  # noqa: E402

from .domains import private_domain  # noqa: E402
from .mcap_walk import walk_mcap  # noqa: E402
from .ros_procs import Proc, executable, processes, ros_context, spin_until  # noqa: E402

RELIABLE = QoSProfile(depth=1000)  # deep enough that the publisher itself never drops
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
BEST_EFFORT = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)


def joint_state(i):
    m = JointState(name=["leg", "hip"], position=[1.0 + 1e-3 * i, -0.3 + 1e-4 * i],
                   velocity=[0.5 * i, -0.25 * i], effort=[100.0 + i, 1e-6 * i])
    m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = i, 7 * i, "base_link"
    return m


def odometry(i):
    m = Odometry(child_frame_id="base_link")
    m.header.frame_id = "odom"
    m.pose.pose.position.x, m.pose.pose.position.z = 0.01 * i, 1.2 - 1e-3 * i
    m.twist.twist.linear.x = 2.0 + i
    m.pose.covariance[35] = float(i)
    return m


def diagnostics(i):
    status = DiagnosticStatus(level=DiagnosticStatus.WARN, name="simulator", message=f"m{i}",
                              values=[KeyValue(key="tick", value=str(i))])
    return DiagnosticArray(status=[status])


# topic -> (type, QoS, message factory, count, published before the recorder starts?)
EARLY = {"/hopper/terrain_like": (Float64MultiArray, LATCHED,
                                  lambda i: Float64MultiArray(data=[0.0, 0.5, -0.25]), 1)}
LIVE = {
    "/hopper/joint_states": (JointState, RELIABLE, joint_state, 400),
    "/hopper/odom": (Odometry, RELIABLE, odometry, 250),
    "/hopper/contact": (Bool, RELIABLE, lambda i: Bool(data=i % 3 == 0), 137),
    "/test/diagnostics": (DiagnosticArray, RELIABLE, diagnostics, 20),  # not the recorder's own
}
LATE = {"/late/commands": (Float64MultiArray, RELIABLE,
                           lambda i: Float64MultiArray(data=[float(i), -float(i), 1e-9 * i]), 60)}
SPARSE_TOPIC, LATE_TOPIC = "/hopper/markers_like", "/late/commands"
SPARSE = {SPARSE_TOPIC: (Bool, BEST_EFFORT, lambda i: Bool(data=True), 5)}
ALL = {**EARLY, **LIVE, **LATE, **SPARSE}


def _publish_all(node, specs, matched):
    pubs = {}
    for topic, (typ, qos, _, _) in specs.items():
        cbs = PublisherEventCallbacks(
            matched=lambda s, t=topic: matched.__setitem__(t, s.current_count))
        pubs[topic] = node.create_publisher(typ, topic, qos, event_callbacks=cbs)
    return pubs


def _send(pubs, specs):
    """Interleave the topics' messages; return what was sent per topic."""
    sent = {t: [] for t in specs}
    for i in range(max(s[3] for s in specs.values())):
        for topic, (_, _, make, count) in specs.items():
            if i < count:
                msg = make(i)
                pubs[topic].publish(msg)
                sent[topic].append(msg)
    return sent


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """Record EARLY (latched, before start), LIVE, LATE (new topic) and SPARSE topics."""
    tmp = tmp_path_factory.mktemp("rec")
    out = tmp / "bag"
    topics = "[" + ", ".join(ALL) + "]"
    with private_domain(), ros_context() as (ctx, executor), processes() as procs:
        node = rclpy.create_node("bag_test_publisher", context=ctx)
        executor.add_node(node)
        matched = {}
        pubs = _publish_all(node, {**EARLY, **LIVE, **SPARSE}, matched)
        sent = _send({t: pubs[t] for t in EARLY}, EARLY)
        recorder = Proc([executable("recorder"), "--ros-args", "-p", f"output:={out}",
                         "-p", f"topics:={topics}", "-p", "discovery_period:=0.05"],
                        tmp / "recorder.log")
        procs.append(recorder)
        live = {**LIVE, **SPARSE}
        assert spin_until(executor, lambda: all(matched.get(t) for t in live), 60), \
            f"recorder never subscribed to all of {sorted(live)}:\n{recorder.output()}"
        sent.update(_send(pubs, live))
        pubs.update(_publish_all(node, LATE, matched))
        assert spin_until(executor, lambda: matched.get(LATE_TOPIC), 60), \
            f"recorder never subscribed to {LATE_TOPIC}:\n{recorder.output()}"
        sent.update(_send(pubs, LATE))
        # SIGINT right after the last publish: the recorder must drain before closing
        code = recorder.stop()
        infos = {t: node.get_publishers_info_by_topic(t)[0] for t in ALL}
        node.destroy_node()
    assert code == 0, recorder.output()
    return out, sent, infos, recorder.output()


def test_counts_equal_what_was_published(recording):
    out, sent, _, log = recording
    counts = bag.topic_counts(out)
    for topic in {**EARLY, **LIVE, **LATE}:
        assert counts[topic] == len(sent[topic]), (topic, log)
    # best effort may drop on overload, never invent
    assert 1 <= counts[SPARSE_TOPIC] <= len(sent[SPARSE_TOPIC])
    assert "closed" in log


def test_types_and_payloads_round_trip(recording):
    out, sent, _, _ = recording
    msgs = bag.read_bag(out)
    assert [m.stamp_ns for m in msgs] == sorted(m.stamp_ns for m in msgs)
    for topic in {**EARLY, **LIVE, **LATE}:
        typ = ALL[topic][0]
        got = [m for m in msgs if m.topic == topic]
        assert {m.msgtype for m in got} == {typ.__module__.split(".")[0] + "/msg/" + typ.__name__}
        # rclpy's deserializer decodes the stored bytes back to the exact sent messages
        assert [deserialize_message(m.raw, typ) for m in got] == sent[topic]
    joints = [m.msg for m in msgs if m.topic == "/hopper/joint_states"]
    assert [j.position[0] for j in joints] == [s.position[0] for s in sent["/hopper/joint_states"]]
    assert joints[-1].name == ["leg", "hip"] and joints[-1].header.stamp.nanosec == 7 * 399
    odom = [m.msg for m in msgs if m.topic == "/hopper/odom"]
    assert [o.pose.covariance[35] for o in odom] == [float(i) for i in range(250)]
    diag = [m.msg for m in msgs if m.topic == "/test/diagnostics"]
    assert [d.status[0].values[0].value for d in diag] == [str(i) for i in range(20)]


def test_metadata_is_rosbag2_v9(recording):
    out, sent, infos, _ = recording
    info = bag.read_metadata(out)
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert all((out / f).is_file() for f in info["relative_file_paths"])
    per_topic = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert set(per_topic) == set(ALL)
    assert info["message_count"] == sum(t["message_count"] for t in per_topic.values())
    assert info["files"][0]["message_count"] == info["message_count"]
    for topic, entry in per_topic.items():
        meta = entry["topic_metadata"]
        assert meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"] == str(infos[topic].topic_type_hash)
        (offer,) = meta["offered_qos_profiles"]  # one publisher per topic
        qos = ALL[topic][1]
        assert offer["reliability"] == qos.reliability.name.lower()
        assert offer["durability"] == qos.durability.name.lower()
        assert offer["liveliness"] == "automatic"
        assert set(offer["deadline"]) == {"sec", "nsec"}


def test_mcap_file_agrees_with_metadata(recording):
    out, _, _, _ = recording
    info = bag.read_metadata(out)
    channels, counts, metadata = walk_mcap(out / info["relative_file_paths"][0])
    assert counts == bag.topic_counts(out)
    yaml = YAML(typ="safe")
    per_topic = {t["topic_metadata"]["name"]: t["topic_metadata"]
                 for t in info["topics_with_message_count"]}
    for topic, schema, encoding, user in channels.values():
        assert encoding == "cdr" and schema == per_topic[topic]["type"]
        assert yaml.load(user["offered_qos_profiles"]) == per_topic[topic]["offered_qos_profiles"]
    stored = yaml.load(metadata["rosbag2"]["serialized_metadata"])
    assert stored["version"] == 9 and stored["message_count"] == info["message_count"]


def test_request_qos_adapts_to_offers():
    reliable, latched, best = QoSProfile(depth=1), LATCHED, BEST_EFFORT
    q = request_qos([reliable, latched], depth=7)
    assert (q.reliability, q.durability, q.depth) == (
        ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, 7)
    q = request_qos([latched, latched], depth=1)
    assert q.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert request_qos([reliable, best], 1).reliability == ReliabilityPolicy.BEST_EFFORT


def test_msg_files_give_the_same_definitions_as_the_store():
    """Types found from installed .msg files hash like the rosbags Jazzy store (RIHS01)."""
    from rosbags.typesys import Stores, get_typestore

    empty, store = get_typestore(Stores.EMPTY), bag.jazzy_typestore()
    for name in ("nav_msgs/msg/Odometry", "visualization_msgs/msg/MarkerArray",
                 "diagnostic_msgs/msg/DiagnosticArray"):
        bag.ensure_type(empty, name)
        assert empty.hash_rihs01(name) == store.hash_rihs01(name)
    with pytest.raises(ValueError, match="no_such_pkg/msg/Nope"):
        bag.ensure_type(empty, "no_such_pkg/msg/Nope")


@pytest.mark.parametrize("args, expect", [
    (["-p", "queue_depth:=0"], "Min: 1"),
    (["-p", "discovery_period:=100.0"], "Max: 10.0"),
    (["-p", "storage:=rosbag"], "storage must be one of ['mcap', 'sqlite3'], got 'rosbag'"),
    (["-p", "topics:=['bad topic']"], "topics: 'bad topic' is not a valid topic name"),
    (["-p", "topics:=['/a//b']"], "topics: '/a//b' is not a valid topic name"),
])
def test_bad_parameters_are_refused(tmp_path, args, expect):
    proc = Proc([executable("recorder"), "--ros-args", "-p", f"output:={tmp_path / 'b'}", *args],
                tmp_path / "log")
    try:
        code = proc.popen.wait(30)
    finally:
        proc.stop()
    assert code == 1 and expect in proc.output(), proc.output()
    assert not (tmp_path / "b").exists()


def test_existing_output_is_refused(tmp_path):
    (tmp_path / "b").mkdir()
    proc = Proc([executable("recorder"), "--ros-args", "-p", f"output:={tmp_path / 'b'}"],
                tmp_path / "log")
    try:
        code = proc.popen.wait(30)
    finally:
        proc.stop()
    assert code == 1 and "exists already" in proc.output()
    assert list((tmp_path / "b").iterdir()) == []


def test_records_the_real_stack(tmp_path):
    """Bag of a lockstep stack run: every sample and event the simulator published is in it,
    each answered by exactly one leg command, and the apex events equal the simulator's."""
    from mdslip_ros import conversions as cv
    from mdslip_ros import topics
    from mdslip_ros.stack import Stack, job_params, parse_args

    out = tmp_path / "bag"
    with ros_context() as (ctx, _):
        stack = Stack(job_params(parse_args(["--strides", "3"])), context=ctx, bag=str(out))
        try:
            assert stack.run(timeout=120.0)
            sim = stack.simulator
            ticks, apexes, p = sim.tick, list(sim.apexes), sim.p
        finally:
            stack.close()
    counts = {t.lstrip("/"): n for t, n in bag.topic_counts(out).items()}  # root namespace
    assert counts[topics.LEG_STATE] == ticks > 0  # every lockstep sample
    msgs = bag.read_bag(out, ["/" + topics.APEX, topics.DIAGNOSTICS])
    watchdog = sum(s.name == "stance_controller/watchdog" for m in msgs
                   if m.topic == topics.DIAGNOSTICS for s in m.msg.status)
    assert counts[topics.LEG_COMMAND] == watchdog + sum(
        counts[t] for t in (topics.LEG_STATE, topics.TOUCHDOWN, topics.LIFTOFF, topics.PLAN))
    assert counts[topics.PLAN] == counts[topics.APEX] == len(apexes) - 1  # last one ends the run
    got = [v for m in msgs if m.topic == "/" + topics.APEX
           for v in (m.msg.pose.pose.position.z, m.msg.twist.twist.linear.x)]
    want = [float(v) for a in apexes[:-1]
            for v in (cv.si(a.z, "length", p), cv.si(a.ydot, "velocity", p))]
    assert got == pytest.approx(want, rel=1e-12)
    assert counts[topics.TERRAIN_PROFILE] == 1  # latched, recorded once


def test_all_topics_mode_skips_infrastructure(tmp_path):
    """``all_topics:=true`` records whatever appears, but never /rosout or /parameter_events.
    (Whatever appears: a node of another test still leaving this domain id may add its own
    topics, which the recorder rightly records; the test's topic is counted exactly.)"""
    out = tmp_path / "bag"
    with ros_context() as (ctx, executor), processes() as procs:
        node = rclpy.create_node("all_topics_publisher", context=ctx)
        executor.add_node(node)
        matched = {}
        pubs = _publish_all(node, LATE, matched)
        procs.append(Proc([executable("recorder"), "--ros-args", "-p", f"output:={out}",
                           "-p", "all_topics:=true"], tmp_path / "log"))
        assert spin_until(executor, lambda: matched.get(LATE_TOPIC), 60), \
            f"recorder never subscribed to {LATE_TOPIC}:\n{procs[0].output()}"
        sent = _send(pubs, LATE)
        assert procs[0].stop() == 0
        node.destroy_node()
    counts = bag.topic_counts(out)
    assert counts[LATE_TOPIC] == len(sent[LATE_TOPIC])
    assert not {"/rosout", "/parameter_events"} & set(counts)  # infrastructure skipped


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_reindex_a_bag_whose_recorder_was_killed(tmp_path, storage):
    """SIGKILL the recorder (no drain, no close, no metadata.yaml): what it had flushed is
    rebuilt into a complete, readable bag by ``recorder --reindex`` (mdslip_ros.bag)."""
    out = tmp_path / "bag"
    specs = {"/hopper/joint_states": LIVE["/hopper/joint_states"],
             "/hopper/odom": LIVE["/hopper/odom"]}
    with ros_context() as (ctx, executor), processes() as procs:
        node = rclpy.create_node("reindex_publisher", context=ctx)
        executor.add_node(node)
        matched = {}
        pubs = _publish_all(node, specs, matched)
        rec = Proc([executable("recorder"), "--ros-args", "-p", f"output:={out}",
                    "-p", f"storage:={storage}", "-p", "flush_period:=0.05",
                    "-p", "topics:=[/hopper/joint_states, /hopper/odom]"], tmp_path / "rec.log")
        procs.append(rec)
        assert spin_until(executor, lambda: all(matched.get(t) for t in specs), 60), rec.output()
        sent = _send(pubs, specs)

        def flushed():  # everything sent is on disk (the recorder flushes periodically)
            try:
                if storage == "mcap":
                    _, msgs = bag.scan_mcap(next(out.glob("*.mcap")))
                else:
                    import sqlite3
                    c = sqlite3.connect(f"file:{next(out.glob('*.db3'))}?mode=ro", uri=True)
                    msgs = list(c.execute("SELECT id FROM messages"))
                    c.close()
            except Exception:  # not there yet, half written, locked: not flushed
                return False
            return len(msgs) == sum(len(v) for v in sent.values())
        assert spin_until(executor, flushed, 60), rec.output()
        rec.kill()  # SIGKILL: a crash
        node.destroy_node()
    assert not (out / "metadata.yaml").exists()
    with pytest.raises(Exception):  # noqa: B017  (not readable as it is: any reader error)
        bag.read_bag(out)
    fix = Proc([executable("recorder"), "--reindex", str(out)], tmp_path / "reindex.log")
    assert fix.popen.wait(120) == 0, fix.output()
    assert "reindexed" in fix.output()
    counts = bag.topic_counts(out)
    assert counts == {t: len(v) for t, v in sent.items()}
    msgs = bag.read_bag(out)
    for topic, (typ, _, _, _) in specs.items():
        assert [deserialize_message(m.raw, typ) for m in msgs if m.topic == topic] == sent[topic]
    info = bag.read_metadata(out)
    assert info["storage_identifier"] == storage and info["version"] == 9
    offers = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
              for t in info["topics_with_message_count"]}
    assert all(o and o[0]["reliability"] == "reliable" for o in offers.values())


def test_reindex_refuses_what_is_not_a_bag(tmp_path):
    assert bag.main(["reindex", str(tmp_path)]) == 1
    assert bag.main([]) == 2


def test_main_job_bag_reads_with_independent_readers(tmp_path):
    """The main job (``stack`` as ``./dev demo`` runs it, reduced to 3 strides) records a
    bag; an MCAP reader (the ``mcap`` package) walks every record, and every message of
    every topic deserializes with rosbags' typestore and with rclpy's deserialize_message
    (the bytes are canonical CDR: no "CDR message size mismatch"); ``read_bag`` reads the
    whole bag, with the same count per topic."""
    import importlib
    import subprocess

    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    from .ros_procs import executable

    out = tmp_path / "job"
    run = subprocess.run([str(executable("stack")), "--terrain", "3", "--target-z", "1.5",
                          "--target-ydot", "6.89", "--strides", "3", "--out", str(out)],
                         capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stdout + run.stderr
    (mcap_file,) = (out / "bag").glob("*.mcap")
    store = bag.jazzy_typestore()
    counts, failures = {}, []
    with mcap_file.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            pkg, _, name = schema.name.split("/")
            cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
            try:
                store.deserialize_cdr(message.data, schema.name)
                deserialize_message(message.data, cls)
            except Exception as e:  # noqa: BLE001 - collect every failure with its topic
                failures.append((channel.topic, repr(e)))
    assert not failures, failures[:5]
    assert counts["/hopper/leg_command"] > 1000 and counts["/hopper/joint_states"] > 1000
    msgs = bag.read_bag(out / "bag")
    got = {}
    for m in msgs:
        got[m.topic] = got.get(m.topic, 0) + 1
    assert got == counts
