"""The mutation run's verdicts as its per-module table and score (bench/mutation.py prints
and saves them; docs/TESTING.md quotes the table).

A module's score is of the mutants tried: (killed + timed out) / (generated - listed
equivalent - not tried).  A listed mutant that is killed, or that no longer exists, is a
problem (the list is out of date), and so is a module below ``TARGET`` or with mutants not
tried.
"""

from __future__ import annotations

import math
from collections import Counter

TARGET = 0.95  # every module's score, and so the whole run's


def summarise(by_module: dict[str, dict[str, str]], equivalent: dict[str, str],
              wall: float | None) -> tuple[str, dict, float, list[str]]:
    rows, problems = [], []
    totals: Counter = Counter()
    known = {name for v in by_module.values() for name in v}
    for name in equivalent:
        if name not in known:
            problems.append(f"listed as equivalent but not generated: {name}")
    table = ["| module | generated | killed | timeout | survived | no tests | equivalent | "
             "not tried | score |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    survivors: list[str] = []
    unchecked: list[str] = []
    for module, v in by_module.items():
        c: Counter = Counter()
        for name, status in v.items():
            if name in equivalent:  # not tried yet counts too: mutmut resets the skip mark
                if status not in ("survived", "skipped", "not checked"):
                    problems.append(f"listed as equivalent but {status}: {name}")
                    c[status] += 1
                else:
                    c["equivalent"] += 1
            elif status == "not checked":  # a run cut short, or of some mutants only
                c["not tried"] += 1
                unchecked.append(name)
            else:
                c[status if status in ("killed", "timeout", "no tests") else "survived"] += 1
                if status not in ("killed", "timeout"):
                    survivors.append(name)
        gen = len(v)
        # the score of the mutants tried; a module with some not tried says so beside it
        tried = gen - c["equivalent"] - c["not tried"]
        score = (c["killed"] + c["timeout"]) / max(tried, 1) if tried else math.nan
        if not score >= TARGET and tried:
            problems.append(f"{module}: {100 * score:.1f} %, below {100 * TARGET:.0f} %")
        if c["not tried"]:
            problems.append(f"{module}: {c['not tried']} mutants not tried")
        rows.append(dict(module=module, generated=gen, killed=c["killed"],
                         timeout=c["timeout"], survived=c["survived"], no_tests=c["no tests"],
                         equivalent=c["equivalent"], not_tried=c["not tried"], score=score))
        table.append(f"| {module} | {gen} | {c['killed']} | {c['timeout']} | "
                     f"{c['survived']} | {c['no tests']} | {c['equivalent']} | "
                     f"{c['not tried']} | {_score(score, c['not tried'])} |")
        totals.update(generated=gen, killed=c["killed"], timeout=c["timeout"],
                      survived=c["survived"], no_tests=c["no tests"],
                      equivalent=c["equivalent"], not_tried=c["not tried"])
    tried = totals["generated"] - totals["equivalent"] - totals["not_tried"]
    score = (totals["killed"] + totals["timeout"]) / tried if tried else math.nan
    table.append(f"| **all** | {totals['generated']} | {totals['killed']} | "
                 f"{totals['timeout']} | {totals['survived']} | {totals['no_tests']} | "
                 f"{totals['equivalent']} | {totals['not_tried']} | "
                 f"**{_score(score, totals['not_tried'])}** |")
    text = "\n".join(table)
    if wall is not None:
        text += f"\n\nwall time of `mutmut run`: {wall / 60:.1f} min"
    data = {"modules": rows, "totals": dict(totals), "score": score, "wall_s": wall,
            "survivors": survivors, "not_checked": unchecked, "problems": problems}
    return text, data, score, problems


def _score(score: float, not_tried: int) -> str:
    if score != score:
        return "–"  # none tried
    return f"{100 * score:.1f} %" + (" of those tried" if not_tried else "")
