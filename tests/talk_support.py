"""Trained runs for the talk tests, built once per test session and copied per test.

``smoke``: the smoke preset (20 steps an action, 2 epochs a stage): fast, learns nothing
useful; for the prompt and the script.  ``learning``: the learning preset, whose 5 words are
all learned in seconds; for what teaching costs the words a robot knows.  ``bg``: the paper's
config with basic grounding only (``bg_epochs`` below, no HG stages): a small but real
imitator whose 8 basic words are learned, for the must-show test.  Each test talks to its own
copy, so its talk-NNN.mcap logs are its own.
"""

from __future__ import annotations

import fcntl
import os
import pty
import re
import select
import shutil
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

from grounding.config.experiment import load_config, to_toml
from grounding.experiment.runner import Job, replicate
from grounding.learner.curriculum import load_lexicon

# Measured (seeds 0-4): after 30 BG epochs, 20 teaching epochs bring a new arm-and-lift word
# within 0.08 rad of the demonstrator on every joint (20 BG epochs: seed 1 still fails).
BG_EPOCHS = 30
RUNS = {
    "smoke": {"preset": "smoke", "overrides": {}},
    # the paper's 50 BG epochs, still no HG stage (the slow must-show test)
    "paper-bg": {"preset": None, "overrides": {"curriculum": {"hg1_epochs": 0,
                                                              "hg2_epochs": 0}}},
    "bg": {"preset": None, "overrides": {"curriculum": {"bg_epochs": BG_EPOCHS, "hg1_epochs": 0,
                                                        "hg2_epochs": 0}}},
    # the learning fixture (configs/presets/learning.toml): 5 words, all learned, in seconds
    "learning": {"preset": "learning", "overrides": {}},
    # the recurrent network with proprioception, its basic words only (tests/test_talk_sequence)
    "recurrent-bg": {"preset": "learning", "overrides": {
        "network": {"architecture": "recurrent", "proprioception": True},
        "curriculum": {"bg_epochs": BG_EPOCHS, "hg1_epochs": 0, "hg2_epochs": 0}}},
}


def trained_run(base: Path, name: str) -> Path:
    """The run ``name`` under ``base`` (the pytest session's temp root), trained if absent."""
    folder = Path(base) / f"talk-run-{name}"
    if not (folder / "config.toml").exists():
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        spec = RUNS[name]
        config = load_config(preset=spec["preset"], overrides=spec["overrides"])
        # the runner's own replication, in this process (no pool to start), without a log
        result = replicate(Job(config, load_lexicon(config).to_toml(), 0, str(folder), "off"))
        assert result["completed"] and not result["error"], result
        (folder / "config.toml").write_text(to_toml(config))
    return folder


def copy_run(run: Path, into: Path) -> Path:
    """A private copy of a run's checkpoints and config, to talk to and log into."""
    target = Path(into) / run.name
    target.mkdir(parents=True)
    shutil.copytree(run / "checkpoints", target / "checkpoints")
    for name in ("config.toml", "rep-000.json"):
        shutil.copy(run / name, target / name)
    return target


def grounding_command(*args: str) -> list[str]:
    """The `grounding` console script's command line (its entry point, as an installed
    `grounding` runs it, rather than ``-m``)."""
    entry = "import sys; from grounding.cli.main import main; sys.exit(main(sys.argv[1:]))"
    return [sys.executable, "-c", entry, *args]


def grounding(*args: str, input: str | None = None, timeout: float = 120):
    return subprocess.run(grounding_command(*args), input=input, capture_output=True,
                          text=True, timeout=timeout)


# ---------------------------------------------------------------------- a pseudo-terminal
_ESCAPES = re.compile(r"\x1b(\[[0-9;?>=]*[ -/]*[@-~]|\][^\x07]*\x07|[()][0-9A-B]|[=>])")


def screen_text(raw: str) -> str:
    """What a person reads: terminal escapes, carriage returns and bells removed."""
    return _ESCAPES.sub("", raw).replace("\r", "").replace("\x07", "")


def _controlling_terminal() -> None:
    """In the child, after setsid: make the pty its controlling terminal, so that Ctrl-C
    typed into it is a SIGINT, as in a real terminal."""
    fcntl.ioctl(0, termios.TIOCSCTTY, 0)


class Terminal:
    """`grounding ARGS` on a pseudo-terminal: type into it, read its screen."""

    def __init__(self, *args: str, cwd: Path | None = None):
        self.master, slave = pty.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 60, 250, 0, 0))
        env = dict(os.environ, TERM="xterm", INPUTRC=os.devnull, COLUMNS="250")
        self.proc = subprocess.Popen(grounding_command(*args),
                                     stdin=slave, stdout=slave, stderr=slave, cwd=cwd, env=env,
                                     close_fds=True, start_new_session=True,
                                     preexec_fn=_controlling_terminal)
        os.close(slave)
        self.raw = ""
        self.seen = 0  # screen offset up to which expect() has matched

    def _read(self, timeout: float) -> bool:
        ready, _, _ = select.select([self.master], [], [], timeout)
        if not ready:
            return True
        try:
            data = os.read(self.master, 65536)
        except OSError:  # EIO: the other side closed
            return False
        if not data:
            return False
        self.raw += data.decode("utf-8", "replace")
        return True

    @property
    def screen(self) -> str:
        return screen_text(self.raw)

    def expect(self, pattern: str, timeout: float = 30) -> re.Match:
        """Wait for ``pattern`` (a regex) on the screen after the last match."""
        deadline = time.monotonic() + timeout
        while True:
            m = re.compile(pattern).search(self.screen, self.seen)
            if m:
                self.seen = m.end()
                return m
            if time.monotonic() > deadline or not self._read(0.1) and self.proc.poll() is not None:
                tail = self.screen[self.seen:][-2000:]
                raise AssertionError(f"{pattern!r} did not appear; the screen after the last "
                                     f"match:\n{tail}")

    def type(self, text: str) -> None:
        os.write(self.master, text.encode())

    def line(self, text: str, answer: str, timeout: float = 30) -> re.Match:
        """At the prompt, type a line and wait for ``answer``."""
        self.expect(r"talk> ")
        self.type(text + "\r")
        return self.expect(answer, timeout)

    def wait(self, timeout: float = 30) -> int:
        deadline = time.monotonic() + timeout
        while self.proc.poll() is None and time.monotonic() < deadline:
            self._read(0.1)
        while self._read(0):  # what is left on the screen
            if not select.select([self.master], [], [], 0)[0]:
                break
        return self.proc.wait(timeout=1)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        os.close(self.master)
