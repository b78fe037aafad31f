"""The log's step schema is the model's: a fully connected network of 12 hidden units logs
every step, and its log reads back in our reader and in readers that are not ours (mcap with
mcap-ros2-support, rerun's McapReader), each from the schema the log carries."""

import numpy as np
import pytest

from grounding.logging import schema
from grounding.logging.reader import read_log

HIDDEN = 12


@pytest.fixture(scope="module")
def log(tmp_path_factory, cli):
    out = tmp_path_factory.mktemp("full12") / "run"
    r = cli("run", "--preset", "smoke", "--set", "network.architecture=full", "--set",
            f"network.hidden_units={HIDDEN}", "--log", "steps", "--no-report", "--no-replay",
            "--quiet", "--out", str(out), timeout=300)
    assert r.returncode == 0, r.stderr
    return out / "rep-000.mcap"


def test_our_reader_reads_the_hidden_units_the_log_says(log):
    data = read_log(log)
    assert data.metadata["schema"]["hidden_units"] == str(HIDDEN)
    assert data.steps.dtype == schema.step_dtype(HIDDEN)
    assert data.steps["hidden"].shape == (len(data.steps), HIDDEN)
    # a full net's hidden units all move: none is a padding column
    assert np.all(np.ptp(data.steps["hidden"], axis=0) > 0)
    assert len(data.trials) and data.complete


def test_mcap_ros2_decodes_it_from_its_schema(log):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    ours = read_log(log).steps
    with open(log, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = [m for _, c, _, m in reader.iter_decoded_messages(topics=["/step"])]
    assert len(decoded) == len(ours)
    for i in (0, len(ours) // 2, len(ours) - 1):
        assert np.asarray(decoded[i].hidden, np.float32).tobytes() == ours["hidden"][i].tobytes()
        assert decoded[i].step == ours["step"][i]
        assert np.asarray(decoded[i].output, np.float32).tobytes() == ours["output"][i].tobytes()


def test_rerun_imports_it(log):
    from rerun.chunk import McapReader

    rows = []
    for chunk in McapReader(log, include_topic_regex=["^/step$"]).stream():
        if not chunk.is_static:
            batch = chunk.to_record_batch()
            rows.extend(batch.column(f"{schema.SCHEMA_NAME.replace('/', '.')}:message")
                        .to_pylist())
    ours = read_log(log).steps
    assert len(rows) == len(ours)
    (msg,) = rows[-1]
    assert len(msg["hidden"]) == HIDDEN
    assert np.float32(msg["hidden"][-1]) == ours["hidden"][-1, -1]
