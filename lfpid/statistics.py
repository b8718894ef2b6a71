"""Filtering statistics (Sec 3.3.1, App B.3-B.4): the controllability filter, KS tests, PCA retention."""
from __future__ import annotations

import numpy as np
from scipy.stats import ks_2samp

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
