"""Two or more commands timed against each other in turns, so that each meets the same host.

    python tools/sliced.py [--turn S] [--rounds R] -- CMD_A -- CMD_B [-- CMD_C ...]

On this shared 2-core VM a core's speed drifts by several per cent over tens of seconds, more
than the effects a benchmark here has to show (docs/ARCHITECTURE.md, "Performance budget").
Commands run
one after the other meet different spells of that drift; run together they share the cores.
Here each command runs in a process group of its own and they take turns of S seconds: one
group runs, the others are stopped (SIGSTOP), round and round until every command has ended.
A command's time is the sum of its turns, so a slow spell is shared out among all of them.
A command stops itself before it starts (``sh -c 'kill -STOP $$; exec CMD'``) or, given as a
Python process that calls ``stop_here()`` after its imports, at a point of its own choosing.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field


def stop_here() -> None:
    """In a timed process: wait, stopped, until the first turn (imports left out)."""
    os.kill(os.getpid(), signal.SIGSTOP)


def last_json(stdout: str):
    """The last JSON line a timed command printed (pybullet prints lines of its own)."""
    return json.loads([line for line in stdout.splitlines() if line.startswith("{")][-1])


def _stopped(pid: int) -> bool:
    with open(f"/proc/{pid}/stat") as f:
        return f.read().rpartition(")")[2].split()[0] == "T"


@dataclass
class Turns:
    """What one command got: its turns (``time.time()`` at their start and end) and stdout."""

    spans: list[tuple[float, float]] = field(default_factory=list)
    stdout: str = ""

    @property
    def seconds(self) -> float:
        return sum(t1 - t0 for t0, t1 in self.spans)

    def within(self, start: float, end: float) -> float:
        """Seconds of its turns that fell between two ``time.time()`` readings."""
        return sum(max(0.0, min(t1, end) - max(t0, start)) for t0, t1 in self.spans)


def run_sliced(commands: dict[str, list[str]], turn_s: float | dict[str, float] = 1.0, *,
               self_stopping: tuple[str, ...] = (),
               open_ended: tuple[str, ...] = ()) -> dict[str, Turns]:
    """Run ``commands`` in turns (``turn_s`` seconds, or per command) until all have ended;
    the ``open_ended`` ones (which would run for ever) are then ended with SIGTERM.
    The ``self_stopping`` ones call ``stop_here()`` themselves; the others are wrapped to stop
    before they exec."""
    turns = turn_s if isinstance(turn_s, dict) else dict.fromkeys(commands, turn_s)
    procs, outs = {}, {}
    for name, argv in commands.items():
        if name not in self_stopping:
            argv = ["sh", "-c", f"kill -STOP $$; exec {shlex.join(argv)}"]
        outs[name] = tempfile.TemporaryFile("w+")  # a pipe could fill while it is stopped
        procs[name] = subprocess.Popen(argv, stdout=outs[name], text=True,
                                       start_new_session=True)
    got = {name: Turns() for name in procs}
    finite = [p for name, p in procs.items() if name not in open_ended]
    ended = False
    try:
        for p in procs.values():
            while p.poll() is None and not _stopped(p.pid):
                time.sleep(0.001)
        while any(p.poll() is None for p in finite):
            for name, p in procs.items():
                if p.poll() is not None:
                    continue
                t0, t = time.time(), time.perf_counter()
                os.killpg(p.pid, signal.SIGCONT)
                while time.perf_counter() - t < turns[name] and p.poll() is None:
                    time.sleep(0.002)
                if p.poll() is None:
                    os.killpg(p.pid, signal.SIGSTOP)
                got[name].spans.append((t0, t0 + time.perf_counter() - t))
        for name in open_ended:
            os.killpg(procs[name].pid, signal.SIGTERM)
            os.killpg(procs[name].pid, signal.SIGCONT)
        ended = True
    finally:
        for p in procs.values():
            if not ended and p.poll() is None:  # an error or a Ctrl-C here: nothing is left
                os.killpg(p.pid, signal.SIGKILL)
                os.killpg(p.pid, signal.SIGCONT)
    for name, p in procs.items():
        code = p.wait()
        outs[name].seek(0)
        got[name].stdout = outs[name].read()
        outs[name].close()
        if code != 0:
            raise SystemExit(f"sliced.py: {name} ({shlex.join(commands[name])}) exited "
                             f"{p.returncode}")
    return got


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--turn", type=float, default=1.0, metavar="S", help="seconds a turn")
    ap.add_argument("--rounds", type=int, default=1, help="times to run the whole set")
    ap.add_argument("commands", nargs=argparse.REMAINDER, help="-- CMD_A -- CMD_B ...")
    args = ap.parse_args()
    cmds, cur = [], None
    for word in args.commands:
        if word == "--":
            cur = []
            cmds.append(cur)
        elif cur is None:
            ap.error("commands start with --")
        else:
            cur.append(word)
    if len(cmds) < 2 or not all(cmds):
        ap.error("give two or more commands, each after --")
    names = [chr(ord("A") + i) for i in range(len(cmds))]
    totals = dict.fromkeys(names, 0.0)
    for k in range(args.rounds):
        got = run_sliced(dict(zip(names, cmds, strict=True)), args.turn)
        for name in names:
            totals[name] += got[name].seconds
        print(f"round {k}: " + ", ".join(f"{n} {got[n].seconds:.2f} s" for n in names),
              flush=True)
    for name, cmd in zip(names, cmds, strict=True):
        print(f"{name}: {totals[name] / args.rounds:8.2f} s a round, "
              f"{totals[name] / totals['A']:.3f} x A   {shlex.join(cmd)}")


if __name__ == "__main__":
    sys.exit(main())
