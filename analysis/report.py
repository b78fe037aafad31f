"""`write_report`: a run folder (or one log) in, a ``report/`` folder a researcher reads out.

The report holds the figures (PNG), the tables behind them (parquet, for anyone who wants the
numbers) and ``report.md`` / ``report.html`` with the same content, top to bottom: what was
run, the table against the paper, the training curves, the hidden-unit studies, and the files.
A killed run gets a report too, with notes saying what is missing and why.
"""

from __future__ import annotations

import time
from pathlib import Path

from grounding.core.files import check_new_folder, new_folder
from grounding.core.names import TRAINING_STAGES
from grounding.core.runfolder import REPORT

from . import excess, sections, studies
from .collect import collect
from .document import Block, Code, Heading, Notes, Para, Table, to_html, to_markdown
from .errors import AnalysisError
from .sections import Context
from .source import Run, open_run

STUDIES = (studies.hidden_at_test, studies.transfer_signature,
           studies.categorical_perception, studies.pca, studies.module_activity)


def default_out(run: Run) -> Path:
    """``<run>/report`` for a run folder, ``<folder>/<log name>-report`` for a single log."""
    if run.is_folder:
        return run.path / REPORT
    return run.path.parent / f"{run.path.stem}-report"


def _header(ctx: Context, seconds: float) -> list[Block]:
    run, data = ctx.data.run, ctx.data
    reached = sum(1 for p in data.partials if p.test_states.height or
                  (p.scored.height and (p.scored["stage"] == sections.TEST).any()))
    blocks: list[Block] = [
        Heading(f"Grounding transfer: report of run `{run.name}`", 1),
        Para(f"Run `{run.path}` ("
             f"{f'run folder, status: {run.status}' if run.is_folder else 'a single log'}). "
             f"{len(data.partials)} replication log"
             f"{'s' if len(data.partials) != 1 else ''} analysed, {reached} of them reached the "
             f"test; {data.n_steps:,} logged steps read. Transfer rule `{run.meta.transfer}`, "
             f"architecture `{run.meta.architecture}`. Written by `grounding.analysis` in "
             f"{seconds:.1f} s."),
        Para("Model and experiment: Cangelosi & Riga (2006), *An embodied model for "
             "sensorimotor grounding and grounding transfer*, Cognitive Science 30. Errors are "
             "RMS posture errors in radians over the imitator's 8 driven joints against the "
             "demonstrator's; replications are independent networks, and every ± is one "
             "standard deviation over them."),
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
    ]
    words = [[w.name, w.level_name, w.definition] for w in meta.words]
    return [Heading("What was run"),
            Table(["setting", "value"], rows, "From the `config` metadata of the logs."),
            Table(["word", "level", "definition"], words,
                  "The lexicon (from the logs' `lexicon` metadata); a word's level is one more "
                  "than the highest level among its defining words."),
            Para("The full resolved configuration:"),
            Code(meta.config_toml, "toml")]


def _files(ctx: Context) -> list[Block]:
    rows = [[f"`{name}`", what] for name, what in sorted(ctx.files.items())]
    return [Heading("Files of this report"),
            Table(["file", "contents"], rows, "Tables are parquet (read with "
                  "`polars.read_parquet`); every ± in them is a `_sd` column.")]


def write_report(run_dir: str | Path, out_dir: str | Path | None = None, *,
                 workers: int | None = None, verify: bool = True) -> Path:
    """Analyse a run folder (or one .mcap log) and write its report; returns the report
    folder, which must not exist (a report is never overwritten): it is written under a
    temporary name beside it and appears whole.  Raises AnalysisError for input that is not a
    readable run; ``verify`` checks the logs' CRCs."""
    started = time.perf_counter()
    run = open_run(run_dir, verify=verify)
    out = Path(out_dir) if out_dir is not None else default_out(run)
    check_new_folder(out, "report")  # before the work
    data = collect(run, workers=workers)
    if not any(p.scored.height or p.n_steps for p in data.partials):
        raise AnalysisError(f"{run.path}: nothing to analyse, the logs hold no steps and no "
                            "trials (killed before the first chunk was written?)")
    with new_folder(out, "report") as tmp:
        _write(run, data, tmp, started)
    return out


def _write(run: Run, data, out: Path, started: float) -> None:
    ctx = Context(data, out)
    body: list[Block] = []
    body += _config(ctx)
    body += sections.paper(ctx)
    body += excess.section(ctx)
    body += sections.training_curves(ctx)
    body.append(Heading("Hidden-unit studies"))
    for study in STUDIES:
        body += study(ctx)
    ctx.files["report.md"] = "this report (Markdown)"
    ctx.files["report.html"] = "this report (HTML, same content)"
    blocks = _header(ctx, time.perf_counter() - started) + body + _files(ctx)
    (out / "report.md").write_text(to_markdown(blocks))
    (out / "report.html").write_text(to_html(blocks, f"Report: {run.name}"))
