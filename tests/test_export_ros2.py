"""`grounding export --to ros2` (issue 17, item 3): an episode as standard ROS 2 topics, on a
real smoke run.  Decoded by mcap-ros2-support, every message decodes and the joint states are
the log's angles; the transforms pose every link as pybullet does; rerun's own MCAP reader
finds a transform for every frame its URDF geometry hangs in; the training log is untouched."""

from __future__ import annotations

import hashlib
import shutil
import zlib
from collections import defaultdict

import numpy as np
import pytest

from grounding.core.body import OutputMap
from grounding.logging.reader import read_log
from grounding.logging.ros2.export import write_ros2
from grounding.logging.schema import STAGE_CODE
from grounding.logging.select import select_steps, trials_ending_in
from grounding.logging.urdf import MOVING, quat_mul, read_joints
from grounding.logging.world import ROLES

DOF = 12  # the paper's body: 8 driven joints, 2 wheels more, neck and head


@pytest.fixture(scope="module")
def run(logged_run, tmp_path_factory):
    """conftest's smoke run, copied: the CLI's default export lands in the run folder."""
    return shutil.copytree(logged_run, tmp_path_factory.mktemp("smoke") / "run")


@pytest.fixture(scope="module")
def log(run):
    return read_log(run / "rep-000.mcap")


@pytest.fixture(scope="module")
def exported(run, tmp_path_factory):
    return write_ros2(run, tmp_path_factory.mktemp("export") / "test.mcap")


@pytest.fixture(scope="module")
def decoded(exported):
    """topic -> [(log_time, raw bytes, decoded message)], in file order."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = defaultdict(list)
    with open(exported, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages(log_time_order=False):
            out[channel.topic].append((message.log_time, message.data, msg))
    return out


def _test_steps(log):
    return np.flatnonzero(log.steps["stage"] == STAGE_CODE["TEST"])


def test_every_topic_decodes(decoded, log):
    n = len(_test_steps(log))
    per_step = ["/step", "/tf"] + [f"/{r}/joint_states" for r in ROLES]
    once = ["/tf_static"] + [f"/{r}/{what}robot_description" for r in ROLES
                             for what in ("", "object/")]
    assert set(decoded) == set(per_step) | set(once) | {"/trial"}
    assert all(len(decoded[t]) == n for t in per_step)
    assert all(len(decoded[t]) == 1 for t in once)
    for role in ROLES:
        urdf = decoded[f"/{role}/robot_description"][0][2].data
        assert f'<robot name="{role}">' in urdf and f'<link name="{role}/base">' in urdf


def test_joint_states_equal_the_logs_angles(decoded, log):
    rows = _test_steps(log)
    outputs = OutputMap.from_metadata(log.metadata)
    moving = [j.name for j in read_joints(log.urdf) if j.kind in MOVING]
    assert len(moving) == DOF
    for role in ROLES:
        states = decoded[f"/{role}/joint_states"]
        origin = int(log.step_log_time_ns[rows][0])  # the export's time starts at the episode
        assert [t for t, _, _ in states] == (log.step_log_time_ns[rows] - origin).tolist()
        for _, _, msg in states:
            assert list(msg.name) == moving and not msg.velocity and not msg.effort
        got = np.array([msg.position for _, _, msg in states])
        angles = log.steps[f"{role}_angles"][rows].astype(np.float64)
        for out, group in enumerate(outputs.joints):
            for joint in group:  # both wheels of a side take the side's angle
                assert np.array_equal(got[:, moving.index(joint)], angles[:, out]), joint
        undriven = [moving.index(j) for j in moving if not any(j in g for g in outputs.joints)]
        assert len(undriven) == 2 and not got[:, undriven].any()  # neck and head held at 0
        stamp = states[0][2].header.stamp
        assert stamp.sec * 10**9 + stamp.nanosec == states[0][0]


def test_step_and_trial_messages_are_the_logs_own(decoded, log):
    from mcap.reader import make_reader

    rows = _test_steps(log)
    origin = int(log.step_log_time_ns[rows][0])
    with open(log.path, "rb") as f:
        original = {m.log_time - origin: m.data
                    for _, c, m in make_reader(f).iter_messages(["/step"])
                    if m.log_time in set(log.step_log_time_ns[rows].tolist())}
    copied = decoded["/step"]
    assert [msg.step for *_, msg in copied] == log.steps["step"][rows].tolist()
    assert all(data == original[t] for t, data, _ in copied)  # same bytes
    trials = log.trials[trials_ending_in(log, rows)]
    assert len(trials) > 0
    assert [(m.word, m.first_step) for *_, m in decoded["/trial"]] == \
        list(zip(trials["word"].tolist(), trials["first_step"].tolist(), strict=True))


def test_the_export_still_reads_as_a_log_of_its_steps(exported, log):
    back = read_log(exported)
    rows = _test_steps(log)
    assert back.steps.tobytes() == log.steps[rows].tobytes()  # NaN targets too
    assert back.metadata["ros2_export"]["selection"] == "TEST"
    origin = int(back.metadata["ros2_export"]["time_origin_ns"])
    assert origin == log.step_log_time_ns[rows][0] and back.step_log_time_ns[0] == 0


def test_latched_topics_are_offered_transient_local_as_rosbag2_writes_it(exported):
    from mcap.reader import make_reader

    with open(exported, "rb") as f:
        channels = make_reader(f).get_summary().channels.values()
    for c in channels:
        qos = c.metadata["offered_qos_profiles"]
        assert qos.startswith("- history: 1\n  depth: ") and "avoid_ros_namespace_conventions" \
            in qos
        latched = c.topic == "/tf_static" or c.topic.endswith("robot_description")
        assert ("  durability: 1\n" in qos) == latched, c.topic  # 1 transient local, 2 volatile
        assert ("  depth: 1\n" in qos) == latched, c.topic


def test_the_rerun_view_beside_it_has_its_layout(exported):
    view = exported.with_suffix(".rrd")
    assert view.read_bytes()[:4] == b"RRF2"  # an rrd file
    assert b"joint positions" in view.read_bytes()  # the blueprint, stored with it


def _world_poses(tf_messages) -> dict[str, np.ndarray]:
    """Each frame's pose in ``world`` (x y z qx qy qz qw), by composing the transforms."""
    edges = {}
    for msg in tf_messages:
        for t in msg.transforms:
            tr, q = t.transform.translation, t.transform.rotation
            edges[t.child_frame_id] = (t.header.frame_id,
                                       np.array([tr.x, tr.y, tr.z]), np.array([q.x, q.y, q.z, q.w]))

    def pose(frame):
        if frame == "world":
            return np.zeros(3), np.array([0.0, 0, 0, 1])
        parent, t, q = edges[frame]
        pt, pq = pose(parent)
        conj = pq * np.array([-1, -1, -1, 1])
        turned = quat_mul(quat_mul(pq, np.append(t, 0.0)), conj)[:3]
        return pt + turned, quat_mul(pq, q)

    return {f: np.concatenate(pose(f)) for f in edges}


def test_transforms_pose_every_link_as_pybullet_does(decoded, log, tmp_path):
    import pybullet as p

    k = len(decoded["/tf"]) * 2 // 3  # a step inside an action: joints away from rest
    world = _world_poses([decoded["/tf_static"][0][2], decoded["/tf"][k][2]])
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(log.urdf)
    client = p.connect(p.DIRECT)
    try:
        for role in ROLES:
            base = world[f"{role}/base"]
            body = p.loadURDF(str(urdf), base[:3].tolist(), base[3:].tolist(),
                              physicsClientId=client)
            state = decoded[f"/{role}/joint_states"][k][2]
            positions = dict(zip(state.name, state.position, strict=True))
            for j in range(p.getNumJoints(body, physicsClientId=client)):
                info = p.getJointInfo(body, j, physicsClientId=client)
                if info[1].decode() in positions:
                    p.resetJointState(body, j, positions[info[1].decode()],
                                      physicsClientId=client)
            for j in range(p.getNumJoints(body, physicsClientId=client)):
                link = p.getJointInfo(body, j, physicsClientId=client)[12].decode()
                ls = p.getLinkState(body, j, computeForwardKinematics=True,
                                    physicsClientId=client)
                got = world[f"{role}/{link}"]
                np.testing.assert_allclose(got[:3], ls[4], atol=1e-5, err_msg=link)
                assert abs(abs(np.dot(got[3:], ls[5])) - 1) < 1e-6, link  # same rotation
            assert np.allclose(world[f"{role}/object"][:3],
                               log.steps[f"{role}_object_pose"][_test_steps(log)[k], :3])
    finally:
        p.disconnect(client)


def test_rerun_reads_transforms_for_every_link(exported, log):
    from rerun.chunk import McapReader

    children, parents, frames = set(), set(), set()
    temporal_rows = 0
    for chunk in McapReader(exported).stream():
        rb = chunk.to_record_batch()
        names = rb.schema.names
        if "Transform3D:child_frame" in names:
            children |= {v[0] for v in rb.column("Transform3D:child_frame").to_pylist()}
            parents |= {v[0] for v in rb.column("Transform3D:parent_frame").to_pylist()}
            if chunk.entity_path == "/tf":
                temporal_rows += rb.num_rows
        if "CoordinateFrame:frame" in names and "geometries" in chunk.entity_path:
            frames |= {v[0] for v in rb.column("CoordinateFrame:frame").to_pylist()}
    links = {f"{r}/{j.child_frame}" for r in ROLES for j in read_joints(log.urdf)}
    roots = {f"{r}/base" for r in ROLES}
    boxes = {f"{r}/object" for r in ROLES}
    assert links | roots | boxes <= children and "world" in parents
    # every frame rerun hangs URDF geometry in is posed: each link, and each box
    assert frames <= children and frames == links | roots | boxes
    moving_per_robot = sum(j.kind in MOVING for j in read_joints(log.urdf)) + 2  # base, box
    assert temporal_rows == len(_test_steps(log)) * 2 * moving_per_robot


def test_mcap_crcs_are_written_and_hold(exported):
    """Chunk, data-section and summary CRCs: present, and the CRC32 of what they cover."""
    import zstandard
    from mcap.records import Chunk, DataEnd, Footer
    from mcap.stream_reader import StreamReader

    with open(exported, "rb") as f:
        records = list(StreamReader(f, emit_chunks=True, validate_crcs=True).records)
    chunks = [r for r in records if isinstance(r, Chunk)]
    assert chunks and all(c.compression == "zstd" for c in chunks)
    for c in chunks:
        body = zstandard.ZstdDecompressor().decompress(c.data, max_output_size=c.uncompressed_size)
        assert c.uncompressed_crc == zlib.crc32(body) != 0
    data = exported.read_bytes()
    footer = next(r for r in records if isinstance(r, Footer))
    data_end = next(r for r in records if isinstance(r, DataEnd))
    assert footer.summary_start > 0
    assert data_end.data_section_crc == zlib.crc32(data[: footer.summary_start - 13]) != 0
    assert footer.summary_crc == zlib.crc32(data[footer.summary_start : -8 - 4]) != 0


def test_selection_is_the_replays(run, log, tmp_path):
    choice = {"stage": "BG", "epoch": "last", "word": "MOVE_FORWARD"}
    out = write_ros2(run, tmp_path / "bg.mcap", every=3, **choice)
    want = select_steps(log, **choice).index[::3]
    assert np.array_equal(read_log(out).steps["step"], log.steps["step"][want])
    default = write_ros2(log)  # a LogData: beside the log, under the selection's name
    assert default == log.path.parent / "ros2-rep000-TEST.mcap"
    default.unlink()


def test_the_training_log_is_untouched_and_lean(run, log, tmp_path):
    before = hashlib.sha256(log.path.read_bytes()).hexdigest()
    write_ros2(run, tmp_path / "again.mcap", stage="all", every=50)
    assert hashlib.sha256(log.path.read_bytes()).hexdigest() == before
    assert log.path.stat().st_size / len(log.steps) < 200  # bytes a step
    from mcap.reader import make_reader

    with open(log.path, "rb") as f:
        topics = {c.topic for c in make_reader(f).get_summary().channels.values()}
    assert topics == {"/step", "/trial", "/robot_description"}


@pytest.mark.parametrize("extra, says", [
    (["--replication", "3"], "has no replication 3"),
    (["--stage", "HG7"], "has no stage 'HG7'"),
    (["--word", "FLY"], "no word 'FLY'"),
    (["--epoch", "99"], "has no epoch 99"),
    (["--every", "0"], "every must be"),
])
def test_bad_selection_is_one_line_exit_2(cli, run, tmp_path, extra, says):
    out = tmp_path / "x.mcap"
    r = cli("export", str(run), "--to", "ros2", "--out", str(out), *extra)
    assert r.returncode == 2, r.stderr
    assert says in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_existing_out_and_not_a_log_are_one_line_exit_2(cli, run, tmp_path):
    out = tmp_path / "keep.mcap"
    out.write_bytes(b"precious")
    r = cli("export", str(run), "--to", "ros2", "--out", str(out))
    assert r.returncode == 2 and "refusing to overwrite" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and out.read_bytes() == b"precious"
    r = cli("export", str(run / "config.toml"), "--to", "ros2", "--out", str(tmp_path / "y"))
    assert r.returncode == 2 and "not an MCAP file" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.mcap"]  # no temporary left


def test_cli_writes_the_default_name_and_says_how_to_open_it(cli, run):
    r = cli("export", str(run), "--to", "ros2", "--stage", "HG1", "--epoch", "last")
    assert r.returncode == 0, r.stderr
    written = run / "ros2-rep000-HG1-elast.mcap"
    view = written.with_suffix(".rrd")  # rerun's import of it, laid out
    assert written.is_file() and view.is_file()
    assert f"wrote {written}" in r.stdout and f"rerun {view}" in r.stdout
    help_ = cli("export", "--help")
    assert help_.returncode == 0
    for word in ("/tf_static", "joint_states", "robot_description", "--to", "--every"):
        assert word in help_.stdout


def test_a_log_without_an_output_map_exports_with_a_note(tmp_path):
    from mcap.reader import make_reader
    from replay_support import write_run

    out = write_ros2(write_run(tmp_path / "old", body=False), tmp_path / "old.mcap")
    with open(out, "rb") as f:
        record = {m.name: m.metadata for m in make_reader(f).iter_metadata()}["ros2_export"]
    assert "no 'body' metadata record" in record["notes"]
