"""Which verdicts survive other pipeline seeds: every seed's claims ledger of a profile, side by side.

`make seeds SEEDS="0 1 2"` builds the whole pipeline once per seed, each into
artifacts/<profile>/seed-<seed>/ (streams apart by construction, `lfpid.seeds`). This module reads
every claims.json it finds there and compares them:

- per claim, the verdict of each seed and whether it is the same for every seed. A verdict
  "inconsistent in the paper" or "below the paper's budget" is set by the paper's arithmetic or by
  the profile, the same for every seed by construction; what the measurement says beside it (the
  ledger's measured side) is compared as well;
- per numeric figure of each claim's measured value, its median and range over the seeds, and a
  95 % percentile-bootstrap interval of the median where at least CI_MIN_SEEDS seeds were built;
- the headline effects with one point per seed: the zero-shot MAE per platform (C21) and the
  RL improvement per platform and scenario (C35).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
import os
import re
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ..artifacts import read_json
from ..errors import LfpidError
from ..figstyle import styled
from .ledger import LedgerRow, read_ledger

#: Seeds below which a bootstrap interval of the median is not computed (it would span the sample).
CI_MIN_SEEDS = 5
#: Seeds below which the page says that the comparison is thin.
FEW_SEEDS = 3
#: The ledger a seed's build writes (chapter 10_claims), relative to its artifacts folder.
LEDGER = Path("claims") / "claims.json"


def seed_folders(artifacts: str | os.PathLike, profile: str) -> dict[int, Path]:
    """The artifacts folder of every pipeline seed of `profile` whose build wrote a ledger, by seed
    (ascending)."""
    found = {int(f.name[5:]): f for f in Path(artifacts, profile).glob("seed-*")
             if re.fullmatch(r"seed-\d+", f.name) and (f / LEDGER).is_file()}
    return dict(sorted(found.items()))


def ledgers(artifacts: str | os.PathLike, profile: str) -> dict[int, list[LedgerRow]]:
    """Every pipeline seed's claims ledger of `profile` under `artifacts`, by seed (ascending). An
    error if there is none: the page compares ledgers, so chapter 10 must have written one."""
    folders = seed_folders(artifacts, profile)
    if not folders:
        raise LfpidError(f"no claims ledger of profile {profile!r} under {artifacts}/{profile}/seed-*/{LEDGER}: "
                         "build the book (chapter 10_claims writes it) first")
    return {s: read_ledger(f / LEDGER) for s, f in folders.items()}


def builds(artifacts: str | os.PathLike, profile: str) -> dict[int, dict]:
    """Per seed with a ledger: the commit its last build ran at, and whether the tree was dirty
    (the build.json `lfpid.book` writes; None where there is none)."""
    out = {}
    for s, folder in seed_folders(artifacts, profile).items():
        doc = read_json(folder / "build.json") if (folder / "build.json").is_file() else {}
        out[s] = {"commit": doc.get("commit"), "dirty": doc.get("dirty")}
    return out


def seeds_table(by_seed: dict[int, list[LedgerRow]], stamps: dict[int, dict]):
    """One row per seed built: the claims in its ledger, and the commit of its last build (with
    whether the tree had uncommitted changes)."""
    import pandas as pd  # pandas: ledger_bytes (the runner's) needs none
    return pd.DataFrame({"seed": list(by_seed), "claims in its ledger": [len(r) for r in by_seed.values()],
                         "commit": [(stamps[s]["commit"] or "")[:10] for s in by_seed],
                         "uncommitted changes": [stamps[s]["dirty"] for s in by_seed]}).set_index("seed")


def coverage_text(stamps: dict[int, dict]) -> str:
    """What the page can say of the seeds built (`builds`): whether there are fewer than FEW_SEEDS,
    and whether their last builds ran at one clean commit."""
    n = len(stamps)
    if n < FEW_SEEDS:
        text = (f"Only {n} pipeline seed{'s were' if n != 1 else ' was'} built, fewer than {FEW_SEEDS}: a verdict "
                "called stable here has met few other seeds.")
    else:
        text = f"{n} pipeline seeds were built, at least the {FEW_SEEDS} this page asks for."
    commits = {(b["commit"], b["dirty"]) for b in stamps.values()}
    if len(commits) == 1 and next(iter(commits))[1] is False:
        return text + " Every seed's last build ran at the same clean commit."
    return text + (" The seeds' last builds did not all run at one clean commit (see the table): their differences "
                   "may come from the code as well as from the seed.")


def ledger_bytes(artifacts: str | os.PathLike, profile: str) -> bytes:
    """The content of every seed's ledger of `profile`, for the key of a page built from them."""
    return b"".join(f"{s}:".encode() + (folder / LEDGER).read_bytes()
                    for s, folder in seed_folders(artifacts, profile).items())


def verdict_table(by_seed: dict[int, list[LedgerRow]]):
    """Per claim (rows, in the first seed's order): what it says, each seed's verdict ("seed N"),
    each seed's measured verdict where one differs from the verdict ("seed N measured"), and
    "stable": the verdict and the measured verdict the same for every seed."""
    import pandas as pd  # pandas: ledger_bytes (the runner's) needs none
    seeds = list(by_seed)
    rows = {s: {r.id: r for r in by_seed[s]} for s in seeds}
    ids = [r.id for r in by_seed[seeds[0]]]
    out = []
    for cid in ids:
        have = [s for s in seeds if cid in rows[s]]
        verdicts = {s: rows[s][cid].verdict for s in have}
        sides = {s: rows[s][cid].earned for s in have}
        entry = {"id": cid, "what": rows[seeds[0]][cid].what}
        entry.update({f"seed {s}": verdicts.get(s, "not built") for s in seeds})
        entry.update({f"seed {s} measured": sides[s] if sides.get(s) != verdicts.get(s) else "" for s in seeds})
        entry["stable"] = len(have) == len(seeds) and len(set(verdicts.values())) == 1 and len(set(sides.values())) == 1
        out.append(entry)
    table = pd.DataFrame(out).set_index("id")
    empty = [c for c in table.columns if c.endswith(" measured") and not table[c].any()]
    return table.drop(columns=empty)


def verdict_display(verdicts):
    """`verdict_table` as the page shows it, one column per seed: each seed's measured verdict,
    where it has one, joins its verdict in the same cell ("verdict; measured: ...")."""
    out = verdicts.copy()
    for col in [c for c in verdicts.columns if c.endswith(" measured")]:
        seed_col = col[: -len(" measured")]
        out[seed_col] = [f"{v}; measured: {m}" if m else v for v, m in zip(verdicts[seed_col], verdicts[col])]
    return out.drop(columns=[c for c in verdicts.columns if c.endswith(" measured")])


def stability_counts(verdicts, first_seed: int):
    """Per verdict class of the first seed: claims, and how many of them keep their verdict and
    measured verdict on every seed (`verdict_table`'s "stable"); a "total" row last."""
    import pandas as pd  # pandas: ledger_bytes (the runner's) needs none
    col = f"seed {first_seed}"
    g = verdicts.groupby(col)["stable"]
    out = pd.DataFrame({"claims": g.size(), "stable on every seed": g.sum().astype(int)})
    out.loc["total"] = [len(verdicts), int(verdicts["stable"].sum())]
    out.index.name = "verdict (first seed)"
    return out


def figures(value, path: str = "") -> dict[str, float]:
    """The numeric leaves of a measured value (nested dicts and lists), by path ("a.b[0]"); booleans
    and strings are not figures, a non-finite number or None is NaN."""
    if isinstance(value, bool) or isinstance(value, str):
        return {}
    if value is None:
        return {path or "value": math.nan}
    if isinstance(value, (int, float)):
        return {path or "value": float(value)}
    out: dict[str, float] = {}
    if isinstance(value, dict):
        for k, v in value.items():
            out.update(figures(v, f"{path}.{k}" if path else str(k)))
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            out.update(figures(v, f"{path}[{i}]"))
    return out


def spread_table(by_seed: dict[int, list[LedgerRow]], rng: np.random.Generator, min_ci: int = CI_MIN_SEEDS):
    """Per claim and numeric figure of its measured value: the seeds that measured it (finite), the
    median, min and max over them, and a 95 % percentile-bootstrap interval of the median
    (`scipy.stats.bootstrap`, 2000 resamples from `rng`) where at least `min_ci` seeds did (NaN
    otherwise). A figure that is not finite on some seed is counted in "not finite"."""
    import pandas as pd  # pandas: ledger_bytes (the runner's) needs none
    from scipy.stats import bootstrap  # scipy.stats: only the spread table needs it
    per_claim: dict[tuple[str, str], dict[int, float]] = {}
    for s, rows in by_seed.items():
        for r in rows:
            for path, v in figures(r.measured).items():
                per_claim.setdefault((r.id, path), {})[s] = v
    out = []
    for (cid, path), values in per_claim.items():
        x = np.array([v for v in values.values() if math.isfinite(v)])
        lo = hi = math.nan
        if len(x) >= min_ci and np.ptp(x) > 0:
            ci = bootstrap((x,), np.median, n_resamples=2000, method="percentile", rng=rng).confidence_interval
            lo, hi = float(ci.low), float(ci.high)
        elif len(x) >= min_ci:
            lo = hi = float(x[0])
        med = float(np.median(x)) if len(x) else math.nan
        out.append({"id": cid, "figure": path, "seeds": len(x), "not finite": len(values) - len(x), "median": med,
                    "min": float(x.min()) if len(x) else math.nan, "max": float(x.max()) if len(x) else math.nan,
                    "relative range": float(np.ptp(x) / abs(med)) if len(x) and med != 0 else math.nan,
                    "95% CI low": lo, "95% CI high": hi})
    return pd.DataFrame(out).set_index(["id", "figure"])


def moving(spread):
    """The rows of `spread_table` whose figure differs between seeds, or is not finite on one."""
    return spread[(spread["min"] != spread["max"]) | (spread["not finite"] > 0)]


def shown(spread):
    """`spread_table` as the page prints it: the range and the interval each in one column."""
    def pair(a, b):
        return "-" if math.isnan(a) else f"{a:.3g} to {b:.3g}"
    return spread.assign(**{"range": [pair(a, b) for a, b in zip(spread["min"], spread["max"])],
                            "95% CI of the median": [pair(a, b) for a, b in zip(spread["95% CI low"],
                                                                                spread["95% CI high"])]}
                         )[["seeds", "not finite", "median", "range", "relative range", "95% CI of the median"]]


def headline(by_seed: dict[int, list[LedgerRow]]):
    """The headline effects, one row per seed and point: effect ("zero-shot MAE (deg)" from C21,
    "RL improvement (%)" from C35), platform, scenario ("" for the zero-shot MAE) and value."""
    import pandas as pd  # pandas: ledger_bytes (the runner's) needs none
    out = []
    for s, rows in by_seed.items():
        by_id = {r.id: r.measured for r in rows}
        for platform, mae in (by_id.get("C21") or {}).items():
            if mae is None or isinstance(mae, (int, float)):
                out.append({"seed": s, "effect": "zero-shot MAE (deg)", "platform": platform, "scenario": "",
                            "value": math.nan if mae is None else float(mae)})
        for platform, scenarios in (by_id.get("C35") or {}).items():
            for scenario, rec in scenarios.items():
                if isinstance(rec, dict) and "improvement_pct" in rec:     # not the budget beside them
                    v = rec["improvement_pct"]
                    out.append({"seed": s, "effect": "RL improvement (%)", "platform": platform, "scenario": scenario,
                                "value": math.nan if v is None else float(v)})
    return pd.DataFrame(out, columns=["seed", "effect", "platform", "scenario", "value"])


@styled
def headline_figure(points):
    """One panel of zero-shot MAE per platform, then one panel per platform of the RL improvement
    per scenario; each seed one marker (a non-finite value is left out and counted in the caption)."""
    rl = points[points.effect == "RL improvement (%)"]
    panels = [("zero-shot MAE (deg)", None)] + [("RL improvement (%)", p) for p in dict.fromkeys(rl.platform)]
    fig, axes = plt.subplots(1, len(panels), figsize=(4 + 3.5 * (len(panels) - 1), 3.8), squeeze=False,
                             gridspec_kw={"width_ratios": [1] + [2] * (len(panels) - 1)})
    seeds = sorted(points.seed.unique())
    markers = "osD^v<>ph*"
    for ax, (effect, platform) in zip(axes[0], panels):
        sub = points[points.effect == effect]
        sub = sub if platform is None else sub[sub.platform == platform]
        key = "platform" if platform is None else "scenario"
        labels = list(dict.fromkeys(sub[key]))
        for k, s in enumerate(seeds):
            mine = sub[sub.seed == s].set_index(key).value
            x = np.arange(len(labels)) + (k - (len(seeds) - 1) / 2) * 0.1
            ax.plot(x, [mine.get(lab, math.nan) for lab in labels], markers[k % len(markers)], label=f"seed {s}",
                    linestyle="none", markersize=6)
        ax.set_xticks(range(len(labels)), [lab.replace("_", " ") for lab in labels], rotation=0 if platform is None else 30,
                      ha="center" if platform is None else "right", fontsize=8)
        ax.set_ylabel(effect)
        ax.set_title("zero-shot, per platform" if platform is None else f"RL on {platform}, per scenario", fontsize=9)
        if platform is not None:
            ax.axhline(0.0, color="0.5", linewidth=0.8)
    axes[0][-1].legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


@dataclass(frozen=True)
class AcrossSeeds:
    """What the page across seeds found (chapter 12).

    :param n_seeds: pipeline seeds whose ledger was found; seeds those seeds, joined
    :param ci_min: seeds from which the median's bootstrap interval is computed (`CI_MIN_SEEDS`)
    :param coverage: `coverage_text` of the builds
    :param n_claims: claims of the first seed's ledger; n_stable those stable on every seed
    :param unstable_ids: the claims whose verdict depends on the seed; unstable the same joined
        ("none"); n_unstable their count
    :param n_figures: figures of the measured values; n_moving those that differ between seeds
    :param n_missing: headline points that are not finite
    """

    n_seeds: int
    seeds: str
    ci_min: int
    coverage: str
    n_claims: int
    n_stable: int
    n_unstable: int
    unstable_ids: tuple[str, ...]
    unstable: str
    n_figures: int
    n_moving: int
    n_missing: int


def across_seeds(stamps: dict[int, dict], verdicts, spread, points) -> AcrossSeeds:
    """Chapter 12's `AcrossSeeds` from `builds`, `verdict_table`, `spread_table` and `headline`."""
    unstable = verdicts.index[~verdicts.stable].tolist()
    return AcrossSeeds(n_seeds=len(stamps), seeds=", ".join(map(str, stamps)), ci_min=CI_MIN_SEEDS,
                       coverage=coverage_text(stamps), n_claims=len(verdicts), n_stable=int(verdicts.stable.sum()),
                       n_unstable=len(unstable), unstable_ids=tuple(unstable), unstable=", ".join(unstable) or "none",
                       n_figures=len(spread),
                       n_moving=len(moving(spread)), n_missing=int(points.value.isna().sum()))
