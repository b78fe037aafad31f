"""tools/sliced.py: commands timed in turns get their turns in order, one group running at a
time, and an open-ended one is ended once the others have, with what it printed kept."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

SLICED = Path(__file__).resolve().parents[1] / "tools" / "sliced.py"
BUSY = "import time\nt = time.thread_time()\nwhile time.thread_time() - t < {s}: pass"
FOREVER = ("import json, signal, sys, time\nsys.path.insert(0, sys.argv[1])\n"
           "from sliced import stop_here\nended = []\n"
           "signal.signal(signal.SIGTERM, lambda *_: ended.append(1))\n"
           "stop_here()\nn = 0\nwhile not ended:\n    n += 1\n    time.sleep(0.001)\n"
           "print('a line of its own'); print(json.dumps({'n': n}))")


@pytest.fixture(scope="module")
def sliced():
    spec = importlib.util.spec_from_file_location("sliced", SLICED)
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("sliced", module)  # its dataclass looks its module up there
    spec.loader.exec_module(module)
    return module


def test_turns_take_it_in_order_and_each_counts_its_own_time(sliced):
    got = sliced.run_sliced({"short": [sys.executable, "-c", BUSY.format(s=0.3)],
                             "long": [sys.executable, "-c", BUSY.format(s=0.9)]}, 0.1)
    short, long = got["short"], got["long"]
    assert 0.3 <= short.seconds < long.seconds and long.seconds >= 0.9
    spans = sorted([(t0, t1, "short") for t0, t1 in short.spans]
                   + [(t0, t1, "long") for t0, t1 in long.spans])
    # never two at once
    assert all(a[1] <= b[0] + 1e-3 for a, b in zip(spans, spans[1:], strict=False))
    names = [name for _, _, name in spans][: 2 * len(short.spans)]
    assert names == ["short", "long"] * len(short.spans)  # in turns while both ran
    assert short.within(spans[0][0], spans[-1][1]) == pytest.approx(short.seconds)


def test_an_open_ended_command_is_ended_after_the_others_and_its_output_kept(sliced):
    got = sliced.run_sliced({"work": [sys.executable, "-c", BUSY.format(s=0.3)],
                             "probe": [sys.executable, "-c", FOREVER, str(SLICED.parent)]},
                            {"work": 0.1, "probe": 0.05},
                            self_stopping=("probe",), open_ended=("probe",))
    assert sliced.last_json(got["probe"].stdout)["n"] > 0
    assert got["probe"].seconds < got["work"].seconds


def test_a_command_that_fails_is_reported(sliced):
    with pytest.raises(SystemExit, match="exited 3"):
        sliced.run_sliced({"a": [sys.executable, "-c", "raise SystemExit(3)"],
                           "b": [sys.executable, "-c", "pass"]}, 0.1)
