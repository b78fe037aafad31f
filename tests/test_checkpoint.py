"""A checkpoint restores the imitator exactly: weights and outputs bit for bit."""

import numpy as np
import pytest

from grounding.config.experiment import config_from_toml, load_config, to_toml
from grounding.core.runfolder import RunFolder
from grounding.experiment.runner import Job, replicate
from grounding.learner.checkpoint import Checkpoint, CheckpointError
from grounding.learner.curriculum import load_lexicon
from grounding.learner.lexicon import Lexicon
from grounding.learner.network import Network
from grounding.learner.replication import run_replication

FIELDS = ("w_in", "b_hidden", "w_out", "b_out", "mask")
RECURRENT = ("w_context", "w_proprio")


def _trained(architecture: str) -> tuple[Network, np.random.Generator]:
    rng = np.random.default_rng(7)
    net = Network.initial(rng, architecture=architecture, n_proprio=8)
    for _ in range(300):  # weights far from their float32-representable initial values
        unit = int(rng.integers(26))
        h, o = net.forward(unit)
        net.backward(unit, h, o, list(rng.uniform(-1, 1, 8)), 0.05)
    return net, rng


def _same_network(a: Network, b: Network) -> None:
    wa, wb = a.weights(), b.weights()
    assert wa.recurrent == wb.recurrent
    for name in FIELDS + (RECURRENT if wa.recurrent else ()):
        x, y = getattr(wa, name), getattr(wb, name)
        assert x.dtype == y.dtype == np.float64 and x.shape == y.shape
        assert x.tobytes() == y.tobytes(), name
    for unit in range(a.n_in):
        ha, oa = a.forward(unit)
        hb, ob = b.forward(unit)
        assert np.array(ha).tobytes() == np.array(hb).tobytes()
        assert np.array(oa).tobytes() == np.array(ob).tobytes()


@pytest.mark.parametrize("architecture", ["modular", "full", "recurrent"])
def test_save_and_load_restore_weights_and_outputs_bit_for_bit(tmp_path, architecture):
    net, rng = _trained(architecture)
    lexicon = Lexicon.load()
    lexicon.define(lexicon.parse("WAVE is ARMS_UP and MOVE_BACKWARD"))
    config = load_config(overrides={"seed": 3, "network": {
        "architecture": architecture, "proprioception": architecture == "recurrent"}})
    cp = Checkpoint(net, lexicon, to_toml(config), rng.bit_generator.state, "HG1", 2, 12345,
                    step=4321, taught=["CLOSE_LEFT_ARM", "WAVE"])
    back = Checkpoint.load(cp.save(tmp_path / "cp.npz"))

    _same_network(net, back.network)
    assert back.lexicon.to_toml() == lexicon.to_toml()
    assert back.lexicon.words["WAVE"].level == 2 and back.lexicon.words["WAVE"].unit == 16
    assert config_from_toml(back.config_toml) == config
    assert (back.stage, back.replication, back.replication_seed, back.step) == ("HG1", 2, 12345,
                                                                                4321)
    assert back.taught == ["CLOSE_LEFT_ARM", "WAVE"]
    assert back.rng().random(5).tolist() == rng.random(5).tolist()

    # and both copies go on learning identically
    for a in (net, back.network):
        h, o = a.forward(16)
        a.backward(16, h, o, [0.5] * 8, 0.01)
    _same_network(net, back.network)


def test_the_runner_checkpoint_is_the_network_the_run_ended_with(tmp_path):
    config = load_config(preset="smoke", overrides={"seed": 5})
    lexicon = load_lexicon(config)
    replicate(Job(config, lexicon.to_toml(), 0, str(tmp_path), "off"))
    stages = [s for s in ("BG", "HG1", "HG2", "TEST")
              if RunFolder(tmp_path).checkpoint(0, s).exists()]
    assert stages == ["BG", "HG1", "HG2", "TEST"]

    _, network = run_replication(config, load_lexicon(config), 0)
    back = Checkpoint.load(RunFolder(tmp_path).checkpoint(0, "TEST"))
    _same_network(network, back.network)
    # the runner leaves these to the curriculum (curriculum.steps_through, operator.taught_through)
    assert back.step is None and back.taught is None


def test_a_file_that_is_not_a_checkpoint_is_one_clear_error(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_text("not a checkpoint")
    with pytest.raises(CheckpointError, match="not a grounding checkpoint"):
        Checkpoint.load(bad)
