"""What the controllability filter did to the dataset: counts per robot, the factors before and after, the features' PCA.

Chapter 04's tables of the filter's effect (App B.3-B.4). The filter itself, the KS tests and the
PCA retention are `lfpid.statistics`; this module lays their results out as a reader sees them,
from `statistics.controllability_filter`'s records (each with base, factors, features and kept).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .robots import FEATURE_NAMES
from .statistics import factor_moments, filter_counts, pca_retention


def filter_table(filtered: list[dict]) -> pd.DataFrame:
    """`statistics.filter_counts` as a table: a row per base robot and a "total" row that sums them."""
    counts = pd.DataFrame(filter_counts(filtered)).T
    counts.loc["total"] = counts.sum()
    return counts


def factor_table(pre: list[dict], post: list[dict], ks: dict) -> pd.DataFrame:
    """Per KS factor (rows): its mean and std before and after the filter (`statistics.factor_moments`)
    and the two-sample KS test `ks` of the two (`statistics.ks_tests`: D and p per factor)."""
    before, after = factor_moments(pre), factor_moments(post)
    return pd.DataFrame({f: {"pre mean": before[f][0], "pre std": before[f][1], "post mean": after[f][0],
                             "post std": after[f][1], "KS D": ks[f]["D"], "KS p": ks[f]["p"]} for f in before}).T


@dataclass(frozen=True)
class FeaturePCA:
    """The PCA of App B.4 on the 10-D features, and every generated robot on its components.

    :param fit: `statistics.pca_retention` of the pre-filter features against the kept ones:
        explained_pre, retention, components, mean, std
    :param projection: each generated robot's standardised features on the components, (robots, k)
    :param bases: each generated robot's base robot
    :param kept: whether the filter kept it, (robots,) bool
    """

    fit: dict
    projection: np.ndarray
    bases: list[str]
    kept: np.ndarray


def feature_pca(filtered: list[dict], kept: list[dict], k: int = 8) -> FeaturePCA:
    """`FeaturePCA` of the generated robots `filtered` (all of them, the filter's verdict on each)
    and the `kept` ones, on the first `k` components of the pre-filter set."""
    pre = np.array([[r["features"][name] for name in FEATURE_NAMES] for r in filtered])
    post = np.array([[r["features"][name] for name in FEATURE_NAMES] for r in kept])
    fit = pca_retention(pre, post, k=k)
    return FeaturePCA(fit, ((pre - fit["mean"]) / fit["std"]) @ fit["components"], [r["base"] for r in filtered],
                      np.array([r["kept"] for r in filtered]))
