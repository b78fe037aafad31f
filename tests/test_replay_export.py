"""The rerun replay (issue 6): the written .rrd, read back with rerun's own reader, has the
robots, objects and signals of the selected steps, and its joint values are the log's."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import rerun.urdf as rru
from replay_support import OBJECT_SIZE, PLAN, STEPS, WORDS, Rrd, write_run

from grounding.core.body import OutputMap
from grounding.logging.errors import LogFormatError, LogWriteError, ReplaySelectionError
from grounding.logging.reader import read_log
from grounding.logging.rerun import export as X
from grounding.logging.rerun.scene import ROLES, Scene, module_names, plot_names
from grounding.logging.schema import STAGE_CODE
from grounding.logging.select import select_steps
from grounding.sim.body import OUTPUT_JOINTS
from grounding.sim.urdf import robot_urdf


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return write_run(tmp_path_factory.mktemp("run"), replications=2)


@pytest.fixture(scope="module")
def log(run):
    return read_log(run / "rep-000.mcap")


@pytest.fixture(scope="module")
def test_rrd(run, tmp_path_factory):
    out = tmp_path_factory.mktemp("rrd") / "test.rrd"
    assert X.write_replay(run, out) == out
    return Rrd(out)


def _angle(q: list[float], axis: np.ndarray) -> float:
    """The rotation angle of xyzw quaternion q about (unit) ``axis``."""
    return 2 * math.atan2(float(np.dot(q[:3], axis)), q[3])


def test_output_joint_map_is_the_sims(log):
    # the replay reads the map from the log, and the log carries the simulator's
    outputs = OutputMap.from_metadata(log.metadata)
    assert outputs.logged and outputs.joints == OUTPUT_JOINTS


def test_a_log_without_an_output_map_replays_with_a_note(tmp_path):
    log = write_run(tmp_path / "old", body=False) / "rep-000.mcap"
    out = X.write_replay(log, tmp_path / "old.rrd")
    _, texts = Rrd(out).column("/events", "TextLog:text")
    assert any("no 'body' metadata record" in t[0] for t in texts)


def test_default_is_the_test_stage_of_replication_0(test_rrd, log):
    test_steps = log.steps["step"][log.steps["stage"] == STAGE_CODE["TEST"]]
    steps, _ = test_rrd.column("/signals/posture_error", "Scalars:scalars")
    assert np.array_equal(steps, test_steps)
    assert len(test_rrd.recordings) == 1 and len(test_rrd.blueprints) == 1


def test_entity_paths_and_frames(test_rrd, log):
    outputs = OutputMap.from_metadata(log.metadata)
    ents = test_rrd.entities
    for role in ROLES:
        assert f"/world/{role}/base_pose" in ents
        assert f"/world/objects/{role}" in ents
        assert any(e.startswith(f"/world/{role}/visual_geometries/forearm_left") for e in ents)
        for group in OUTPUT_JOINTS:
            for joint in group:
                assert f"/world/{role}/joints/{joint}" in ents
    for name in plot_names(outputs):
        assert f"/signals/angle/{name}" in ents and f"/signals/command/{name}" in ents
    for name in module_names(outputs):
        assert f"/signals/hidden/{name}" in ents
    assert {"/signals/posture_error", "/signals/trial_error", "/events"} <= ents
    frames = test_rrd.all_values("CoordinateFrame:frame")
    children = test_rrd.all_values("Transform3D:child_frame")
    parents = test_rrd.all_values("Transform3D:parent_frame")
    for role in ROLES:
        for link in ("base", "torso", "upper_arm_left", "forearm_right", "wheel_back_left_link"):
            assert f"{role}/{link}" in frames
        assert f"{role}/base" in children  # the base pose ties the robot to the world
        assert f"{role}/forearm_left" in children and f"{role}/upper_arm_left" in parents
    assert "tf#/world" in parents
    # both timelines on every temporal entity
    for batches in test_rrd.temporal.values():
        for rb in batches:
            assert {"step", "sim_time"} <= set(rb.schema.names)


def test_joint_values_equal_the_log(test_rrd, log):
    sel = log.steps[log.steps["stage"] == STAGE_CODE["TEST"]]
    axes = {joint: _axis(joint) for group in OUTPUT_JOINTS for joint in group}
    for role in ROLES:
        for out, group in enumerate(OUTPUT_JOINTS):
            for joint in group:
                steps, quats = test_rrd.column(f"/world/{role}/joints/{joint}",
                                               "Transform3D:quaternion")
                assert np.array_equal(steps, sel["step"])
                got = np.array([_angle(q[0], axes[joint]) for q in quats])
                np.testing.assert_allclose(got, sel[f"{role}_angles"][:, out], atol=2e-6)
                _, shift = test_rrd.column(f"/world/{role}/joints/{joint}",
                                           "Transform3D:translation")
                assert len(np.unique(np.array(shift)[:, 0], axis=0)) == 1  # the joint origin
        # the plotted angles are the logged float32 values, exactly
        for out, name in enumerate(plot_names(OutputMap.from_metadata(log.metadata))):
            _, rows = test_rrd.column(f"/signals/angle/{name}", "Scalars:scalars")
            got = np.array(rows, dtype=np.float64)
            assert np.array_equal(got[:, 0], sel["demonstrator_angles"][:, out].astype(float))
            assert np.array_equal(got[:, 1], sel["imitator_angles"][:, out].astype(float))
        _, pose = test_rrd.column(f"/world/{role}/base_pose", "Transform3D:translation")
        np.testing.assert_array_equal(np.array(pose)[:, 0], sel[f"{role}_base_pose"][:, :3])


def _axis(joint: str) -> np.ndarray:
    import re

    urdf = robot_urdf()
    block = re.search(rf'<joint name="{joint}".*?</joint>', urdf, re.S).group(0)
    axis = np.array([float(v) for v in re.search(r'axis xyz="([^"]+)"', block).group(1).split()])
    return axis / np.linalg.norm(axis)


def test_quaternions_match_rerun_urdf_transforms(tmp_path):
    path = tmp_path / "robot.urdf"
    path.write_text(robot_urdf())
    tree = rru.UrdfTree.from_file_path(path, None, frame_prefix="d/")
    scene = Scene(robot_urdf())
    angles = np.array([-1.3, -0.2, 0.0, 0.4, 1.2])
    for joints in scene.joints["demonstrator"]:
        for j in joints:
            ours = j.quaternions(angles)
            for a, q in zip(angles, ours, strict=True):
                ref = tree.get_joint_by_name(j.name).compute_transform(float(a), clamp=False)
                rq = np.array(ref.quaternion.as_arrow_array().to_pylist()[0])
                assert np.allclose(q, rq, atol=1e-6) or np.allclose(q, -rq, atol=1e-6)
                rt = ref.translation.as_arrow_array().to_pylist()[0]
                assert np.allclose(j.translation, rt)


def test_objects_and_scene_come_from_the_log(test_rrd):
    for role in ROLES:
        half = test_rrd.static_values(f"/world/objects/{role}", "Boxes3D:half_sizes")
        assert np.allclose(np.array(half[0][0]) * 2, OBJECT_SIZE)


def test_events_name_every_trial_and_stage(run, tmp_path):
    out = X.write_replay(run, tmp_path / "all.rrd", stage="all")
    rrd = Rrd(out)
    _, levels = rrd.column("/events", "TextLog:level")
    _, texts = rrd.column("/events", "TextLog:text")
    levels = [lv[0] for lv in levels]
    texts = [t[0] for t in texts]
    assert levels.count("TRIAL") == len(PLAN)
    assert levels.count("STAGE") == 3
    assert "HG1 epoch 1 trial 1: GRAB (transfer)" in texts
    assert "recall cycle 1: input CLOSE_RIGHT_ARM" in texts
    steps, errs = rrd.column("/signals/trial_error", "Scalars:scalars")
    assert len(steps) == len(PLAN)


def test_filters_select_what_exists(run, log, tmp_path):
    out = X.write_replay(run, tmp_path / "a.rrd", replication=1, stage="hg1", epoch="last",
                         word="grab")
    steps, _ = Rrd(out).column("/signals/posture_error", "Scalars:scalars")
    # the GRAB transfer trial of HG1 epoch 1: its three cycles, recall steps included
    assert len(steps) == 3 * STEPS
    sel = select_steps(log, stage="BG", epoch=1)
    assert set(log.steps["epoch"][sel.index]) == {1} and len(sel.index) == 3 * STEPS
    every = X.write_replay(log, tmp_path / "b.rrd", stage="all", every=7)
    steps, _ = Rrd(every).column("/signals/posture_error", "Scalars:scalars")
    assert np.array_equal(steps, log.steps["step"][::7])


def test_a_single_step_replays(log, tmp_path):
    # a one-row block views its packed fields at unaligned addresses; rerun must get copies
    out = X.write_replay(log, tmp_path / "one.rrd", stage="TEST", every=10_000)
    steps, _ = Rrd(out).column("/world/imitator/base_pose", "Transform3D:quaternion")
    assert len(steps) == 1


@pytest.mark.parametrize(
    "kwargs, expected",
    [
        ({"replication": 5}, "has no replication 5; it has 0-1"),
        ({"stage": "HG3"}, "has no stage 'HG3'; it has BG, HG1, TEST (or 'all')"),
        ({"stage": "BG", "epoch": 9}, "has no epoch 9 in BG; it has BG epochs 0-1"),
        ({"epoch": "first"}, "epoch must be a number or 'last'"),
        ({"word": "FLY"}, "has no word 'FLY' in TEST; words there: CLOSE_LEFT_ARM, MOVE_FORWARD"),
        ({"stage": "BG", "word": "GRAB"}, "has no trial of 'GRAB' in BG; words there: "
                                          "CLOSE_LEFT_ARM, CLOSE_RIGHT_ARM, OPEN_LEFT_ARM"),
    ],
)
def test_bad_selection_is_one_line_listing_what_exists(run, tmp_path, kwargs, expected):
    with pytest.raises(ReplaySelectionError) as err:
        X.write_replay(run, tmp_path / "x.rrd", **kwargs)
    msg = str(err.value)
    assert expected in msg and "\n" not in msg
    assert isinstance(err.value, LogFormatError)  # what the CLI prints as one line
    assert not (tmp_path / "x.rrd").exists()


def test_cli_bad_input_exits_non_zero_with_one_line(run, cli):
    r = cli("replay", str(run), "--stage", "BG", "--epoch", "12")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "it has BG epochs 0-1" in lines[0]
    r = cli("replay", str(run), "--replication", "3")
    assert r.returncode == 2 and "it has 0-1" in r.stderr


def test_cli_writes_the_replay_beside_the_log(run, cli):
    r = cli("replay", str(run), "--word", "GRAB")
    assert r.returncode == 0, r.stderr
    out = run / "replay-rep000-TEST-GRAB.rrd"
    assert out.is_file() and str(out) in r.stdout
    steps, _ = Rrd(out).column("/signals/posture_error", "Scalars:scalars")
    assert len(steps) == STEPS


def test_cli_spawn_without_a_display_fails_in_one_line(run, cli):
    r = cli("replay", str(run), "--spawn", env={"DISPLAY": "", "WAYLAND_DISPLAY": ""})
    if sys.platform.startswith("linux"):
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
        assert "display" in r.stderr


def test_refuses_to_overwrite_a_log(run):
    with pytest.raises(LogWriteError, match="refusing to overwrite"):
        X.write_replay(run, run / "rep-001.mcap")
    assert read_log(run / "rep-001.mcap").complete


def test_words_of_the_log_name_the_events(test_rrd):
    _, texts = test_rrd.column("/events", "TextLog:text")
    assert any(WORDS[9] in t[0] for t in texts)


def test_export_module_imports_no_sim_learner_or_analysis():
    code = ("import sys, grounding.logging.rerun.export, grounding.logging.rerun.live; "
            "bad = [m for m in sys.modules if m.split('.')[:2] in "
            "(['grounding', 'sim'], ['grounding', 'learner'], ['grounding', 'analysis'])]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
