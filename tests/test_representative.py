"""lfpid.representative: Table 6 at the seed the median rule picks, and over every seed."""
import numpy as np
import pytest

from lfpid.representative import KINDS, scenario_tables
from lfpid.robustness import episode_frame, improvement_by_seed, per_seed_mae, scenario_table

SCENARIOS = ("none", "payload")


def _records():
    """Two scenarios, five seeds of one episode: RL improves seed s by 10 s % in "none" and 10 %
    in "payload"; on seed 4 RL diverged in "payload", so that seed has no average."""
    def ep(m, ok=True):
        return [{"mae_deg": m, "mae_printed": m, "rmse_deg": m, "max_deg": m, "std_deg": 0.0, "stable": ok,
                 "per_joint_mae": [m]}]
    gain = {"none": lambda s: 0.1 * s, "payload": lambda s: 0.1}
    return [{"robot": "r", "scenario": sc, "seed": s,
             "episodes": {"Meta-LF-PID": ep(1.0), "Meta-LF-PID+RL": ep(1.0 - gain[sc](s), not (s == 4 and sc == "payload"))}}
            for sc in SCENARIOS for s in range(5)]


@pytest.fixture()
def swept():
    episodes = episode_frame(_records())
    per_seed = per_seed_mae(episodes)
    return episodes, per_seed, {"r": improvement_by_seed(per_seed, "r", SCENARIOS)}


def test_the_representative_seed_is_the_median_of_the_seeds_with_an_average(swept):
    episodes, per_seed, imp = swept
    t = scenario_tables(per_seed, imp, SCENARIOS, episodes)
    assert t.average["r"].round(6).tolist()[:4] == [5.0, 10.0, 15.0, 20.0] and np.isnan(t.average["r"][4])
    assert t.seed == {"r": 1}                       # the lower middle of four averages, never the failed seed
    assert list(t.tables) == [("r", KINDS[0]), ("r", KINDS[1])]


def test_the_tables_are_table_6_at_that_seed_and_over_every_seed(swept):
    episodes, per_seed, imp = swept
    t = scenario_tables(per_seed, imp, SCENARIOS, episodes)
    assert t.representative("r").equals(scenario_table(per_seed, "r", [1], SCENARIOS, episodes=episodes))
    every = t.all_seeds("r")
    assert every.equals(scenario_table(per_seed, "r", [0, 1, 2, 3, 4], SCENARIOS, episodes=episodes))
    assert every.loc["payload", "failed seeds"] == 1
    assert t.representative("r").loc["none", "improvement (%)"] == pytest.approx(10.0)
    assert "Meta-LF-PID+RL divergence rate" not in scenario_tables(per_seed, imp, SCENARIOS).all_seeds("r")
