"""What a run says while the user waits: no phase passes without a word.

Three waits used to pass in silence, or with a wrong estimate:

- the first run after an install compiles the kernels (numba) in each worker before the first
  step, so a bar that counts from its creation sat at 0 % with an ETA of hours.
  ``uncompiled_kernels`` looks in numba's cache, before the workers start, whether that will
  happen, so the run can say so; and ``TrainingBar`` counts time from the first step done,
  so its rate and ETA are the training's own;
- the report and the replay after the training: ``Phase`` bars that say what is being drawn
  or sent, and how far along it is.

The cache is numba's own: a kernel's compiled code is kept beside its source file, in
``__pycache__`` (for an editable install, in the checkout), or in ``NUMBA_CACHE_DIR`` if that
is set, and it stays valid until the source file changes.
"""

from __future__ import annotations

import sys
from typing import TextIO


def uncompiled_kernels() -> list[str]:
    """The cached numba kernels of the modules imported so far whose cache has no valid entry
    (missing, or older than their source): the ones the next run will compile.  Kernels whose
    cache cannot be read are counted as compiled: this is only what the run says."""
    try:
        from numba.core.caching import FunctionCache
        from numba.core.dispatcher import Dispatcher
    except ImportError:  # numba moved its internals: say nothing rather than fail
        return []
    out = []
    for name, module in list(sys.modules.items()):
        if not name.startswith("grounding.") or module is None:
            continue
        for attr, value in list(vars(module).items()):
            if not isinstance(value, Dispatcher) or value.__module__ != name:
                continue
            cache = getattr(value, "_cache", None)
            if not isinstance(cache, FunctionCache):
                continue
            try:
                fresh = bool(cache._cache_file._load_index())
            except Exception:  # a cache numba itself would ignore or rebuild
                fresh = True
            if not fresh:
                out.append(f"{name}.{attr}")
    return out


def compile_notice(jobs: int) -> str:
    where = "each worker" if jobs > 1 else "the worker"
    return (f"compiling kernels in {where}: the first run after an install (or a change of "
            "the code) compiles them once, and the next runs load them from numba's cache")


class TrainingBar:
    """The training's progress bar.  Until the first step is done it says what the run waits
    for (starting the workers, or compiling); from then on its clock starts, so that its rate
    and ETA are those of the training, not of the compile before it."""

    def __init__(self, total: int, show: bool, desc: str, waiting: str,
                 file: TextIO = sys.stderr):
        from tqdm import tqdm

        self.desc = desc
        self._bar = tqdm(total=total, unit="step", unit_scale=True, disable=not show,
                         file=file, desc=f"{desc}: {waiting}", smoothing=0.1)
        self._started = False

    def update(self, n: int) -> None:
        if not self._started:
            self._started = True
            self._bar.set_description_str(self.desc, refresh=False)
            self._bar.reset(total=self._bar.total)  # the clock starts at the first steps
        self._bar.update(n)

    def write(self, text: str, file: TextIO = sys.stderr) -> None:
        self._bar.write(text, file)

    def close(self) -> None:
        self._bar.close()


class Phase:
    """A bar for one phase after the training (writing the report, the replay), shown from
    the moment the phase begins: what it does, how far along (once its size is known), and,
    left on screen at the end, how long it took."""

    def __init__(self, what: str, show: bool, unit: str = "part", file: TextIO = sys.stderr):
        self.what, self.show, self.unit, self.file = what, show, unit, file
        self._bar = None

    def __enter__(self) -> Phase:
        if self.show:
            from tqdm import tqdm

            self._bar = tqdm(total=None, unit=self.unit, file=self.file,
                             desc=self.what, dynamic_ncols=True, unit_scale=self.unit == "step")
        return self

    def parts(self, done: int, total: int, now: str = "") -> None:
        """``done`` of ``total`` parts, ``now`` the part being done."""
        if self._bar is None:
            return
        if self._bar.total != total:
            self._bar.total = total
        self._bar.set_postfix_str(now, refresh=False)
        self._bar.update(done - self._bar.n)

    def __exit__(self, kind, error, tb) -> None:
        if self._bar is not None:
            if kind is None:
                self._bar.set_postfix_str("done", refresh=False)
            self._bar.close()

