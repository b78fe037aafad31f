"""The local pool's progress: batched in the worker, and all of it reaches the parent."""

from grounding.experiment import engines


def _reporting(job: int) -> dict:
    """A task that reports a unit of progress 1000 times, as fast as it can."""
    for _ in range(1000):
        engines.report_progress(job, 1)
    return {"job": job}


def test_progress_is_batched_and_every_unit_arrives():
    got: list[int] = []
    results: dict = {}
    done = engines.run_local([(0, 0), (1, 1)], 2, lambda k, j, r: results.__setitem__(k, r),
                             _reporting, progress=got.append)
    assert done and sorted(results) == [0, 1]
    assert sum(got) == 2000
    assert len(got) < 50  # a put per report would be 2000 wake-ups of the queue's thread
