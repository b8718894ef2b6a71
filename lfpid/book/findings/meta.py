"""Chapter 05: what meta-training and the zero-shot runs found."""
from __future__ import annotations

from dataclasses import dataclass

from ...dataset import GAINS_SCALES
from ...meta import ABLATIONS
from ...stability import BACKOFF, EXTRA_RUNS, GAIN_MARGIN, KICKS, TRACK_RATIO


@dataclass(frozen=True)
class MetaFindings:
    """Chapter 05's findings: the label columns that vary, the ablations' validation NMAE over them
    against the training mean's, how the raw and the checked predictions ran on the platforms and
    what the stability check did (with its constants), the training history, and per platform
    (dict fields) the platform-left-out network against DE on the platform."""

    varying_columns: int
    constant_columns: int
    varying_consequents: int
    dilution: float
    nmae_aug_varying: float
    nmae_ks_varying: float
    nmae_mean_varying: float
    aug_vs_mean: str
    ks_vs_aug: str
    meta_runs: int
    meta_diverged: int
    meta_diverged_robots: str
    checked_runs: int
    checked_diverged: int
    predictions: int
    backoffs: int
    refused: int
    check_seconds: float
    check_extra: int
    check_margin: float
    check_backoff: float
    check_kicks: int
    check_track: float
    best_epoch: int
    epochs_run: int
    train_loss_ratio: float
    val_loss_rise: float
    platforms: int
    lopo_higher: int
    zero_shot_vs_de: str
    mae_lopo: dict[str, float]
    mae_de: dict[str, float]
    lopo_vs_de: dict[str, float]
    nmae_lopo: dict[str, float]


def _below(a: float, b: float) -> str:
    return "below" if a < b else "not below"


def meta_findings(varying: int, columns: int, ablation_nmae: dict[str, float], mean_nmae: float, runs, backoffs: list,
                  refusals: list, check_seconds: float, history: dict, nmae_left_out: dict[str, float],
                  nmae_in_training: dict[str, float], lopo_mae: dict[str, float], de_mae: dict[str, float]) -> MetaFindings:
    """Chapter 05's `MetaFindings`.

    varying / columns: the label columns that vary and all of them; ablation_nmae: validation NMAE
    (%) over the varying columns per `meta.ABLATIONS` entry; mean_nmae: the training mean's; runs:
    the platforms' runs (controller, robot, stable, refused; the Meta-LF-PID rows are the raw and
    the "checked" predictions); backoffs / refusals: per checked prediction its back-off (None
    where refused) and its refusal (None where let out); history: the network's training history;
    the rest per platform: the left-out network's NMAE and the in-training one's, and the MAE (deg)
    of the left-out network and of DE on the platform."""
    aug, ks = ablation_nmae[ABLATIONS[0]], ablation_nmae[ABLATIONS[2]]
    meta = runs[runs.controller.str.startswith("Meta")]
    raw, safe = meta[~meta.controller.str.contains("checked")], meta[meta.controller.str.contains("checked")]
    worse = [r for r in lopo_mae if lopo_mae[r] > de_mae[r]]
    versus = (("less accurate than DE on ", worse),
              ("at least as accurate as DE on ", [r for r in lopo_mae if r not in worse]))
    return MetaFindings(
        varying_columns=int(varying), constant_columns=int(columns - varying),
        varying_consequents=int(varying - GAINS_SCALES), dilution=varying / columns,
        nmae_aug_varying=aug, nmae_ks_varying=ks, nmae_mean_varying=mean_nmae,
        aug_vs_mean=_below(aug, mean_nmae), ks_vs_aug=_below(ks, aug),
        meta_runs=len(raw), meta_diverged=int((~raw.stable).sum()),
        meta_diverged_robots=", ".join(sorted(set(raw.robot[~raw.stable]))) or "none",
        checked_runs=int((~safe.refused).sum()), checked_diverged=int((~safe.stable & ~safe.refused).sum()),
        predictions=len(refusals), backoffs=sum(c is not None and c < 1 for c in backoffs),
        refused=sum(why is not None for why in refusals), check_seconds=float(check_seconds),
        check_extra=EXTRA_RUNS, check_margin=GAIN_MARGIN, check_backoff=BACKOFF, check_kicks=KICKS,
        check_track=TRACK_RATIO,
        best_epoch=history["best_epoch"] + 1, epochs_run=history["epochs"],
        train_loss_ratio=history["train_loss"][-1] / history["train_loss"][0],
        val_loss_rise=history["val_loss"][-1] / min(history["val_loss"]),
        platforms=len(lopo_mae), lopo_higher=sum(nmae_left_out[r] > nmae_in_training[r] for r in nmae_left_out),
        zero_shot_vs_de="; ".join(text + ", ".join(rs) for text, rs in versus if rs),
        mae_lopo=dict(lopo_mae), mae_de=dict(de_mae), lopo_vs_de={r: lopo_mae[r] / de_mae[r] for r in lopo_mae},
        nmae_lopo=dict(nmae_left_out))
