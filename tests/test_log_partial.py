"""An episode view reads only the chunks its episode needs (logging/partial.py): the head, the
summary, the robot's chunk, the trial chunks and the step chunks its stage and epoch lie in,
and gives the episode a whole read gives."""

import numpy as np
import pytest
from fake_runs import FakeRun, write_fake_replication

from grounding.logging import partial, select
from grounding.logging.chunks import LogChunks, ScanStats
from grounding.logging.reader import read_log


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    path = tmp_path_factory.mktemp("partial") / "rep-000.mcap"
    write_fake_replication(path, FakeRun(5, 10, 15, 50, replications=1), 0)
    return path


def chunks_of(path) -> dict[str, int]:
    """How many chunks each topic has."""
    with LogChunks(path, ScanStats()) as log:
        topics = {log.channel("/step"): "/step", log.channel("/trial"): "/trial"}
        return {t: sum(1 for c in log.chunks if c.channels == {cid}) for cid, t in topics.items()}


def step_chunks_holding(path, rows: np.ndarray) -> int:
    """The step chunks a whole read finds any of ``rows`` (step numbers) in."""
    with LogChunks(path, ScanStats()) as log:
        walker, n = log.walk, 0
        for ref in log.chunks:
            if ref.channels == {log.channel("/step")}:
                walker.step_rows = []
                walker.rows_of(log.read(ref))
                n += bool(np.isin(walker.step_rows[0]["step"], rows).any())
        return n


@pytest.mark.parametrize("choice", [{"word": "GRAB"}, {"stage": "HG1", "epoch": 3},
                                    {"stage": "BG", "epoch": "last", "word": "CLOSE_LEFT_ARM"}])
@pytest.mark.parametrize("verify", [True, False])
def test_an_episode_reads_only_the_chunks_it_needs(log, monkeypatch, choice, verify):
    whole = select.choose(read_log(log), **choice)
    stats = ScanStats()
    monkeypatch.setattr(partial, "ScanStats", lambda: stats)
    episode = select.choose(log, verify=verify, **choice)
    assert episode.label == whole.label
    assert episode.log.steps[episode.shown].tobytes() == whole.log.steps[whole.shown].tobytes()
    assert (episode.log.step_log_time_ns[episode.shown]
            == whole.log.step_log_time_ns[whole.shown]).all()
    assert episode.log.trials.tobytes() == whole.log.trials.tobytes()
    assert episode.log.urdf == whole.log.urdf and episode.log.words == whole.log.words

    counts = chunks_of(log)
    needed = step_chunks_holding(log, whole.log.steps["step"][whole.selected])
    assert counts["/step"] > 5 * needed
    # the robot's chunk, every trial chunk, the step chunks the episode's stage and epoch
    # lie in (a neighbour at most, where the bisection's bounds fall between two chunks)
    step_chunks = stats.chunks_read - 1 - counts["/trial"]
    assert needed <= step_chunks <= needed + 1
    assert stats.bytes_checked == (log.stat().st_size if verify else 0)
    assert stats.bytes_read < log.stat().st_size / 4


def test_what_a_log_has_not_is_said_as_a_whole_read_says_it(log):
    from grounding.logging.errors import ReplaySelectionError

    for choice in ({"stage": "HG9"}, {"stage": "HG1", "epoch": 99}, {"word": "NOWORD"},
                   {"stage": "BG", "epoch": "soon"}):
        with pytest.raises(ReplaySelectionError) as whole:
            select.choose(read_log(log), **choice)
        with pytest.raises(ReplaySelectionError) as part:
            select.choose(log, **choice)
        assert str(part.value).replace(str(log), "LOG") == \
            str(whole.value).replace(str(log), "LOG")
