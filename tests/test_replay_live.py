"""The live view (issue 6): LiveSink hands the run's sink everything untouched, streams a
thinned copy at about the rate asked for, and never stops the run."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from fake_logs import run_blocks
from replay_support import WORDS, Rrd

from grounding.logging.errors import LogWriteError, ViewerError
from grounding.logging.rerun.live import LiveSink, parse_target
from grounding.sim.urdf import robot_urdf


class Recorder:
    """A StepSink that keeps what it is given."""

    def __init__(self):
        self.blocks, self.trials, self.closed = [], [], 0

    def write_steps(self, steps, log_time_ns):
        self.blocks.append((steps.copy(), np.array(log_time_ns)))

    def write_trial(self, trial, log_time_ns):
        self.trials.append((trial.copy(), log_time_ns))

    def close(self):
        self.closed += 1


class FakeClock:
    """Wall time that advances only when the test says (a run of known speed)."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def _feed(sink, n_trials, clock=None, steps_per_s=10_000.0):
    fed = []
    for block, times, row, t in run_blocks(n_trials, steps_per_trial=100):
        if clock is not None:
            clock.t += len(block) / steps_per_s
        sink.write_steps(block, times)
        sink.write_trial(row, t)
        fed.append((block, times, row, t))
    return fed


def test_targets():
    assert parse_target("spawn") == ("spawn", None)
    assert parse_target("connect") == ("connect", None)
    assert parse_target("connect=rerun+http://h:1/proxy") == ("connect", "rerun+http://h:1/proxy")
    assert parse_target("save=/x/y.rrd") == ("save", "/x/y.rrd")
    for bad in ("save", "spawn=3", "show", ""):
        with pytest.raises(ViewerError, match="spawn, connect, connect=URL or save=FILE"):
            parse_target(bad)
    assert issubclass(ViewerError, LogWriteError)  # printed as one line by the CLI


def test_forwards_everything_and_streams_a_thinned_copy(tmp_path):
    inner, clock = Recorder(), FakeClock()
    out = tmp_path / "live.rrd"
    sink = LiveSink(inner, f"save={out}", urdf=robot_urdf(), words=WORDS, rate_hz=25.0,
                    flush_s=0.25, clock=clock)
    fed = _feed(sink, 300, clock)  # 30 000 steps in 3 s of "wall time"
    sink.close()
    sink.close()
    assert inner.closed == 1
    assert len(inner.blocks) == len(fed) and len(inner.trials) == len(fed)
    for (b, t), (fb, ft, _, _) in zip(inner.blocks, fed, strict=True):
        assert b.tobytes() == fb.tobytes() and np.array_equal(t, ft)
    # about rate_hz steps per second of wall time reached rerun, not all 30 000
    assert 20 <= sink.steps_shown <= 4 * 25 * 3
    rrd = Rrd(out)
    steps, rows = rrd.column("/signals/angle/shoulder_upper_arm_left", "Scalars:scalars")
    assert len(steps) == sink.steps_shown
    all_steps = np.concatenate([f[0] for f in fed])
    by_step = {int(s["step"]): s for s in all_steps}
    for s, v in zip(steps, rows, strict=True):
        assert v[0] == float(by_step[int(s)]["demonstrator_angles"][0])
    assert "/world/demonstrator/base_pose" in rrd.entities
    assert "demonstrator/forearm_left" in rrd.all_values("Transform3D:child_frame")
    # every trial's errors are streamed
    tsteps, _ = rrd.column("/signals/trial_error", "Scalars:scalars")
    assert len(tsteps) == len(fed)
    _, levels = rrd.column("/events", "TextLog:level")
    assert {lv[0] for lv in levels} == {"STAGE", "EPOCH"}


def test_stride_follows_the_run_rate():
    inner, clock = Recorder(), FakeClock()
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        sink = LiveSink(inner, f"save={Path(tmp) / 'a.rrd'}", urdf=robot_urdf(), words=WORDS,
                        rate_hz=20.0, clock=clock)
        _feed(sink, 100, clock, steps_per_s=10_000.0)
        fast = sink.stride
        _feed(sink, 20, clock, steps_per_s=200.0)
        slow = sink.stride
        sink.close()
    assert fast >= 10_000 / 20 and slow <= 23
    assert fast % 100 != 0  # a stride that is a multiple of the action would show step 0 only


def test_a_failing_viewer_does_not_stop_the_run(tmp_path):
    inner, clock = Recorder(), FakeClock()
    sink = LiveSink(inner, f"save={tmp_path / 'b.rrd'}", urdf=robot_urdf(), words=WORDS,
                    clock=clock)

    def broken(*a, **k):
        raise RuntimeError("viewer gone")

    sink.scene.send_steps = broken
    with pytest.warns(RuntimeWarning, match="live view switched off"):
        _feed(sink, 50, clock)
    _feed(sink, 10, clock)
    sink.close()
    assert len(inner.blocks) == 60 and inner.closed == 1


def test_one_row_blocks(tmp_path):
    inner, clock = Recorder(), FakeClock()
    sink = LiveSink(inner, f"save={tmp_path / 'c.rrd'}", urdf=robot_urdf(), words=WORDS,
                    clock=clock)
    for block, times, row, t in run_blocks(3, steps_per_trial=1):
        clock.t += 1.0
        sink.write_steps(block, times)
        sink.write_trial(row, t)
    sink.close()
    steps, _ = Rrd(tmp_path / "c.rrd").column("/world/imitator/base_pose",
                                               "Transform3D:translation")
    assert len(steps) == 3


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="display check is Linux's")
def test_spawn_without_a_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    inner = Recorder()
    with pytest.raises(ViewerError, match="no display"):
        LiveSink(inner, "spawn", urdf=robot_urdf(), words=WORDS)


def test_save_into_a_missing_folder(tmp_path):
    with pytest.raises(ViewerError, match="does not exist"):
        LiveSink(Recorder(), f"save={tmp_path / 'no' / 'x.rrd'}", urdf=robot_urdf(),
                 words=WORDS)


def test_an_interactive_action_is_sent_when_it_ends(tmp_path):
    # grounding talk: one action now and then; each must reach the viewer when it ends, whole
    inner, clock = Recorder(), FakeClock()
    sink = LiveSink(inner, f"save={tmp_path / 'd.rrd'}", urdf=robot_urdf(), words=WORDS,
                    clock=clock)
    shown = []
    for block, times, row, t in run_blocks(3):
        clock.t += 10.0  # the operator types
        sink.write_steps(block, times)
        clock.t += 0.01  # the action runs
        sink.write_trial(row, t)
        shown.append(sink.steps_shown)
    sink.close()
    assert shown == [100, 200, 300]
