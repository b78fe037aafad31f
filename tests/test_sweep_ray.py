"""The same tiny sweep on a local Ray instance (num_cpus=2) and on the local process pool gives
identical results: every task's result json, the combination summaries, the table, and the
/step payload bytes of every log.  (About 12 s, most of it Ray starting and stopping.)"""

import importlib.util
import json

import polars as pl
import pytest
from sweep_support import TINY_TOML

from grounding.logging.reader import read_log

# (not importorskip: importing Ray here would cost every worker's collection ~0.5 s, and the
# test runs Ray in `grounding`'s own process)
pytestmark = pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                                reason="Ray is the optional extra grounding-transfer[ray]")

GRID = ["--grid", "network.architecture=modular,full", "--grid", "imitation.alpha=0.4,0.5"]
SEEDS = 2


def test_ray_and_the_local_pool_give_identical_results(cli, tmp_path):
    config = tmp_path / "tiny.toml"
    config.write_text(TINY_TOML)
    outs = {}
    for engine in ("local", "ray"):
        out = tmp_path / engine
        # on Ray, --jobs 2 starts the local instance with num_cpus=2
        r = cli("sweep", "--config", str(config), *GRID, "--seeds", str(SEEDS), "--jobs", "2",
                "--engine", engine, "--quiet", "--out", str(out), timeout=300)
        if engine == "ray" and r.returncode == 2 and "timed out during startup" in r.stderr:
            # Ray waits a fixed 30 s for its own raylet, which a loaded machine can exceed; no
            # option of ray.init lengthens it.  That is the machine, not the engine's results
            # (and the one-line error it gives is tests/test_engine_errors.py's).
            pytest.skip(f"Ray could not start within its own start-up wait: {r.stderr.strip()}")
        assert r.returncode == 0, r.stderr
        assert "8 tasks run" in r.stdout
        outs[engine] = out
    meta = json.loads((outs["ray"] / "sweep.json").read_text())
    assert meta["engine"] == "ray" and meta["status"] == "complete"
    assert len(meta["tasks"]) == 2 * 2 * SEEDS
    for task in meta["tasks"]:
        a, b = (json.loads((outs[e] / task["result"]).read_text()) for e in ("local", "ray"))
        assert a["completed"] and a == b, task
        a, b = (read_log(outs[e] / task["log"]).steps.tobytes() for e in ("local", "ray"))
        assert len(a) > 0 and a == b, task
    for c in meta["combinations"]:
        a, b = (json.loads((outs[e] / c["name"] / "summary.json").read_text())
                for e in ("local", "ray"))
        assert a == b
    a, b = (pl.read_parquet(outs[e] / "results.parquet") for e in ("local", "ray"))
    assert a.equals(b) and a.height == 8
