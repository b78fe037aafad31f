"""Loaded at start-up by the processes a test starts during the mutation run's stats run only
(tests/mutation_plugin.py puts this folder on PYTHONPATH then): the CLI, and the pool workers
it spawns.

mutmut credits a function to a test when the test calls it, but it only hears of calls made in
its own process.  Here every mutated function a subprocess calls is written, once, to a file of
its own in MUTATION_HITS as soon as it is first called (a pool worker ends with os._exit, so
nothing could be written at exit); the plugin reads the files when the test ends.
"""

import os

if os.environ.get("MUTANT_UNDER_TEST") == "stats" and os.environ.get("MUTATION_HITS"):
    from mutmut.mutation import trampoline

    _path = os.path.join(os.environ["MUTATION_HITS"], f"{os.getpid()}.hits")
    _seen: set[str] = set()

    def _record(name: str, caller: str | None = None) -> None:
        if name not in _seen:
            _seen.add(name)
            with open(_path, "a") as f:
                f.write(name + "\n")

    trampoline.record_trampoline_hit = _record
