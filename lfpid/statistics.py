"""Statistics: the controllability filter, KS tests and PCA retention of the dataset (Sec 3.3.1,
App B.3-B.4), and the across-seed statistics of the robustness sweep (Sec 4.4.2, 6.2.3)."""
from __future__ import annotations

import numpy as np
from scipy.stats import ks_2samp, wilcoxon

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


def bootstrap_ci(values, rng: np.random.Generator, resamples: int = 2000, level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of `values` (one per seed)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size < 2:
        return (float("nan"), float("nan"))
    means = v[rng.integers(0, v.size, (resamples, v.size))].mean(axis=1)
    a = (1 - level) / 2
    return float(np.quantile(means, a)), float(np.quantile(means, 1 - a))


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
