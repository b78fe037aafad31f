"""Arrow/polars views of a log keep every value and its type."""

import numpy as np
import polars as pl
import pyarrow as pa
from fake_logs import write_fake_log

from grounding.logging.reader import read_log
from grounding.logging.tables import steps_arrow, trials_arrow


def test_steps_and_trials_as_arrow_and_polars(tmp_path):
    path = tmp_path / "run.mcap"
    steps, trials = write_fake_log(path, 12, noise=True)
    log = read_log(path)
    table = steps_arrow(log)
    assert table.num_rows == len(steps)
    assert table.schema.field("output").type == pa.list_(pa.float32(), 8)
    assert table.schema.field("imitator_base_pose").type == pa.list_(pa.float32(), 7)
    assert table.schema.field("stage").type == pa.uint8()
    assert b"comment" in table.schema.field("word").metadata
    out = table.column("output").combine_chunks().flatten().to_numpy().reshape(-1, 8)
    assert out.tobytes() == steps["output"].tobytes()
    assert (table.column("log_time_ns").to_numpy() == log.step_log_time_ns).all()

    frame = pl.from_arrow(table)
    assert frame.height == len(steps)
    assert frame["step"].to_numpy().tolist() == steps["step"].tolist()
    assert isinstance(frame.schema["hidden"], pl.Array)

    t = trials_arrow(log)
    assert t.column("average_posture_error").to_numpy().tobytes() == (
        trials["average_posture_error"].tobytes()
    )
    assert np.array_equal(t.column("log_time_ns").to_numpy(), log.trial_log_time_ns)
