"""Statistics: the controllability filter, KS tests and PCA retention of the dataset (Sec 3.3.1,
App B.3-B.4), and the across-seed statistics of the robustness sweep (Sec 4.4.2, 6.2.3)."""
from __future__ import annotations

import numpy as np
from scipy.stats import bootstrap, ks_2samp, spearmanr, wilcoxon

#: Factors compared pre vs post filter by the KS test (App B.3).
KS_FACTORS = ("mass", "inertia", "friction")


def controllability_filter(records: list[dict], threshold_deg: float, min_per_robot: int) -> list[dict]:
    """Mark each record (with `base` and `rmse_deg`) `kept` if its label error is below the threshold.

    The paper's minimum-per-robot rule: a robot left with fewer than `min_per_robot` kept variants
    gets its best rejected ones back, marked `kept_by_minimum`, so that the count can be reported.
    """
    out = [dict(r, kept=bool(r["rmse_deg"] < threshold_deg), kept_by_minimum=False) for r in records]
    for base in sorted({r["base"] for r in out}):
        mine = sorted((r for r in out if r["base"] == base), key=lambda r: r["rmse_deg"])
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


def paired_comparison(before, after) -> dict:
    """Per-seed paired comparison of two controllers' errors (lower is better): the share of seeds
    where `after` is lower, the mean relative improvement (%) and the Wilcoxon signed-rank p-value."""
    b, a = np.asarray(before, float), np.asarray(after, float)
    ok = np.isfinite(b) & np.isfinite(a)
    b, a = b[ok], a[ok]
    if b.size == 0:
        return {"seeds": 0, "share_helps": float("nan"), "improvement_pct": float("nan"), "p_value": float("nan")}
    diff = b - a
    p = float(wilcoxon(b, a).pvalue) if b.size >= 2 and np.any(diff != 0) else float("nan")
    return {"seeds": int(b.size), "share_helps": float(np.mean(diff > 0)),
            "improvement_pct": float(np.mean(100 * diff / b)), "p_value": p}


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


def cv_band(cv: float) -> str:
    """The ceiling rule's band of a CV (`CV_BANDS`): uniform below CV_LOW, heterogeneous above CV_HIGH."""
    return CV_BANDS[0] if cv < CV_LOW else CV_BANDS[2] if cv > CV_HIGH else CV_BANDS[1]


def ceiling_rule(cv, gain) -> dict:
    """The optimisation-ceiling rule of Sec 6.2.3 judged by rank on points (CV of the per-joint
    baseline errors, RL improvement %): the share of high-CV points (> `CV_HIGH`) that gain more
    than the median point, the share of low-CV points (< `CV_LOW`) that gain at most the median,
    and Spearman's rank correlation. `holds` when both shares are at least one half; None when a
    band is empty, since the rule cannot be judged whole."""
    cv, gain = np.asarray(cv, float), np.asarray(gain, float)
    median = float(np.median(gain))
    high, low = gain[cv > CV_HIGH], gain[cv < CV_LOW]
    rho = spearmanr(cv, gain)
    rule = {"high_cv_points": int(high.size), "high_cv_large_share": float(np.mean(high > median)) if high.size else None,
            "low_cv_points": int(low.size), "low_cv_minimal_share": float(np.mean(low <= median)) if low.size else None,
            "spearman_rho": float(rho.statistic), "spearman_p": float(rho.pvalue)}
    rule["holds"] = (bool(rule["high_cv_large_share"] >= 0.5 and rule["low_cv_minimal_share"] >= 0.5)
                     if high.size and low.size else None)
    return rule
