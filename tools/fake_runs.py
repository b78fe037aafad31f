"""Fake run folders shaped like the curriculum, so analysis tests and the bench need no simulator.

``tools/fake_logs.py`` makes trial-shaped noise; the analysis needs more: the paper's
lexicon and stages, recall and transfer cycles, a /trial row per trial, a manifest and a
summary, and dynamics that behave like learning (errors shrink with training, and more slowly
at higher levels; a composite word's hidden pattern drifts toward that of the defining word
driving each module).  The numbers mean nothing about the model; they only give every study
something to find.  ``kill_at`` cuts a log part-way as a SIGKILLed writer would.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from fake_logs import FAKE_URDF

from grounding.analysis.meta import parse_lexicon
from grounding.core import runfolder
from grounding.core.body import BODY_RECORD, body_record
from grounding.core.names import LEVELS, level_name
from grounding.logging import schema
from grounding.logging.writer import McapLogWriter


@dataclass(frozen=True)
class FakeRun:
    bg_epochs: int = 3
    hg1_epochs: int = 3
    hg2_epochs: int = 3
    steps_per_action: int = 20
    transfer: str = "merge"
    replications: int = 2
    seed: int = 0
    dt_ns: int = 10_000_000

    def config_toml(self) -> str:
        return (f"# fake run (tools/fake_runs.py)\nseed = {self.seed}\n"
                f"replications = {self.replications}\nlexicon = \"\"\n\n[network]\n"
                "input_units = 26\nhidden_units = 8\noutput_units = 8\n"
                "architecture = \"modular\"\nmodule_size = 2\ninit_range = 1.0\n\n"
                f"[curriculum]\nsteps_per_action = {self.steps_per_action}\n"
                f"bg_epochs = {self.bg_epochs}\nhg1_epochs = {self.hg1_epochs}\n"
                f"hg2_epochs = {self.hg2_epochs}\nbg_learning_rate = 0.05\n"
                "hg_learning_rate = 0.01\nrehearse_in_hg2 = true\nshuffle_trials = true\n"
                f"transfer = \"{self.transfer}\"\n\n[scoring]\nsuccess_tolerance = 0.1\n")


def paper_lexicon_toml() -> str:
    return resources.files("grounding.configs").joinpath("lexicon.toml").read_text()


def _module_of(word: str, index: int) -> int:
    """The module a basic word of the paper's lexicon moves (others: round robin)."""
    for key, module in (("LIFT", 2), ("MOVE", 3), ("LEFT", 0), ("RIGHT", 1)):
        if key in word:
            return module
    return index % 4


class _Replication:
    """The fake learner of one replication: word goals, hidden targets, error scales."""

    def __init__(self, fake: FakeRun, lexicon: dict, words: list[str], rng: np.random.Generator):
        self.fake, self.rng, self.words = fake, rng, words
        self.lexicon = lexicon
        self.rest = rng.uniform(-0.3, 0.3, 8)
        self.hidden0 = {w: rng.uniform(-1, 1, 8) for w in words}
        goals, targets = {}, {}
        basics = [w for w in words if lexicon[w][0] == 0]
        for i, w in enumerate(basics):
            m = _module_of(w, i)
            goals[w], targets[w] = np.zeros(8), self.rest.copy()
            sign = -1 if w.startswith(("OPEN", "MOVE_BACK")) else 1
            goals[w][2 * m : 2 * m + 2] = sign * rng.uniform(0.4, 0.8, 2)
            targets[w][2 * m : 2 * m + 2] = sign * rng.uniform(0.6, 0.9, 2)
        for w in words:
            level, parts, _ = lexicon[w]
            if parts:
                goals[w], targets[w] = np.zeros(8), self.rest.copy()
                for m in range(4):
                    s = slice(2 * m, 2 * m + 2)
                    driver = max(parts, key=lambda p: np.abs(goals[p][s]).sum())
                    goals[w][s] = goals[driver][s]
                    targets[w][s] = targets[driver][s] + rng.normal(0, 0.05 * level, 2)
        self.goals, self.targets = goals, targets
        self.first_epoch: dict[str, int] = {}

    def hidden(self, word: str, ge: int, n: int, learning: bool) -> np.ndarray:
        """A word's hidden states over an action: a drift from its random start toward its
        target with training (within the action too when the weights learn)."""
        age = ge - self.first_epoch.setdefault(word, ge)
        s = age + (np.arange(n) / n if learning else np.zeros(n))
        k = np.exp(-s / (2.0 + self.lexicon[word][0]))[:, None]
        return (self.targets[word] + (self.hidden0[word] - self.targets[word]) * k).astype(
            np.float32)

    def action(self, word: str, ge: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        level = self.lexicon[word][0]
        age = ge - self.first_epoch.get(word, ge)
        t = np.linspace(0, 1, n)[:, None]
        g = self.goals[word]
        demo = g * (1 - np.exp(-6 * t))
        scale = (0.04 + 0.03 * level) + 0.3 * np.exp(-age / 3.0)
        lag = 2.5 + 1.5 * (2 - min(level, 2))
        imit = g * (1 - np.exp(-lag * t)) / (1 - np.exp(-lag)) * (1 - np.exp(-6))
        imit = imit + self.rng.normal(0, scale, 8) * t
        return demo.astype(np.float32), imit.astype(np.float32)


def _block(n, first, stage, epoch, trial, phase, unit, cycle, demo, imit, out, target, hidden,
           lr):
    b = schema.empty_steps(n)
    b["step"] = np.arange(first, first + n)
    b["stage"], b["epoch"], b["trial"], b["phase"] = stage, epoch, trial, phase
    b["word"], b["cycle"], b["trial_step"] = unit, cycle, np.arange(n)
    b["demonstrator_angles"], b["imitator_angles"] = demo, imit
    b["output"], b["target"], b["hidden"] = out, target, hidden
    b["error"] = b["target"] - b["output"]
    d = demo.astype(np.float64) - imit
    b["posture_error"] = np.nan if phase == 1 else np.sqrt((d * d).mean(axis=1))
    b["learning_rate"] = lr
    for name in ("demonstrator_base_pose", "imitator_base_pose", "demonstrator_object_pose",
                 "imitator_object_pose"):
        b[name][:, 6] = 1.0
    return b


def write_fake_replication(path: Path, fake: FakeRun, index: int,
                           lexicon_toml: str | None = None) -> dict:
    """One replication's log; returns its test results like the runner's rep-NNN.json."""
    lexicon_toml = lexicon_toml or paper_lexicon_toml()
    import tomllib

    lexicon = parse_lexicon(tomllib.loads(lexicon_toml), "fake lexicon")
    words = list(lexicon)
    rng = np.random.default_rng([fake.seed, index])
    rep = _Replication(fake, lexicon, words, rng)
    n = fake.steps_per_action
    metadata = {"config": {"toml": fake.config_toml()}, "lexicon": {"toml": lexicon_toml},
                "run": {"seed": str(fake.seed), "replication": str(index),
                        "replication_seed": str(index), "grounding": "fake"},
                BODY_RECORD: body_record()}
    results: dict = {"index": index, "completed": True, "words": {}}
    epochs = {"BG": fake.bg_epochs, "HG1": fake.hg1_epochs, "HG2": fake.hg2_epochs, "TEST": 1}
    step, ge = 0, 0
    with McapLogWriter(path, urdf=FAKE_URDF, words=words, metadata=metadata) as writer:
        for code, stage in enumerate(schema.STAGES):
            top = {"BG": 0, "HG1": 1, "HG2": 2, "TEST": 99}[stage]
            stage_words = [w for w in words if lexicon[w][0] <= top]
            for epoch in range(epochs[stage]):
                order = stage_words if stage == "TEST" else [
                    stage_words[i] for i in rng.permutation(len(stage_words))]
                for trial, word in enumerate(order):
                    first = step
                    level, parts, _ = lexicon[word]
                    unit = words.index(word)
                    lr = 0.0 if stage == "TEST" else (0.05 if stage == "BG" else 0.01)
                    blocks = []
                    if stage == "TEST" or not parts:
                        phase = 3 if stage == "TEST" else 0
                        cycles = [(None, phase)]
                    else:
                        recalls = [(p, 1) for p in parts]
                        cycles = (recalls + [(None, 2)] if fake.transfer == "merge" else
                                  [x for p in parts for x in ((p, 1), (None, 2))])
                    for cycle, (part, phase) in enumerate(cycles):
                        if phase == 1:
                            h = rep.hidden(part, ge, n, learning=False)
                            out = np.tanh(2 * (h - rep.rest))
                            zero = np.zeros((n, 8), np.float32)
                            blocks.append(_block(n, step, code, epoch, trial, 1,
                                                 words.index(part), cycle // 2, zero, zero, out,
                                                 np.nan, h, 0.0))
                        else:
                            h = rep.hidden(word, ge, n, learning=stage != "TEST")
                            demo, imit = rep.action(word, ge, n)
                            out = np.tanh(2 * (h - rep.rest))
                            target = np.nan if phase == 3 else np.tanh(out + 0.1)
                            blocks.append(_block(n, step, code, epoch, trial, phase, unit, 0,
                                                 demo, imit, out, target, h, lr))
                        step += n
                    for b in blocks:
                        writer.write_steps(b, (b["step"].astype(np.int64) + 1) * fake.dt_ns)
                    scored = blocks[-1]
                    row = schema.empty_trials(1)
                    row["stage"], row["epoch"], row["trial"] = code, epoch, trial
                    row["word"], row["phase"] = unit, scored["phase"][0]
                    row["first_step"], row["n_steps"] = first, step - first
                    pe = np.sqrt(((scored["demonstrator_angles"].astype(np.float64)
                                   - scored["imitator_angles"]) ** 2).mean(axis=1))
                    row["final_posture_error"], row["average_posture_error"] = pe[-1], pe.mean()
                    writer.write_trial(row[0], step * fake.dt_ns)
                    if stage == "TEST":
                        err = (scored["demonstrator_angles"][-1].astype(np.float64)
                               - scored["imitator_angles"][-1])
                        results["words"][word] = {
                            "level": level_name(level), "final_rms": float(pe[-1]),
                            "average_rms": float(pe.mean()),
                            "success": bool(np.abs(err).max() <= 0.1),
                            "final_joint_errors": err.tolist()}
                ge += 1
    results["steps"] = step
    results["levels"] = {
        lv: {key: statistics.fmean(w[key] for w in ws) for key in ("final_rms", "average_rms")}
        for lv in LEVELS
        if (ws := [w for w in results["words"].values() if w["level"] == lv])}
    return results


def write_fake_run(folder: str | Path, fake: FakeRun = FakeRun(), *,
                   kill_at: float | None = None) -> Path:
    """A run folder as ``grounding run`` writes it.  ``kill_at`` (0-1): the last replication's
    log is cut at that fraction of its bytes and the manifest says "interrupted"."""
    folder = runfolder.RunFolder(Path(folder))
    folder.path.mkdir(parents=True, exist_ok=True)
    runfolder.write_text(folder.config, fake.config_toml())
    results = []
    for i in range(fake.replications):
        res = write_fake_replication(folder.log(i), fake, i)
        runfolder.write_json(folder.result(i), res)
        results.append(res)
    status = "complete"
    if kill_at is not None:
        last = folder.log(fake.replications - 1)
        data = last.read_bytes()
        last.write_bytes(data[: int(len(data) * kill_at)])
        status = "interrupted"
        results = results[:-1]
    runfolder.write_json(folder.manifest, runfolder.manifest(
        replications=fake.replications, seed=fake.seed, log_level="steps", status=status,
        command="fake_runs"))
    words = list(results[0]["words"]) if results else []
    runfolder.write_json(folder.summary, runfolder.summary(
        results, words, asked=fake.replications, status=status))
    return folder.path
