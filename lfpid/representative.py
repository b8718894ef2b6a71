"""Table 6 of Sec 4.4.2 at the representative seed, chosen by a rule fixed in advance, and over all seeds.

The rule: per platform, the representative seed is the median seed by RL's average improvement
over the scenarios (`statistics.median_seed`); a seed that failed in a scenario has no average and
cannot be chosen. Its Table 6 (`robustness.scenario_table`) is what the paper prints, a sample of
one; the same table over every seed stands beside it.
"""
from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from .robustness import scenario_table
from .statistics import median_seed

#: The two tables of each platform: at its representative seed, and over every seed.
KINDS = ("representative seed", "all seeds")


@dataclass(frozen=True)
class ScenarioTables:
    """Table 6 of each platform, and the seeds' averages its seed was chosen by.

    :param average: per platform, each seed's mean improvement over the scenarios (%); NaN for a
        seed that failed in some scenario
    :param seed: per platform, the representative seed: the median of `average`
    :param tables: (platform, kind of `KINDS`) -> `robustness.scenario_table` over that seed or
        every seed, platform by platform
    """

    average: dict[str, pd.Series]
    seed: dict[str, int]
    tables: dict[tuple[str, str], pd.DataFrame]

    def representative(self, platform: str) -> pd.DataFrame:
        """`platform`'s Table 6 at its representative seed."""
        return self.tables[(platform, KINDS[0])]

    def all_seeds(self, platform: str) -> pd.DataFrame:
        """`platform`'s Table 6 over every seed."""
        return self.tables[(platform, KINDS[1])]


def scenario_tables(per_seed, improvement: dict[str, pd.DataFrame], scenarios: tuple[str, ...],
                    episodes=None) -> ScenarioTables:
    """Table 6 on every platform of `improvement` (platform -> `robustness.improvement_by_seed`: rows
    seeds, columns scenarios) from the paired per-seed MAE `per_seed` (`robustness.per_seed_mae`,
    of the sweep's `episodes`, whose divergence rates the tables carry when given)."""
    average = {r: imp.mean(axis=1, skipna=False) for r, imp in improvement.items()}     # NaN: failed somewhere
    seed = {r: median_seed(a.to_dict()) for r, a in average.items()}
    tables = {(r, kind): scenario_table(per_seed, r, [seed[r]] if kind == KINDS[0] else list(per_seed.columns),
                                        scenarios, episodes=episodes)
              for r in improvement for kind in KINDS}
    return ScenarioTables(average, seed, tables)
