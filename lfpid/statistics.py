"""Statistics: the controllability filter, KS tests and PCA retention of the dataset (Sec 3.3.1,
App B.3-B.4), and the across-seed statistics of the robustness sweep (Sec 4.4.2, 6.2.3): bootstrap
intervals, the interquartile mean with rliable's stratified bootstrap, the paired effect of a
change over seeds that counts the failed ones, and the ceiling rule.

Every resampling draws from a `numpy.random.Generator` the caller passes in, never global state.
"""
from __future__ import annotations

import numpy as np
from scipy.stats import bootstrap, ks_2samp, rankdata, spearmanr, trim_mean, wilcoxon

from .errors import LfpidError

#: Factors compared pre vs post filter by the KS test (App B.3).
KS_FACTORS = ("mass", "inertia", "friction")


def below_threshold(rmse: float, unit: str, threshold_deg: float, where: str) -> bool:
    """A label's error (`rmse` in `unit`) under the controllability threshold of Sec 3.3.3, an
    angle: a label in mm (a robot without a revolute joint) has no reading of it, and is refused."""
    if unit != "deg":
        raise LfpidError(f"{where}: its label error is in {unit}; the controllability threshold "
                         f"({threshold_deg:g} deg) applies to revolute joints only")
    return bool(rmse < threshold_deg)


def controllability_filter(records: list[dict], threshold_deg: float, min_per_robot: int) -> list[dict]:
    """Mark each record (with `id`, `base`, `rmse` and `rmse_unit`) `kept` if its label error is
    below the threshold (`below_threshold`).

    The paper's minimum-per-robot rule: a robot left with fewer than `min_per_robot` kept variants
    gets its best rejected ones back, marked `kept_by_minimum`, so that the count can be reported.
    """
    out = [dict(r, kept=below_threshold(r["rmse"], r["rmse_unit"], threshold_deg, r.get("id", r["base"])),
                kept_by_minimum=False) for r in records]
    for base in sorted({r["base"] for r in out}):
        mine = sorted((r for r in out if r["base"] == base), key=lambda r: r["rmse"])
        missing = min_per_robot - sum(r["kept"] for r in mine)
        for r in (r for r in mine if not r["kept"]):
            if missing <= 0:
                break
            r["kept"] = r["kept_by_minimum"] = True
            missing -= 1
    return out


def filter_counts(filtered: list[dict]) -> dict[str, dict[str, int]]:
    """Per base robot (in order of appearance): generated, kept below the threshold, kept by the
    minimum rule, and kept, from `controllability_filter`'s records."""
    out: dict[str, dict[str, int]] = {}
    for r in filtered:
        c = out.setdefault(r["base"], {"generated": 0, "below threshold": 0, "kept by the minimum rule": 0, "kept": 0})
        c["generated"] += 1
        c["below threshold"] += r["kept"] and not r["kept_by_minimum"]
        c["kept by the minimum rule"] += r["kept_by_minimum"]
        c["kept"] += r["kept"]
    return out


def ks_tests(pre: list[dict], post: list[dict], factors: tuple[str, ...] = KS_FACTORS) -> dict:
    """Two-sample KS statistic D and p-value of each factor, pre vs post filter."""
    out = {}
    for f in factors:
        res = ks_2samp([r["factors"][f] for r in pre], [r["factors"][f] for r in post])
        out[f] = {"D": float(res.statistic), "p": float(res.pvalue)}
    return out


def pca_retention(pre: np.ndarray, post: np.ndarray, k: int = 8) -> dict:
    """App B.4: standardise with the pre-filter mean/std, fit PCA on pre, project post onto the same
    first k components, and report the ratio of their variances (1.0 = all diversity retained).

    Constant features (std 0) carry no variance and are left at 0 after standardising.
    """
    mu, sd = pre.mean(0), pre.std(0)
    sd = np.where(sd > 0, sd, 1.0)
    zp, zq = (pre - mu) / sd, (post - mu) / sd
    cov = np.cov(zp, rowvar=False)
    w, v = np.linalg.eigh(cov)
    order = np.argsort(w)[::-1]
    w, v = w[order], v[:, order]
    var_pre = float(np.var(zp @ v[:, :k], axis=0, ddof=1).sum())
    var_post = float(np.var(zq @ v[:, :k], axis=0, ddof=1).sum()) if len(post) > 1 else 0.0
    return {"explained_pre": float(w[:k].sum() / max(w.sum(), 1e-300)), "retention": var_post / max(var_pre, 1e-300),
            "components": v[:, :k], "mean": mu, "std": sd}


def error_distribution(errors) -> dict:
    """Mean, std, min and max of the label errors (deg)."""
    e = np.asarray(errors, float)
    if e.size == 0:
        return {"mean": float("nan"), "std": float("nan"), "min": float("nan"), "max": float("nan")}
    return {"mean": float(e.mean()), "std": float(e.std(ddof=1)) if e.size > 1 else 0.0,
            "min": float(e.min()), "max": float(e.max())}


def factor_moments(records: list[dict], factors: tuple[str, ...] = KS_FACTORS) -> dict[str, list[float]]:
    """[mean, std (ddof 1)] of each perturbation factor over `records` (Sec 3.3.1's pre/post figures)."""
    out = {}
    for f in factors:
        x = np.array([r["factors"][f] for r in records], float)
        out[f] = [float(x.mean()), float(x.std(ddof=1))]
    return out


def bootstrap_ci(values, rng: np.random.Generator, resamples: int = 2000, level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of `values` (one per seed), by `scipy.stats.bootstrap`.
    Non-finite values are dropped (the caller counts them); fewer than 2 values give NaNs."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size < 2 or np.all(v == v[0]):
        return (float("nan"), float("nan")) if v.size < 2 else (float(v[0]), float(v[0]))
    res = bootstrap((v,), np.mean, n_resamples=resamples, confidence_level=level, method="percentile", rng=rng)
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def iqm(values) -> float:
    """Interquartile mean of `values` (any shape, flattened): the mean of the middle half, a quarter
    cut from each end (`scipy.stats.trim_mean` at 0.25, as rliable's IQM). Robust to a few outlying
    seeds where the mean is not, and less noisy than the median. Non-finite values are dropped (the
    caller counts them); no value gives NaN."""
    v = np.asarray(values, float).ravel()
    v = v[np.isfinite(v)]
    return float(trim_mean(v, 0.25)) if v.size else float("nan")


def iqm_ci(values, rng: np.random.Generator, strata=None, resamples: int = 2000,
           level: float = 0.95) -> tuple[float, float]:
    """Percentile interval of the IQM by a stratified bootstrap (rliable's): each resample draws,
    within every stratum, as many runs as it holds, with replacement, so that each stratum (a
    scenario, a task) keeps its weight.

    Parameters
    ----------
    values
        One figure per run (n,); non-finite ones are dropped with their stratum label.
    rng
        The generator every resample is drawn from.
    strata
        A label per value (n,), or None: one stratum.
    resamples, level
        Bootstrap resamples and the interval's confidence level.

    Returns
    -------
    (lo, hi), NaNs with fewer than 2 finite values.
    """
    v = np.asarray(values, float).ravel()
    labels = np.zeros(v.size, int) if strata is None else np.asarray(strata).ravel()
    ok = np.isfinite(v)
    v, labels = v[ok], labels[ok]
    if v.size < 2:
        return float("nan"), float("nan")
    groups = [v[labels == s] for s in np.unique(labels)]
    draws = np.concatenate([g[rng.integers(0, g.size, (resamples, g.size))] for g in groups], axis=1)
    stats = trim_mean(draws, 0.25, axis=1)
    tail = 50 * (1 - level)
    return float(np.percentile(stats, tail)), float(np.percentile(stats, 100 - tail))


#: The keys of `paired_effect`.
EFFECT_KEYS = ("pairs", "diverged_before", "diverged_after", "improvement_pct", "ci", "p_value")


def paired_effect(before, after, rng: np.random.Generator | None, level: float = 0.95) -> dict:
    """The effect of a change on per-seed errors (lower is better), paired by seed.

    Parameters
    ----------
    before, after
        One error per seed (n,), the same seeds in the same order; NaN where that side of the seed
        failed (diverged).
    rng
        The bootstrap's generator; None gives no interval.
    level
        Confidence level of the interval.

    Returns
    -------
    dict
        pairs: seeds where both sides are finite; diverged_before / diverged_after: seeds where
        that side is not; improvement_pct: the mean over the pairs of 100 (b - a) / b; ci: [lo, hi],
        the percentile bootstrap interval of that mean ([nan, nan] with fewer than 2 pairs);
        p_value: the Wilcoxon signed-rank test of those improvements against 0 (nan when every
        improvement is 0 or with fewer than 2 pairs).
    """
    b, a = np.asarray(before, float), np.asarray(after, float)
    ok = np.isfinite(b) & np.isfinite(a)
    rel = 100 * (b[ok] - a[ok]) / b[ok]
    ci = bootstrap_ci(rel, rng, level=level) if rng is not None else (float("nan"), float("nan"))
    p = float(wilcoxon(rel).pvalue) if rel.size >= 2 and np.any(rel != 0) else float("nan")
    return {"pairs": int(ok.sum()), "diverged_before": int((~np.isfinite(b)).sum()),
            "diverged_after": int((~np.isfinite(a)).sum()),
            "improvement_pct": float(rel.mean()) if rel.size else float("nan"), "ci": list(ci), "p_value": p}


def wilcoxon_floor(n: int) -> float:
    """The smallest two-sided p-value the exact Wilcoxon signed-rank test can give on `n` pairs
    (every difference of one sign): 2 / 2**n, whatever the effect."""
    return 2.0 ** (1 - n)


def coefficient_of_variation(x) -> float:
    """Standard deviation over mean of the per-joint errors `x` (the ceiling analysis of Sec 6.2.3)."""
    x = np.asarray(x, float)
    return float(x.std() / x.mean())


def median_seed(scores: dict[int, float]) -> int:
    """The representative seed, fixed in advance: the seed whose score is the median (the lower
    middle one for an even count), never the one that looks best."""
    order = sorted((v, k) for k, v in scores.items() if np.isfinite(v))
    return order[(len(order) - 1) // 2][1]


#: The ceiling rule's CV bands (Sec 6.2.3): heterogeneous above 0.4, uniform below 0.2.
CV_HIGH, CV_LOW = 0.4, 0.2
CV_BANDS = (f"< {CV_LOW}", f"{CV_LOW}-{CV_HIGH}", f"> {CV_HIGH}")


def cv_band(cv: float) -> str | None:
    """The ceiling rule's band of a CV (`CV_BANDS`): uniform below CV_LOW, heterogeneous above CV_HIGH;
    None for a NaN CV (a point without figures belongs to no band)."""
    if not np.isfinite(cv):
        return None
    return CV_BANDS[0] if cv < CV_LOW else CV_BANDS[2] if cv > CV_HIGH else CV_BANDS[1]


def spearman_ci(x, y, rng: np.random.Generator, resamples: int = 2000, level: float = 0.95) -> list[float]:
    """Percentile bootstrap interval of Spearman's rho between the points (x_i, y_i), resampling the
    points as pairs. Spearman's rho is Pearson's on the (tie-averaged) ranks; a resample whose x or
    y is constant has no rho and is left out. Returns [lo, hi]; [nan, nan] with fewer than 4 points."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size < 4:
        return [float("nan"), float("nan")]
    idx = rng.integers(0, x.size, (resamples, x.size))
    rx, ry = rankdata(x[idx], axis=1), rankdata(y[idx], axis=1)
    rx, ry = rx - rx.mean(1, keepdims=True), ry - ry.mean(1, keepdims=True)
    denom = np.sqrt((rx ** 2).sum(1) * (ry ** 2).sum(1))
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = (rx * ry).sum(1) / denom
    rho = rho[np.isfinite(rho)]
    if rho.size == 0:
        return [float("nan"), float("nan")]
    tail = 50 * (1 - level)
    return [float(np.percentile(rho, tail)), float(np.percentile(rho, 100 - tail))]


def ceiling_rule(cv, gain, rng: np.random.Generator | None = None) -> dict:
    """The optimisation-ceiling rule of Sec 6.2.3 judged by rank on points (CV of the per-joint
    baseline errors, RL improvement %): the share of high-CV points (> `CV_HIGH`) that gain more
    than the median point, the share of low-CV points (< `CV_LOW`) that gain at most the median,
    and Spearman's rank correlation with its 95 % bootstrap interval (`spearman_ci`, drawn from
    `rng`; [nan, nan] without one) over the `points`. A share is None when its band is empty. The
    verdict is the ledger's (`lfpid.book.claims`, C36), from the interval: band shares of a few points
    are descriptive, since one half of them lands above the median by chance."""
    cv, gain = np.asarray(cv, float), np.asarray(gain, float)
    median = float(np.median(gain))
    high, low = gain[cv > CV_HIGH], gain[cv < CV_LOW]
    rho = spearmanr(cv, gain)
    rule = {"high_cv_points": int(high.size), "high_cv_large_share": float(np.mean(high > median)) if high.size else None,
            "low_cv_points": int(low.size), "low_cv_minimal_share": float(np.mean(low <= median)) if low.size else None,
            "spearman_rho": float(rho.statistic), "spearman_p": float(rho.pvalue),
            "spearman_ci": spearman_ci(cv, gain, rng) if rng is not None else [float("nan"), float("nan")],
            "points": int(cv.size)}
    return rule
