"""Chapter 11: what transfer to robots no training saw found."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import worth
from ...robots import EFFORT_MARGIN
from ...stability import BACKOFF, MAX_BACKOFFS
from ...synthesis import RANGES, WIDE_RANGES
from ...transfer import TUNED, Choice
from ..claims import paper

#: The columns of chapter 11's zoo table that flag a URDF quirk.
QUIRKS = ("mimic", "massless frames", "point masses")


@dataclass(frozen=True)
class BeyondFindings:
    """Chapter 11's findings: the test zoo's make-up against the paper's ranges; the network the
    validation zoo chose; how each controller fared through the stability check on the test
    robots; the median ratio to DE; the goals met; what a warm-started search saves; and what the
    check and the searches cost."""

    zoo_size: int
    zoo_friction: float
    zoo_damping: float
    zoo_fallback: int
    zoo_quirky: int
    zoo_kinds: str
    effort_margin: float
    paper_friction: float
    paper_damping: float
    wide_friction: float
    wide_damping: float
    val_size: int
    shipped_model: str
    shipped_ratio: float
    shipped_failed: int
    n_robots: int
    n_zoo: int
    meta_stable: int
    meta_refused: int
    meta_diverged: int
    wide_stable: int
    pid_stable: int
    fuzzy_stable: int
    zn_stable: int
    de_stable: int
    backoff: float
    max_backoffs: int
    n_infeasible: int
    meta_median_ratio: float
    wide_median_ratio: float
    pid_median_ratio: float
    n_misses: int
    n_goals: int
    goals_met: int
    wide_goals_met: int
    curve_robots: int
    curve_evals: int
    paper_evals: int
    reach: float
    curve_refs: int
    zero_median_score: float
    warm_saved: float
    warm_reached: int
    pid_saved: float
    pid_reached: int
    check_median: float
    check_max: float
    de_seconds: float
    paper_de_min: str


def beyond_findings(zoo, choice: Choice, val_size: int, rows: int, zoo_rows: int, rates: dict[str, dict], wide: str,
                    infeasible: int, medians: dict[str, float], misses: int, goals: int, goals_met: dict[str, int],
                    curves: dict, curve_robots: int, curve_evals: int, paper_evals: int, zero_score,
                    check_seconds) -> BeyondFindings:
    """Chapter 11's `BeyondFindings`.

    zoo: the test zoo's table (kind, friction max, damping max, "effort 0 / absent" and the
    `QUIRKS` columns); choice: `transfer.choose` on `val_size` validation robots; rows / zoo_rows:
    the robots studied and the zoo's among them; rates: `transfer.stability_rates`; wide: the
    widened network's name; infeasible / misses: the robots that cannot do the task and those
    where zero-shot misses a goal; medians: each controller's median ratio to DE; goals_met: how
    many of the `goals` TUNED and `wide` meet; curves: `worth.summary` of `curve_robots` searches of
    `curve_evals` evaluations; zero_score: the zero-shot score over DE's per curve robot;
    check_seconds: the stability check's wall time per robot."""
    warm, pid_start, scratch = worth.STARTS
    check = np.asarray(check_seconds, float)
    return BeyondFindings(
        zoo_size=len(zoo), zoo_friction=float(zoo["friction max"].max()), zoo_damping=float(zoo["damping max"].max()),
        zoo_fallback=int((zoo["effort 0 / absent"] > 0).sum()),
        zoo_quirky=int((zoo[list(QUIRKS)].sum(axis=1) > 0).sum()),
        zoo_kinds=", ".join(f"{n} {k}" for k, n in zoo["kind"].value_counts().items()),
        effort_margin=EFFORT_MARGIN, paper_friction=RANGES["friction"][1], paper_damping=RANGES["damping"][1],
        wide_friction=WIDE_RANGES["friction"][1], wide_damping=WIDE_RANGES["damping"][1],
        val_size=int(val_size), shipped_model=choice.model, shipped_ratio=choice.median_ratio[choice.model],
        shipped_failed=choice.failed[choice.model], n_robots=int(rows), n_zoo=int(zoo_rows),
        meta_stable=rates[TUNED]["stable robots"], meta_refused=rates[TUNED]["refused"],
        meta_diverged=rates[TUNED]["diverged runs"], wide_stable=rates[wide]["stable robots"],
        pid_stable=rates["default PID"]["stable robots"], fuzzy_stable=rates["manual fuzzy-PID"]["stable robots"],
        zn_stable=rates["Z-N"]["stable robots"], de_stable=rates["DE"]["stable robots"],
        backoff=BACKOFF, max_backoffs=MAX_BACKOFFS, n_infeasible=int(infeasible),
        meta_median_ratio=medians[TUNED], wide_median_ratio=medians[wide], pid_median_ratio=medians["default PID"],
        n_misses=int(misses), n_goals=int(goals), goals_met=int(goals_met[TUNED]), wide_goals_met=int(goals_met[wide]),
        curve_robots=int(curve_robots), curve_evals=int(curve_evals), paper_evals=int(paper_evals), reach=worth.REACH,
        curve_refs=worth.CURVE_REFERENCES, zero_median_score=float(np.nanmedian(zero_score)),
        warm_saved=curves[warm]["median saved"], warm_reached=curves[warm]["reached"],
        pid_saved=curves[pid_start]["median saved"], pid_reached=curves[pid_start]["reached"],
        check_median=float(np.median(check)), check_max=float(check.max()), de_seconds=curves["seconds"][scratch],
        paper_de_min="-".join(f"{m:g}" for m in paper("C38")["de_minutes"]))
