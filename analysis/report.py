"""`write_report`: a run folder (or one log) in, a ``report/`` folder a researcher reads out.

The report holds the figures (PNG), the tables behind them (parquet, for anyone who wants the
numbers) and ``report.md`` / ``report.html`` with the same content.  It leads with the verdict,
so that its first screen answers what a reader opens it for: did the robot learn its words (per
level and per word), how its errors compare with the paper's (the table beside Fig. 4), which
model ran and, where the result departs from the paper, why (analysis/model.py, from the logged
config).  Then a contents list, the details (each word, the transfer excess, the training
curves, the hidden-unit studies) and, folded at the end, the configuration, the lexicon, the
provenance and the files.  A killed run gets a report too, with notes saying what is missing
and why.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path

from grounding.core.files import check_new_folder, new_folder
from grounding.core.names import TRAINING_STAGES
from grounding.core.runfolder import REPORT

from . import excess, model, plots, sections, studies
from .collect import collect
from .document import (
    Block,
    Code,
    Contents,
    Details,
    Heading,
    Notes,
    Para,
    Table,
    to_html,
    to_markdown,
)
from .errors import AnalysisError
from .parallel import Part, SecondProcess, run_part
from .sections import Context
from .source import Run, open_run

STUDIES = (studies.hidden_at_test, studies.transfer_signature,
           studies.categorical_perception, studies.pca, studies.module_activity,
           studies.hidden_trajectories)


def default_out(run: Run) -> Path:
    """``<run>/report`` for a run folder, ``<folder>/<log name>-report`` for a single log."""
    if run.is_folder:
        return run.path / REPORT
    return run.path.parent / f"{run.path.stem}-report"


def _header(ctx: Context) -> list[Block]:
    run, data = ctx.data.run, ctx.data
    reached = sum(1 for p in data.partials if p.test_states.height or
                  (p.scored.height and (p.scored["stage"] == sections.TEST).any()))
    n = len(data.partials)
    epochs = ", ".join(f"{s} {ctx.meta.epochs[s]}" for s in TRAINING_STAGES)
    blocks: list[Block] = [
        Heading(f"Grounding transfer: report of run `{run.name}`", 1),
        Para(f"`{run.path}`: "
             f"{f'a run folder, {run.status}' if run.is_folder else 'a single log'}; "
             f"{n} replication{'s' if n != 1 else ''} analysed, {reached} reached the test; "
             f"{data.n_steps:,} logged steps; epochs {epochs}."),
        Para(model.model_sentence(ctx.meta.config)),
    ]
    if run.notes:
        blocks.append(Notes(list(run.notes), "This run is incomplete or unusual"))
    return blocks


def _config(ctx: Context) -> list[Block]:
    meta = ctx.meta
    cur = meta.config.get("curriculum", {})
    net = meta.config.get("network", {})
    imit = meta.config.get("imitation", {})
    epochs = ", ".join(f"{s} {meta.epochs[s]}" for s in TRAINING_STAGES)
    rows = [
        ["seed", str(meta.config.get("seed", meta.run.get("seed", "?")))],
        ["replications (config)", str(meta.config.get("replications", "?"))],
        ["epochs per stage", epochs],
        ["steps per action", str(meta.steps_per_action)],
        ["learning rate BG / HG", f"{cur.get('bg_learning_rate', '?')} / "
                                  f"{cur.get('hg_learning_rate', '?')}"],
        ["imitation α, β", f"{imit.get('alpha', '?')}, {imit.get('beta', '?')}"],
        ["grounding transfer", meta.transfer],
        ["HG2 rehearses BG and HG1", str(cur.get("rehearse_in_hg2", "?")).lower()],
        ["architecture", f"{meta.architecture} ({net.get('hidden_units', meta.n_hidden)} hidden "
                         f"units, modules of {meta.module_size})"],
        ["success tolerance", f"{meta.success_tolerance} rad"],
        *[[f"`{r.choice.key}`", r.value] for r in model.model(meta.config)
          if r.choice.key not in ("curriculum.transfer", "network.architecture")],
    ]
    words = [[w.name, w.level_name, w.definition] for w in meta.words]
    return [Heading("Configuration, lexicon and provenance"),
            Details("What was run", [
                Table(["setting", "value"], rows, "From the `config` metadata of the logs.")]),
            Details("The lexicon", [
                Table(["word", "level", "definition"], words,
                      "The lexicon (from the logs' `lexicon` metadata); a word's level is one "
                      "more than the highest level among its defining words.")]),
            Details("The full resolved configuration (config.toml)", [
                Para("The full resolved configuration, as every log carries it:"),
                Code(meta.config_toml, "toml")]),
            Details("Provenance", [_provenance(ctx), Para(
                f"This report was written by `grounding.analysis` in {ctx.seconds:.1f} s.")])]


def _provenance(ctx: Context) -> Table:
    """Where the run came from, as its logs and manifest say (versions, commit, host)."""
    rows = [[f"`{k}`", str(v)] for k, v in sorted(ctx.meta.run.items())]
    manifest = ctx.data.run.manifest or {}
    for key in ("command", "created", "commit", "host"):
        value = manifest.get(key)
        if isinstance(value, dict):
            value = ", ".join(f"{k} {v}" for k, v in value.items())
        if value:
            rows.append([f"manifest `{key}`", str(value)])
    for key, value in sorted((manifest.get("versions") or {}).items()):
        rows.append([f"manifest version `{key}`", str(value)])
    return Table(["record", "value"], rows or [["–", "the logs carry no run record"]],
                 "The first log's `run` metadata record, and the run folder's manifest.")


def _files(ctx: Context) -> list[Block]:
    rows = [[f"`{name}`", what] for name, what in sorted(ctx.files.items())]
    return [Details("Files of this report", [
        Table(["file", "contents"], rows, "Tables are parquet (read with "
              "`polars.read_parquet`); every ± in them is a `_sd` column.")])]


Progress = Callable[[int, int, str], None]  # (parts done, parts in all, what is next)


def report_parts(run: Run) -> int:
    """How many parts ``write_report`` reports progress in: a log each, then each section."""
    return len(run.logs) + len(SECTIONS) + len(PARTS) + 1


def write_report(run_dir: str | Path, out_dir: str | Path | None = None, *,
                 workers: int | None = None, verify: bool = True,
                 progress: Progress | None = None) -> Path:
    """Analyse a run folder (or one .mcap log) and write its report; returns the report
    folder, which must not exist (a report is never overwritten): it is written under a
    temporary name beside it and appears whole.  Raises AnalysisError for input that is not a
    readable run; ``verify`` checks the logs' CRCs.  ``progress(done, total, what)`` is called
    as each log is read and each section drawn (``report_parts`` of them).  ``workers``:
    processes (default: one per core, at most 2) reading the logs and then writing the parts
    (analysis/parallel.py); 1 = all in this process."""
    started = time.perf_counter()
    run = open_run(run_dir, verify=verify)
    out = Path(out_dir) if out_dir is not None else default_out(run)
    check_new_folder(out, "report")  # before the work
    total, done = report_parts(run), [0]

    def step(what: str) -> None:
        done[0] += 1
        if progress is not None:
            progress(done[0], total, what)

    if workers is None:
        workers = min(2, os.cpu_count() or 1)
    second = SecondProcess() if workers > 1 and plots.save is plots.DRAWING_SAVE else None
    try:
        if progress is not None:
            progress(0, total, "reading the logs")
        data = collect(run, workers=min(workers, len(run.logs)),
                       on_log=lambda: step("reading the logs"))
        if not any(p.scored.height or p.n_steps for p in data.partials):
            raise AnalysisError(f"{run.path}: nothing to analyse, the logs hold no steps and "
                                "no trials (killed before the first chunk was written?)")
        with new_folder(out, "report") as tmp:
            _write(run, data, tmp, started, step, second)
    finally:
        if second is not None:
            second.close()
    return out


SECTIONS = ("the verdict and Fig. 4", "each word")
# The parts after them, in the report's order: (what the progress says, the part)
PARTS: tuple[tuple[str, Part], ...] = (
    ("the transfer excess", excess.section),
    ("the training curves", sections.training_curves),
    *((study.__name__.replace("_", " "), study) for study in STUDIES),
)
# The parts a second process writes: about half of a paper replication's drawing
SECOND = (sections.training_curves, studies.categorical_perception, studies.pca)


def _write(run: Run, data, out: Path, started: float, step: Callable[[str], None],
           second: SecondProcess | None) -> None:
    theirs = SECOND if second is not None else ()
    if second is not None:
        second.start(list(theirs), data, out)
    ctx = Context(data, out)
    results = sections.test_results(ctx)
    lead: list[Block] = sections.verdict(ctx, results) + sections.paper(ctx, results)
    step(SECTIONS[0])
    body: list[Block] = [Heading("Contents"), Contents()]
    body += sections.word_errors(ctx, results)
    step(SECTIONS[1])
    written = {}
    for what, part in PARTS:
        if part not in theirs:
            written[part] = run_part(part, data, out)
            step(what)
    if second is not None:
        written.update(zip(theirs, second.results(), strict=True))
        for what, part in PARTS:
            if part in theirs:
                step(what)
    for _, part in PARTS:
        if part is STUDIES[0]:
            body.append(Heading("Hidden-unit studies"))
        blocks, files = written[part]
        body += blocks
        ctx.files.update(files)
    ctx.files["report.md"] = "this report (Markdown)"
    ctx.files["report.html"] = "this report (HTML, same content)"
    ctx.seconds = time.perf_counter() - started
    tail = _config(ctx) + _files(ctx)
    blocks = _header(ctx) + lead + body + tail
    (out / "report.md").write_text(to_markdown(blocks))
    (out / "report.html").write_text(to_html(blocks, f"Report: {run.name}", out))
    step("written")
