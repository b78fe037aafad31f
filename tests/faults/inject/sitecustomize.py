"""Faults injected into every Python process of a test, workers included.

A test puts this folder on PYTHONPATH and names the faults in GROUNDING_FAULTS (comma-separated);
Python imports ``sitecustomize`` at start-up, in the CLI process and in every pool worker it
spawns, so a fault reaches code that no in-process patch could.  Nothing here is imported by the
package: production code has no fault hooks.

- ``nan-weight@LR``: every control step taken at learning rate LR writes NaN into an output
  bias, as a diverging learner would.
- ``nan-physics@N``: from the N-th control step of the imitator on, its joints read back as
  NaN, as an unstable simulation would.
- ``kill-worker@I``: the worker running replication I is killed by the OS (SIGKILL) when it
  reports its first progress.
- ``raise-in-worker@I``: replication I raises a ZeroDivisionError (a bug, not a GroundingError)
  when it reports its first progress.
- ``sigint-at-shutdown``: Ctrl-C arrives as the parent shuts its process pool down, after the
  replications have finished.
- ``sigint-at-teach``: Ctrl-C arrives at the first grounding-transfer trial (while `grounding
  talk` teaches a word).
- ``sigint-in-replay``: Ctrl-C arrives while a replay's steps are being sent to rerun.
- ``slow-trials@S``: every replication sleeps S seconds after each trial (when it reports its
  progress), so that a test can signal a run, or kill it, while its workers are busy.
- ``enospc@TEXT``: the project's own writers cannot create a file whose path contains TEXT:
  "No space left on device" (the disk-full fault where no small tmpfs can be mounted; files
  that libraries write themselves, a report's figures, are not reached).
"""

import os

_faults = [f for f in os.environ.get("GROUNDING_FAULTS", "").split(",") if f]


def _sigint() -> None:
    import signal

    os.kill(os.getpid(), signal.SIGINT)


def _python_loop() -> None:
    """The imitator's loop through pybullet's Python functions, where a patch reaches every
    step; the C API's loop gives the same data (tests/test_step_io.py)."""
    from grounding.sim.stepio.capi import CapiStepIO

    CapiStepIO._steps = lambda self, *args: self._python._steps(*args)


def _nan_weight(lr_text: str) -> None:
    from grounding.sim.stepio import base

    _python_loop()

    rate = float(lr_text)
    between = base.between

    def poisoned(t, controller, *rest):
        ok = between(t, controller, *rest)
        if controller.learning_rate == rate:  # a step that learns at the poisoned rate
            controller.b_o[0] = float("nan")
        return ok

    base.between = poisoned


def _nan_physics(count: str) -> None:
    from grounding.sim import kernels
    from grounding.sim.stepio.pyapi import PythonStepIO

    _python_loop()
    physics = PythonStepIO.physics
    calls = [0]

    def unstable(self, *args) -> None:
        physics(self, *args)
        calls[0] += 1
        if calls[0] >= int(count):
            self.world.motor_state[1][kernels.CURRENT] = float("nan")  # the joints read NaN

    PythonStepIO.physics = unstable


def _in_replication(index: str, act) -> None:
    """``act()`` in the worker of replication ``index``, at its first progress report."""
    from grounding.learner import replication

    run = replication.run_replication

    def faulty(config, lexicon, i, sink, *args, progress=None, **kwargs):
        if i == int(index):
            def progress(n, _report=progress):
                act()
        return run(config, lexicon, i, sink, *args, progress=progress, **kwargs)

    replication.run_replication = faulty


def _slow_trials(seconds: str) -> None:
    import time

    from grounding.learner import replication

    run = replication.run_replication

    def slow(config, lexicon, i, sink, *args, progress=None, **kwargs):
        def paced(n, _report=progress):
            time.sleep(float(seconds))
            if _report is not None:
                _report(n)
        return run(config, lexicon, i, sink, *args, progress=paced, **kwargs)

    replication.run_replication = slow


def _kill() -> None:
    import signal

    os.kill(os.getpid(), signal.SIGKILL)


def _raise() -> None:
    raise ZeroDivisionError("injected bug")


def _sigint_at_shutdown() -> None:
    from concurrent.futures import process

    shutdown = process.ProcessPoolExecutor.shutdown
    done = [False]

    def interrupted(self, *args, **kwargs):
        if not done[0]:
            done[0] = True
            _sigint()
        return shutdown(self, *args, **kwargs)

    process.ProcessPoolExecutor.shutdown = interrupted


def _sigint_at_teach() -> None:
    from grounding.learner import episode

    transfer = episode.Session.transfer
    done = [False]

    def interrupted(self, ctx, lr):
        if not done[0]:
            done[0] = True
            _sigint()
        return transfer(self, ctx, lr)

    episode.Session.transfer = interrupted


def _sigint_in_replay() -> None:
    from grounding.logging.rerun import scene

    send = scene.Scene.send_steps

    def interrupted(self, *args, **kwargs):
        send(self, *args, **kwargs)
        _sigint()

    scene.Scene.send_steps = interrupted


def _enospc(text: str) -> None:
    """The project's own writers (every file is created by grounding.core.files.create_new)
    create nothing under a path containing ``text``: the disk is full."""
    import errno

    from grounding.core import files

    create = files.create_new

    def full(path, *args, **kwargs):
        if text in str(path):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return create(path, *args, **kwargs)

    files.create_new = full


_SIMPLE = {"sigint-at-shutdown": _sigint_at_shutdown, "sigint-at-teach": _sigint_at_teach,
           "sigint-in-replay": _sigint_in_replay}
_WITH_ARG = {"nan-weight": _nan_weight, "nan-physics": _nan_physics, "enospc": _enospc,
             "slow-trials": _slow_trials, "kill-worker": lambda i: _in_replication(i, _kill),
             "raise-in-worker": lambda i: _in_replication(i, _raise)}

for fault in _faults:
    name, _, arg = fault.partition("@")
    if name in _SIMPLE and not arg:
        _SIMPLE[name]()
    elif name in _WITH_ARG and arg:
        _WITH_ARG[name](arg)
    else:
        raise SystemExit(f"unknown fault {fault!r} in GROUNDING_FAULTS")
