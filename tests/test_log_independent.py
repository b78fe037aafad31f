"""Readers that are not ours decode the log: mcap + mcap-ros2-support, and rerun's importer."""

import math

import numpy as np
import pytest
from fake_logs import FAKE_URDF, block_times, write_fake_log

from grounding.logging import schema

N_TRIALS = 30


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    path = tmp_path_factory.mktemp("log") / "run.mcap"
    steps, trials = write_fake_log(path, N_TRIALS, chunk_size=100_000)
    return path, steps, trials


def _same(decoded, expected, field: schema.Field) -> bool:
    value = getattr(decoded, field.name)
    want = expected[field.name]
    if field.count == 1:
        if field.ros_type == "float32":
            return np.float32(value).tobytes() == want.tobytes()
        return int(value) == int(want)
    got = np.asarray(value, dtype=want.dtype)
    return got.shape == want.shape and got.tobytes() == want.tobytes()


def test_mcap_ros2_decodes_every_field(log):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path, steps, trials = log
    seen = {"/step": 0, "/trial": 0, "/robot_description": 0}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert {c.topic for c in summary.channels.values()} == set(seen)
        assert summary.statistics.message_count == len(steps) + len(trials) + 1
        for _, channel, message, decoded in reader.iter_decoded_messages():
            i = seen[channel.topic]
            seen[channel.topic] += 1
            if channel.topic == "/step":
                assert message.log_time == block_times(steps[i : i + 1])[0]
                for field in schema.STEP_FIELDS:
                    assert _same(decoded, steps[i], field), (i, field.name)
            elif channel.topic == "/trial":
                for field in schema.TRIAL_FIELDS:
                    assert _same(decoded, trials[i], field), (i, field.name)
            else:
                assert decoded.data == FAKE_URDF
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert seen == {"/step": len(steps), "/trial": len(trials), "/robot_description": 1}
    assert metadata["schema"]["version"] == str(schema.SCHEMA_VERSION)
    assert metadata["run"] == {"seed": "0"}


def test_rerun_mcap_reader_imports_it(log):
    from rerun.chunk import McapReader

    path, steps, trials = log
    reader = McapReader(path)
    info = reader.info()
    channels = {c.topic: c for c in info.channels}
    assert set(channels) == {"/step", "/trial", "/robot_description"}
    assert channels["/step"].schema.name == schema.SCHEMA_NAME
    assert channels["/step"].message_count == len(steps)
    assert channels["/trial"].message_count == len(trials)

    rows = []
    for chunk in McapReader(path, include_topic_regex=["^/step$"]).stream():
        if chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        rows.extend(batch.column(f"{schema.SCHEMA_NAME.replace('/', '.')}:message").to_pylist())
    assert len(rows) == len(steps)
    for i in (0, 1, len(steps) // 2, len(steps) - 1):
        (msg,) = rows[i]
        assert msg["step"] == steps["step"][i] and msg["word"] == steps["word"][i]
        assert msg["posture_error"] == pytest.approx(float(steps["posture_error"][i]))
        target = msg["target"]
        assert all(
            (math.isnan(a) and math.isnan(b)) or a == b
            for a, b in zip(target, steps["target"][i].tolist(), strict=True)
        )
