"""The report's "What was run" table, read against the config its logs carry, parsed on its own:
each setting the value the run used.  The constructed run of tests/test_known_report_text.py
has no [imitation] table (its row shows "?"); this one has, with values of its own, and a
seed and a replication count that are not the defaults."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass

import pytest
from known_support import Plan, known_act, write_known_run
from report_reading import table
from report_support import undrawn_report


@dataclass(frozen=True)
class FullPlan(Plan):
    def config_toml(self) -> str:
        return super().config_toml() + "\n[imitation]\nalpha = 0.25\nbeta = 0.75\n"


PLAN = FullPlan(replications=2, seed=7, rehearse_in_hg2=False)


@pytest.fixture(scope="module")
def settings(tmp_path_factory):
    """(the table's value per setting, the config the logs carry, parsed with tomllib)."""
    run = write_known_run(tmp_path_factory.mktemp("config-table") / "run", PLAN, known_act)
    out = undrawn_report(run)
    rows = table((out / "report.md").read_text(), "setting")
    return {k: r["value"] for k, r in rows.items()}, tomllib.loads(PLAN.config_toml())


def test_each_setting_is_the_runs_own(settings):
    shown, config = settings
    cur, imit, net = config["curriculum"], config["imitation"], config["network"]
    assert shown["seed"] == str(config["seed"]) == "7"
    assert shown["replications (config)"] == str(config["replications"]) == "2"
    assert shown["steps per action"] == str(cur["steps_per_action"])
    assert shown["learning rate BG / HG"] == (f"{cur['bg_learning_rate']} / "
                                              f"{cur['hg_learning_rate']}")
    assert shown["imitation α, β"] == f"{imit['alpha']}, {imit['beta']}" == "0.25, 0.75"
    assert shown["HG2 rehearses BG and HG1"] == str(cur["rehearse_in_hg2"]).lower() == "false"
    assert shown["grounding transfer"] == cur["transfer"]
    assert shown["architecture"] == (f"{net['architecture']} ({net['hidden_units']} hidden "
                                     f"units, modules of {net['module_size']})")
    assert shown["success tolerance"] == f"{config['scoring']['success_tolerance']} rad"
    assert "?" not in "".join(shown.values())
