"""CDR packing of step and trial rows: layout by the XCDR1 rules, bit-exact both ways."""

import numpy as np
import pytest

from grounding.logging import cdr, schema


def random_rows(dtype: np.dtype, n: int, seed: int = 0) -> np.ndarray:
    """Every byte random, so NaN payloads, signed zeros and extreme integers all occur."""
    rng = np.random.default_rng(seed)
    return rng.integers(0, 256, n * dtype.itemsize, dtype=np.uint8).view(dtype)


def test_step_layout_follows_cdr_alignment():
    w = cdr.STEP_LAYOUT.wire
    off = {name: w.fields[name][1] - cdr.HEADER_SIZE for name in cdr.STEP_LAYOUT.names}
    assert off["step"] == 0 and off["stage"] == 4
    assert off["epoch"] == 6 and off["trial"] == 8 and off["trial_step"] == 10  # 2-aligned
    assert (off["phase"], off["word"], off["cycle"]) == (12, 13, 14)
    assert off["demonstrator_angles"] == 16  # float32 after a uint8: padded to 4
    assert off["imitator_object_pose"] == 16 + 6 * 32 + 8 + 3 * 28
    assert cdr.STEP_LAYOUT.size == 4 + 16 + 6 * 32 + 8 + 4 * 28


def test_trial_layout_follows_cdr_alignment():
    w = cdr.TRIAL_LAYOUT.wire
    off = {name: w.fields[name][1] - cdr.HEADER_SIZE for name in cdr.TRIAL_LAYOUT.names}
    assert off == {
        "stage": 0,
        "epoch": 2,
        "trial": 4,
        "word": 6,
        "phase": 7,
        "first_step": 8,
        "n_steps": 12,
        "final_posture_error": 16,
        "average_posture_error": 20,
    }


@pytest.mark.parametrize("layout", [cdr.STEP_LAYOUT, cdr.TRIAL_LAYOUT], ids=["step", "trial"])
def test_round_trip_is_bit_exact(layout):
    rows = random_rows(layout.rows, 257)
    packed = cdr.encode(rows, layout)
    assert packed.shape == (257, layout.size) and packed.dtype == np.uint8
    assert (packed[:, :4] == [0, 1, 0, 0]).all()
    back = cdr.decode(packed.tobytes(), layout)
    assert back.dtype == layout.rows
    assert back.tobytes() == rows.tobytes()


def test_padding_is_zero_so_equal_rows_give_equal_bytes():
    rows = random_rows(schema.STEP_DTYPE, 3)
    packed = cdr.encode(rows, cdr.STEP_LAYOUT)
    assert (packed[:, 4 + 15] == 0).all()  # the pad byte after `cycle`
    assert cdr.encode(rows.copy(), cdr.STEP_LAYOUT).tobytes() == packed.tobytes()


def test_scalar_row_encodes_as_one_payload():
    rows = random_rows(schema.TRIAL_DTYPE, 1)
    assert cdr.encode(rows[0], cdr.TRIAL_LAYOUT).shape == (1, cdr.TRIAL_LAYOUT.size)


def test_bad_input_is_refused():
    with pytest.raises(TypeError):
        cdr.encode(np.zeros(3, dtype=schema.TRIAL_DTYPE), cdr.STEP_LAYOUT)
    good = cdr.encode(random_rows(schema.TRIAL_DTYPE, 2), cdr.TRIAL_LAYOUT).tobytes()
    with pytest.raises(cdr.CdrError):
        cdr.decode(good[:-1], cdr.TRIAL_LAYOUT)
    with pytest.raises(cdr.CdrError):
        cdr.decode(b"\x01" + good[1:], cdr.TRIAL_LAYOUT)  # big-endian header


def test_string_round_trip():
    text = '<robot name="ünïcode"/>'
    payload = cdr.encode_string(text)
    n = len(text.encode()) + 1
    assert payload[:8] == bytes([0, 1, 0, 0]) + n.to_bytes(4, "little")
    assert payload.endswith(b"\x00")
    assert cdr.decode_string(payload) == text
    with pytest.raises(cdr.CdrError):
        cdr.decode_string(payload[:-3])
