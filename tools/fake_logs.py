"""Fake but plausible step and trial blocks, so tests and the logging benchmark need no simulator.

Random noise would make compression look worse than it is and smooth constants better; these
blocks move like a trial does (smooth joint trajectories, NaN targets in recall, slowly moving
bases, resting objects), so bytes per step and write cost measured on them mean something.
"""

from __future__ import annotations

import numpy as np

from grounding.logging import schema

SIM_DT_NS = 10_000_000  # ns of sim time per step used by the fake blocks (any value works)


def trial_block(
    rng: np.random.Generator,
    first_step: int,
    *,
    n: int = 100,
    stage: int = 0,
    epoch: int = 0,
    trial: int = 0,
    word: int = 0,
    phase: int = 0,
    noise: bool = False,
) -> np.ndarray:
    """One trial's STEP_DTYPE rows.  ``noise=True`` fills every float with random values."""
    b = schema.empty_steps(n)
    b["step"] = np.arange(first_step, first_step + n, dtype=np.uint32)
    b["stage"], b["epoch"], b["trial"], b["phase"], b["word"] = stage, epoch, trial, phase, word
    b["trial_step"] = np.arange(n)
    floats = [f.name for f in schema.STEP_FIELDS if f.ros_type == "float32"]
    if noise:
        for name in floats:
            b[name] = rng.standard_normal(b[name].shape).astype(np.float32)
        return b
    t = np.linspace(0.0, 1.0, n, dtype=np.float32)[:, None]
    goal = rng.uniform(-1, 1, (1, schema.N_JOINTS)).astype(np.float32)
    demo = goal * (1 - np.exp(-5 * t))
    imit = demo + 0.05 * np.sin(7 * t + rng.uniform(0, 6, (1, schema.N_JOINTS)))
    b["demonstrator_angles"] = demo
    b["imitator_angles"] = imit
    b["output"] = np.tanh(3 * (demo - imit) + 0.01 * rng.standard_normal(demo.shape))
    b["target"] = np.nan if phase == 1 else np.tanh(0.5 * (demo - imit) + goal)
    b["error"] = b["target"] - b["output"]
    b["hidden"] = np.tanh(rng.standard_normal((1, schema.N_HIDDEN)) + 0.3 * t)
    b["posture_error"] = np.sqrt(((demo - imit) ** 2).mean(axis=1))
    b["learning_rate"] = 0.05 if phase in (0, 2) else 0.0
    for name, x0 in (("demonstrator_base_pose", -0.5), ("imitator_base_pose", 0.5)):
        pose = np.zeros((n, schema.POSE), np.float32)
        pose[:, 0] = x0 + 0.01 * t[:, 0]
        pose[:, 2] = 0.1
        pose[:, 6] = 1.0
        b[name] = pose
    for name, y in (("demonstrator_object_pose", 0.3), ("imitator_object_pose", -0.3)):
        b[name] = np.array([0.0, y, 0.05, 0, 0, 0, 1], np.float32)
    return b


def trial_row(block: np.ndarray) -> np.ndarray:
    """The TRIAL_DTYPE row summarising a block made by ``trial_block``."""
    row = schema.empty_trials(1)
    for name in ("stage", "epoch", "trial", "word", "phase"):
        row[name] = block[name][0]
    row["first_step"] = block["step"][0]
    row["n_steps"] = len(block)
    row["final_posture_error"] = block["posture_error"][-1]
    row["average_posture_error"] = block["posture_error"].mean()
    return row[0]


def block_times(block: np.ndarray) -> np.ndarray:
    """Sim time in ns of each row: step k ends at (k + 1) · dt."""
    return (block["step"].astype(np.int64) + 1) * SIM_DT_NS


def run_blocks(n_trials: int, *, seed: int = 0, steps_per_trial: int = 100, noise: bool = False):
    """Yield (step block, its times, trial row, trial time) for a fake run of ``n_trials``."""
    rng = np.random.default_rng(seed)
    step = 0
    for i in range(n_trials):
        block = trial_block(
            rng,
            step,
            n=steps_per_trial,
            stage=min(i // 400, 3),
            epoch=i // 8,
            trial=i % 8,
            word=i % 26,
            phase=(0, 1, 2, 3)[i % 4],
            noise=noise,
        )
        times = block_times(block)
        yield block, times, trial_row(block), int(times[-1])
        step += steps_per_trial


FAKE_URDF = '<?xml version="1.0"?>\n<robot name="fake"><link name="base"/></robot>\n'
FAKE_WORDS = [f"WORD_{i}" for i in range(26)]


def write_fake_log(path, n_trials: int, *, seed: int = 0, noise: bool = False, **writer_kwargs):
    """Write a fake run's log; returns the (blocks, trials) written, for comparison."""
    from grounding.logging.writer import McapLogWriter

    kwargs = {"urdf": FAKE_URDF, "words": FAKE_WORDS, "metadata": {"run": {"seed": str(seed)}}}
    kwargs.update(writer_kwargs)
    blocks, trials = [], []
    with McapLogWriter(path, **kwargs) as writer:
        for block, times, row, t in run_blocks(n_trials, seed=seed, noise=noise):
            writer.write_steps(block, times)
            writer.write_trial(row, t)
            blocks.append(block)
            trials.append(row)
    steps = np.concatenate(blocks) if blocks else schema.empty_steps(0)
    return steps, np.array(trials, dtype=schema.TRIAL_DTYPE)
