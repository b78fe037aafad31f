"""An engine that fails is an error of one line, not a traceback: Ray's start-up timeout (a
bare ``Exception`` out of ``ray.init``), a refused address, and a cluster that stops answering
in the middle of a sweep.  Each failure is injected into the real Ray module at the call that
raises it, in this process, and the command is run as a user runs it (``cli.main.main``)."""

import importlib.util
import json

import pytest
from sweep_support import TINY_TOML

from grounding.cli.main import main

pytestmark = pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                                reason="Ray is the optional extra grounding-transfer[ray]")

# what Ray 2.x raises when its raylet does not register within its own wait
TIMEOUT = ("The current node timed out during startup. This could happen because some of the "
           "raylet failed to startup or the GCS has become overloaded.")


@pytest.fixture
def ray(monkeypatch):
    import ray

    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "shutdown", lambda: None)
    return ray


def _sweep(tmp_path, *extra):
    config = tmp_path / "tiny.toml"
    config.write_text(TINY_TOML)
    return ["sweep", "--config", str(config), "--grid", "imitation.alpha=0.4,0.5", "--quiet",
            "--engine", "ray", "--out", str(tmp_path / "sweep"), *extra]


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def test_a_ray_start_up_timeout_is_one_line_and_exit_2(ray, monkeypatch, tmp_path, capsys):
    def init(**kwargs):
        raise Exception(TIMEOUT)  # noqa: TRY002 (Ray's own)

    monkeypatch.setattr(ray, "init", init)
    assert main(_sweep(tmp_path)) == 2
    line = _one_line(capsys.readouterr().err)
    assert line.startswith("grounding sweep: error: cannot start Ray (local): The current node "
                           "timed out during startup")
    assert "--engine local" in line
    assert not (tmp_path / "sweep").exists()  # nothing was made before the engine was up


def test_a_refused_address_is_one_line_and_exit_2(ray, tmp_path, capsys):
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    assert main(_sweep(tmp_path, "--address", f"127.0.0.1:{port}")) == 2
    line = _one_line(capsys.readouterr().err)
    assert f"cannot reach a Ray cluster at 127.0.0.1:{port}" in line


def test_ray_refusing_at_init_is_one_line(ray, monkeypatch, tmp_path, capsys):
    def init(**kwargs):
        raise ConnectionError("Could not find any running Ray instance.\nmore lines")

    monkeypatch.setattr(ray, "init", init)
    assert main(_sweep(tmp_path)) == 2
    assert "Could not find any running Ray instance." in _one_line(capsys.readouterr().err)


class _DeadHead:
    """``ray.remote(...)(fn)`` of a cluster whose head has died: submitting raises."""

    def __call__(self, fn):
        return self

    def remote(self, job):
        raise ConnectionError("GCS server at 127.0.0.1:6379 is unreachable")


def test_a_dead_head_mid_sweep_ends_it_in_one_line_exit_1(ray, monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(ray, "init", lambda **kwargs: None)
    monkeypatch.setattr(ray, "remote", lambda **kwargs: _DeadHead())
    assert main(_sweep(tmp_path)) == 1
    err = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert err[0].startswith("grounding sweep: error: Ray stopped answering (ConnectionError: "
                             "GCS server at 127.0.0.1:6379 is unreachable)")
    meta = json.loads((tmp_path / "sweep" / "sweep.json").read_text())
    assert meta["status"] == "failed"  # and its tasks are left to the same command
