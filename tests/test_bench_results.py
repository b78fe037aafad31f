"""tools/run_all.py's RESULTS.md: a refresh of one section keeps every other section whole."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

RUN_ALL = Path(__file__).resolve().parents[1] / "tools" / "run_all.py"


@pytest.fixture(scope="module")
def run_all():
    spec = importlib.util.spec_from_file_location("run_all", RUN_ALL)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


EARLIER = """# Benchmark results

Written by `python tools/run_all.py`.

## Machine

| | |
|---|---|
| cpu | AMD EPYC |

Last written 2026-12-22 04:22 UTC: bench_a.py, bench_b.py in 20 s.

## bench_a.py

What a measures.

`python bench/bench_a.py`: 10 s; run 2026-12-22 04:22 UTC at abc1234, load average 0.10

```
a: 1.00x

## not a heading inside the output
```

## bench_b.py

`python bench/bench_b.py`: 10 s

```
b: 2.00x
```

"""


def test_sections_are_the_script_sections_with_their_stamps(run_all):
    found = run_all.sections(EARLIER)
    assert list(found) == ["bench_a.py", "bench_b.py"]  # not the machine table
    assert found["bench_a.py"][0] == "What a measures."
    assert "abc1234" in found["bench_a.py"][2]
    assert found["bench_b.py"] == ["`python bench/bench_b.py`: 10 s", "", "```", "b: 2.00x",
                                   "```"]


def test_a_heading_inside_a_scripts_output_is_output(run_all):
    a = run_all.sections(EARLIER)["bench_a.py"]
    assert a[-4:] == ["a: 1.00x", "", "## not a heading inside the output", "```"]
