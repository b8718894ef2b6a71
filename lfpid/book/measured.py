"""The measured side of the claims ledger: each claim's value, from the figures a chapter computed.

One function per chapter that measures claims. Each takes that chapter's results as plain
values (dicts, lists, numbers) and returns {claim id: measured value}, in the shape the paper's
value has (`lfpid.book.claims`), so that the verdict rules compare like with like. Chapters call these
functions and store the result in their summary.json; the ledger (chapter 10) reads them there.
A platform the profile does not build is left out, never filled in.
"""
from __future__ import annotations

import math
from dataclasses import asdict
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from scipy.stats import chi2, t

from ..statistics import factor_moments
from ..metrics import printed_mae
from .claims import paper
from .qualifiers import COST_KEY

if TYPE_CHECKING:            # the study's records, for type hints: importing it would import PPO
    from ..adaptation import FromScratch, OnTest, SubsetAblation
    from ..ppo import PPOConfig

#: The paper's two adaptation platforms and which of Tables 2 / 3 each one's claim is.
TABLE_CLAIMS = {"franka": "C22", "laikago": "C23"}
#: The cores of the paper's workstation (Table A.5), onto which C39 projects the paper profile.
PAPER_CORES = 8
#: Franka's movable joints as the paper counts them (9, fingers included): the DOF of the one
#: per-DOF head the paper's network has (C18).
PAPER_FRANKA_DOF = 9


def _r(x: float, digits: int) -> float:
    return round(float(x), digits)


def moment_ci(x, level: float = 0.95) -> dict[str, list[float]]:
    """Confidence intervals of the mean (Student t) and of the standard deviation (chi-square) of
    a sample `x`, assumed normal: {"mean": [lo, hi], "std": [lo, hi]}; NaNs below 2 values."""
    x = np.asarray(x, float)
    n = x.size
    if n < 2:
        return {"mean": [math.nan, math.nan], "std": [math.nan, math.nan]}
    a, m, s = 1 - level, float(x.mean()), float(x.std(ddof=1))
    half = float(t.ppf(1 - a / 2, n - 1)) * s / math.sqrt(n)
    return {"mean": [m - half, m + half],
            "std": [s * math.sqrt((n - 1) / chi2.ppf(1 - a / 2, n - 1)), s * math.sqrt((n - 1) / chi2.ppf(a / 2, n - 1))]}


def dataset_claims(filtered: list[dict], kept: list[dict], ks_tests: dict, pca: dict, errors: dict,
                   synthesis: dict, labelling: dict, threshold_deg: float | None = None) -> dict:
    """C01-C14 from the filter's records (all and kept), the KS tests, the PCA retention, the
    error distribution of the kept labels, and the summaries of chapters 02 and 03. C14 counts the
    two checks the paper names (M(q) positive definite, energy drift), not the book's additions. The filter's
    figures carry `rejected`, since with nothing rejected they hold by construction."""
    rejected = len(filtered) - len(kept)
    pre, post = factor_moments(filtered), factor_moments(kept)

    def moments(f):
        ci = moment_ci([r["factors"][f] for r in kept])
        return {"pre": [_r(x, 3) for x in pre[f]], "post": [_r(x, 3) for x in post[f]], "rejected": rejected,
                "ci": {k: [_r(x, 4) for x in v] for k, v in ci.items()}, "samples": len(kept)}
    per_robot: dict[str, int] = {}
    for r in filtered:
        per_robot[r["base"]] = per_robot.get(r["base"], 0) + 1
    return {
        "C01": synthesis["generated"],
        "C02": {"kept": len(kept), "budget": {"variants generated": synthesis["generated"]},
                **({"largest_deg": max(r["rmse"] for r in filtered), "threshold_deg": threshold_deg}
                   if threshold_deg is not None and filtered else {})},
        "C03": {"count": rejected, "percent": _r(100 * rejected / len(filtered), 1)},
        "C04": per_robot,
        "C05": moments("mass"), "C06": moments("inertia"),
        **{cid: {**{k: _r(v, 3) for k, v in ks_tests[f].items()}, "rejected": rejected}
           for cid, f in (("C07", "mass"), ("C08", "inertia"), ("C09", "friction"))},
        "C10": {"percent": _r(100 * pca["retention"], 1), "rejected": rejected},
        "C11": {k: _r(v, 3) for k, v in errors.items()},
        "C12": {"range": [_r(x, 3) for x in synthesis["natural_frequency_ratio"]]},
        "C13": {"seconds": _r(labelling["seconds_per_variant"], 1), "evals": round(labelling["evals_per_variant"]),
                "sim_steps": round(labelling["sim_steps_per_variant"]),
                "seconds_at_128_evals": _r(labelling["seconds_at_128_evals"], 1)},
        "C14": synthesis["passed_paper_checks"] == synthesis["generated"],
    }


def meta_claims(nmae: dict[str, dict], ablation_nmae: dict[str, dict], columns: dict[str, int], parameters: dict[str, int],
                latency_us: dict[str, float], training_seconds: float, zero_shot_mae: dict[str, dict[str, float]],
                training_samples: int, zero_shot_printed: dict[str, dict[str, float]]) -> dict:
    """C15-C21 and C40 of chapter 05.

    nmae: "varying" (over the label columns that vary, `columns["varying"]` of `columns["total"]`)
    and "all" (the paper's definition), each (robot, "train" | "val") -> NMAE (%) of the per-joint
    model; ablation_nmae: the same two, each by `meta.ABLATIONS` name -> validation NMAE (%);
    parameters: trainable parameters by head; latency_us: the per-joint model's latency per robot;
    zero_shot_mae: "platform left out" and "random split", each robot -> test MAE (deg, revolute
    joints) of the raw prediction; zero_shot_printed: the same over every joint as the paper prints
    it (`metrics.printed_mae`); training_samples: the labelled samples the model learnt from (train
    + validation). C21 and C40 compare the paper's quantity: the random split (the paper's
    training set holds the platforms' variants), every joint as printed; the book's revolute and
    platform-left-out figures stand beside it under "book_figures".
    The judged NMAE is the varying-column one; the paper's definition rides along under "all_columns".
    """
    from ..meta import ABLATIONS, parameter_count  # torch: only the meta-learning claims need it
    robots = sorted({r for r, _ in nmae["varying"]})
    aug, base, gains_scales_only, low = (ablation_nmae["varying"][a] for a in ABLATIONS)

    def per_robot(d):
        return {r: [d[(r, "train")], d[(r, "val")]] for r in robots}
    cols = {"varying": columns["varying"], "total": columns["total"]}
    every = ablation_nmae["all"]
    paper_quantity = {r: v for r, v in zero_shot_printed["random split"].items() if r in TABLE_CLAIMS}
    book_figures = {f"{split}, {joints}": {r: v for r, v in figures[split].items() if r in TABLE_CLAIMS}
                    for joints, figures in (("revolute joints", zero_shot_mae), ("every joint", zero_shot_printed))
                    for split in ("random split", "platform left out") if split in figures}
    return {
        "C15": {"augmented": aug, "base_only": base, "columns": cols,
                "all_columns": {"augmented": every[ABLATIONS[0]], "base_only": every[ABLATIONS[1]]}},
        "C16": {**per_robot(nmae["varying"]), "columns": cols, "all_columns": per_robot(nmae["all"])},
        "C17": {"K_s_only": gains_scales_only, "low_rank": low, "columns": cols,
                "all_columns": {"K_s_only": every[ABLATIONS[2]], "low_rank": every[ABLATIONS[3]]}},
        "C18": {**parameters, "franka_head": parameter_count("dof", (PAPER_FRANKA_DOF,))},
        "C19": {"ms": float(max(latency_us.values())) / 1000},
        "C20": {"minutes": training_seconds / 60, "budget": {"labelled samples": int(training_samples)}},
        "C21": {**paper_quantity, "book_figures": book_figures},
        "C40": {**paper_quantity, "book_figures": book_figures},
    }


def _printed_table(rows: list[dict]) -> list[float]:
    """Table 2/3's MAE row as the paper prints it, from a platform's per-joint rows
    (`evaluation.per_joint_rows`): [before, after, improvement %] over every joint, a finger's mm
    read as m x 180/pi (`metrics.printed_mae`)."""
    units = [row["unit"] for row in rows]
    before = printed_mae([row["Meta-LF-PID"] for row in rows], units)
    after = printed_mae([row["Meta-LF-PID+RL"] for row in rows], units)
    return [before, after, 100 * (before - after) / before]


def _table_claim(table: dict[str, dict]) -> dict:
    """[before, after, improvement %] per figure of one platform's Table 2/3 (`evaluation.comparison`)."""
    return {k: [float(table["Meta-LF-PID"][k]), float(table["Meta-LF-PID+RL"][k]), float(table["improvement (%)"][k])]
            for k in ("MAE", "RMSE", "Max", "Std")}


def component_analysis(table: dict[str, dict], scratch_mae: float, nmae: dict[str, float], platform: str) -> list[dict]:
    """Sec 5.4.3's component analysis on the ablations' platform: the full method and the method
    without RL, without meta-learning (PPO from the manual fuzzy-PID, `scratch_mae`) and without
    data augmentation, each with the paper's figure (the paper's tracking figures are Franka's;
    on another platform they are left empty). `table` is the platform's `evaluation.comparison`,
    `nmae` the validation NMAE (%) of `meta.ABLATIONS`."""
    before, after = paper("C22")["MAE"][:2] if platform == "franka" else (math.nan, math.nan)
    mae, pct = "test MAE (deg)", "validation NMAE (%)"
    return [
        {"configuration": "full method (Meta-LF-PID+RL)", "measure": mae, "measured": table["Meta-LF-PID+RL"]["MAE"],
         "paper": after},
        {"configuration": "w/o RL adaptation (Meta-LF-PID)", "measure": mae, "measured": table["Meta-LF-PID"]["MAE"],
         "paper": before},
        {"configuration": "w/o meta-learning (PPO from the manual fuzzy-PID)", "measure": mae, "measured": scratch_mae,
         "paper": "fails to converge"},
        {"configuration": "w/o data augmentation (base robots only)", "measure": pct, "measured": nmae["base robots only"],
         "paper": paper("C15")["base_only"]},
        {"configuration": "with data augmentation", "measure": pct, "measured": nmae["augmented (all variants)"],
         "paper": paper("C15")["augmented"]},
    ]


class AtBudget(NamedTuple):
    """One PPO budget's adaptation results: per platform `evaluation.comparison` (tables), the
    per-joint rows of every platform (`evaluation.per_joint_rows`) and the PPO steps per run."""

    tables: dict[str, dict]
    per_joint: list[dict]
    steps: int


def _adaptation_claims(run: AtBudget, dof: dict[str, int], budget: dict) -> dict:
    """C22-C27 from one PPO budget's results: Tables 2 / 3 as printed (every joint; the book's
    revolute figures beside), Franka's joint 2, Table 4, Laikago's improving joints and the
    DOF-weighted improvement."""
    def joints(r):
        return [row for row in run.per_joint if row["platform"] == r]

    tables = run.tables
    imp = {r: float(t["improvement (%)"]["MAE"]) for r, t in tables.items()}       # revolute joints: the book's
    printed = {r: _printed_table(joints(r)) for r in tables}
    out: dict = {cid: {} for cid in ("C22", "C23", "C24", "C26")}        # {}: the platform is not built
    out.update({cid: {"MAE": printed[r], "book_figures": {"revolute joints": _table_claim(tables[r])}, **budget}
                for r, cid in TABLE_CLAIMS.items() if r in tables})
    if "franka" in tables:
        j2 = joints("franka")[1]
        out["C24"] = {"before": float(j2["Meta-LF-PID"]), "after": float(j2["Meta-LF-PID+RL"]),
                      "improvement": float(j2["improvement (%)"]), **budget}
    out["C25"] = {**{r: {"mae": [[float(np.round(row["Meta-LF-PID"], 3)), float(np.round(row["Meta-LF-PID+RL"], 3))]
                                 for row in joints(r)], "units": [row["unit"] for row in joints(r)]} for r in tables},
                  **budget}
    if "laikago" in tables:
        out["C26"] = {"improve": sum(row["improvement (%)"] > 0 for row in joints("laikago")),
                      "degrade": sum(row["improvement (%)"] < 0 for row in joints("laikago")), **budget}
    weights = sum(dof[r] for r in tables)
    out["C27"] = {"percent": float(sum(printed[r][2] * dof[r] for r in tables) / weights),
                  "book_figures": {"revolute joints": float(sum(imp[r] * dof[r] for r in tables) / weights)}, **budget}
    return out


def _beside(judged: dict, book: dict, steps: int) -> dict:
    """`judged` (at the paper's budget) with `book`'s figures (at `steps`) riding under book_figures."""
    own = {k: v for k, v in book.items() if k not in ("budget", "book_figures")}
    return {**judged, "book_figures": {**judged.get("book_figures", {}), f"at {steps:,} PPO steps": own}}


def rl_claims(main: AtBudget, dof: dict[str, int], runs: dict[str, dict], config: dict, ablation: dict[str, list],
              scratch: dict | None, policy_ms: float, ablation_steps: int | None = None,
              controller_ms: float | None = None, spot: AtBudget | None = None) -> dict:
    """C22-C31 of chapter 06.

    main: the main runs' results; dof: DOF count per platform; runs: the main PPO run's record per
    platform; config: the PPO configuration (total_steps, n_envs); ablation: "<subset>_<dim>" ->
    [test MAE, mean improvement %, diverged runs] (Table D.1) at `ablation_steps` PPO steps per
    run; scratch: {"scratch_test_mae", "meta_rl_test_mae", "scratch_stable", ...} or None without
    the from-scratch run; policy_ms / controller_ms: the policy's and the LF-PID controller's time
    per control step; spot: one run per platform at a larger budget (the paper's, in the default
    profile), which then carries C22-C27, the main runs' figures beside. Every claim that rests on
    PPO carries the steps it was trained for under "budget".
    """
    fps = float(np.mean([runs[r]["fps"] for r in main.tables]))
    cost = {COST_KEY: 1e6 / fps / 60}
    budget = {"budget": {"PPO steps": int(main.steps), **cost}}
    out = _adaptation_claims(main, dof, budget)
    if spot:
        at_spot = _adaptation_claims(spot, dof, {"budget": {"PPO steps": int(spot.steps), **cost}})
        out.update({cid: _beside(v, out[cid], main.steps) for cid, v in at_spot.items() if v})
    out["C28"] = {"steps": config["total_steps"], "envs": config["n_envs"],
                  "minutes": float(np.mean([runs[r]["seconds"] for r in main.tables]) / 60), "fps": fps,
                  "minutes_per_1M_at_this_fps": float(1e6 / fps / 60)}
    out["C29"] = ({**{k: [float(v[0]), float(v[1]), int(v[2])] for k, v in ablation.items()},
                   **({"before": out["C22"]["MAE"][0]} if out.get("C22") else {}),
                   "budget": {"PPO steps per run": int(ablation_steps)}} if ablation and ablation_steps else {})
    out["C30"] = {**scratch, **budget} if scratch else {}
    out["C31"] = {"ms": [policy_ms, controller_ms]}
    return out


def rl_study_claims(main: OnTest, spot: OnTest, dof: dict[str, int], records: dict[tuple, dict], config: PPOConfig,
                    ablation: SubsetAblation, scratch: FromScratch, policy_ms: float, controller_ms: float,
                    spot_steps: int, ablation_steps: int) -> dict:
    """`rl_claims` from chapter 06's study as `lfpid.adaptation` returns it: the main runs' and the
    spot check's `OnTest` (the spot check counts where it ran), the `ppo_jobs` records, Table D.1
    and the from-scratch run."""
    d1, s = ablation.table, scratch.table
    return rl_claims(AtBudget(main.tables, main.per_joint, config.total_steps), dof,
                     {r: records[("main", r)] for r in main.tables}, asdict(config),
                     {f"{row['subset']}_{int(row['dim'])}": [row["test MAE (deg)"], row["improvement (%)"],
                                                            row["diverged runs"]] for _, row in d1.iterrows()},
                     {"scratch_test_mae": float(s.loc[1, "MAE"]), "meta_rl_test_mae": float(s.loc[3, "MAE"]),
                      "scratch_stable": bool(s.loc[1, "diverged"] == 0), "scratch_start_mae": float(s.loc[0, "MAE"]),
                      "scratch_curve": [[r["timesteps"], r["mae_deg"]] for r in scratch.record["validation"]]},
                     policy_ms, ablation_steps=ablation_steps, controller_ms=controller_ms,
                     spot=AtBudget(spot.tables, spot.per_joint, spot_steps) if spot.tables else None)


def released_claims(zero_shot: dict[str, float], per_joint: dict[str, list[dict]], rl: dict[str, dict],
                    dof: dict[str, int], ppo_steps: int) -> dict:
    """The absolute claims in the released setting (chapter 09_released), in the book's shapes.

    zero_shot: per platform the released MAE of the DE-labelled PD (deg, released metric);
    per_joint: per platform `lfpid.released.joint_rows`; rl: per platform the `adaptation_rows`
    row of the released code's RL (PPO on the shared gains); dof: DOF per platform; ppo_steps:
    the runs' PPO budget. C22/C23 hold the MAE only: the released code computes no other figure.
    """
    budget = {"budget": {"PPO steps": int(ppo_steps)}}
    out = {"C21": dict(zero_shot), "C40": dict(zero_shot)}
    for r, cid in TABLE_CLAIMS.items():
        if r in rl:
            out[cid] = {"MAE": [float(rl[r]["start MAE (deg)"]), float(rl[r]["adapted MAE (deg)"]),
                                float(rl[r]["improvement (%)"])], **budget}
    out["C25"] = {**{r: {"mae": [[float(b), float(a)] for b, a in rl[r]["per_joint"]],
                         "units": [j["unit"] for j in per_joint[r]]} for r in rl}, **budget}
    if "franka" in rl:
        (b, a) = rl["franka"]["per_joint"][1]
        out["C24"] = {"before": float(b), "after": float(a), "improvement": float(100 * (b - a) / b), **budget}
    if "laikago" in rl:
        pairs = rl["laikago"]["per_joint"]
        out["C26"] = {"improve": sum(a < b for b, a in pairs), "degrade": sum(a > b for b, a in pairs), **budget}
    out["C27"] = {"percent": float(sum(rl[r]["improvement (%)"] * dof[r] for r in rl) / sum(dof[r] for r in rl)),
                  **budget}
    return out


def robustness_claims(scenario_table: dict[str, list[float]], average_improvement: dict[int, float], representative_seed: int,
                      effects: dict[str, dict[str, dict]], ceiling_rule: dict, platforms: dict[str, dict],
                      divergence: dict | None = None, ppo_steps: int | None = None,
                      revolute_table: dict[str, list[float]] | None = None) -> dict:
    """C32-C37 of chapter 07.

    scenario_table: scenario (and "average") -> [Meta MAE, Meta+RL MAE, improvement %] at the
    representative seed, over every joint as printed (`metrics.printed_mae`), and revolute_table
    the same over the revolute joints (the book's figure, carried beside); average_improvement:
    seed -> mean improvement over the scenarios (%), NaN for a seed with no paired episode;
    effects: platform -> scenario -> `statistics.paired_effect` of RL over seeds; ceiling_rule:
    `statistics.ceiling_rule`; platforms: per platform its mean per-joint Meta MAE (deg) and RL
    improvement (%) without disturbance; divergence: the sweep's divergence rates on the
    representative platform; ppo_steps: the policy's PPO budget.
    """
    avg = np.array(list(average_improvement.values()), float)
    ok = avg[np.isfinite(avg)]
    rank = float(np.mean(ok < average_improvement[representative_seed]))
    budget = {"budget": {"PPO steps": int(ppo_steps)}} if ppo_steps else {}
    c37 = {p: {"mean_per_joint_mae": float(v["mean_per_joint_mae"]), "rl_improvement": float(v["rl_improvement"])}
           for p, v in platforms.items()}
    return {
        "C32": {**{sc: [float(x) for x in v] for sc, v in scenario_table.items()}, **budget,
                **({"book_figures": {"revolute joints": {sc: [float(x) for x in v] for sc, v in revolute_table.items()}}}
                   if revolute_table else {})},
        "C33": {"percent": [float(ok.mean()), float(ok.std(ddof=1)) if ok.size > 1 else math.nan],
                "ci": {k: [_r(x, 3) for x in v] for k, v in moment_ci(ok).items()},
                "n": {"seeds": int(avg.size), "seeds_without_pairs": int(avg.size - ok.size)}, "samples": int(ok.size),
                **({"divergence": divergence} if divergence else {}), **budget},
        "C34": {"representative_seed": int(representative_seed), "percentile": rank},
        "C35": {**effects, **budget},
        "C36": {**ceiling_rule, **budget},
        "C37": {**c37, **budget},
    }


#: The claims that print Tables 2-3's Meta-LF-PID MAE again (7.51 deg on Franka, 5.91 on Laikago):
#: the zero-shot figure (C21), the real-world range (C40), Table 6's no-disturbance row (C32) and
#: the per-joint means of the ceiling claim (C37). `one_meta_mae` gives them the one measurement.
META_MAE_CLAIMS = ("C21", "C32", "C37", "C40")


def one_meta_mae(measured: dict[str, dict]) -> dict[str, dict]:
    """One Meta-LF-PID MAE per platform wherever the paper prints one number: C21, C40, C32's
    "none" row and C37 take Tables 2-3's (C22 / C23: the random split's checked prediction over
    every joint as printed, on chapter 06's test references), with C22's improvement and budget
    where the claim has them; each claim's own chapter figures ride beside under book_figures.
    `measured`: claim id -> value; returns the changed claims."""
    tables = {r: measured[cid] for r, cid in TABLE_CLAIMS.items() if measured.get(cid)}
    out = {}
    for cid in ("C21", "C40"):
        v = measured.get(cid)
        if v and tables:
            own = {r: x for r, x in v.items() if r in tables}
            out[cid] = {**v, **{r: t["MAE"][0] for r, t in tables.items()},
                        "book_figures": {**v.get("book_figures", {}), "chapter 05's evaluation, every joint": own}}
    v = measured.get("C32")
    if v and "franka" in tables and "none" in v:
        t = tables["franka"]
        rows = {sc: (t["MAE"] if sc == "none" else x) for sc, x in v.items()
                if isinstance(x, list) and sc != "average"}
        before, after = (float(np.mean([x[i] for x in rows.values()])) for i in (0, 1))
        out["C32"] = {**v, **rows, "average": [before, after, 100 * (before - after) / before],
                      "budget": {**v.get("budget", {}), "PPO steps, no-disturbance row": t["budget"]["PPO steps"]},
                      "book_figures": {**v.get("book_figures", {}),
                                       "the sweep's own no-disturbance episodes": {sc: v[sc] for sc in ("none", "average")}}}
    v = measured.get("C37")
    if v and tables:
        own = {r: x for r, x in v.items() if r in tables}
        out["C37"] = {**v, **{r: {"mean_per_joint_mae": t["MAE"][0], "rl_improvement": t["MAE"][2]}
                              for r, t in tables.items()},
                      "budget": next(iter(tables.values()))["budget"],
                      "book_figures": {**v.get("book_figures", {}), "chapter 07's ceiling episodes, revolute joints": own}}
    return out


def budget_claims(labelling: dict, ppo_runs: dict[str, dict], meta_seconds: float, chapter_minutes: float | None,
                  projected_hours: dict[int, float], paper_platforms: int = 2) -> dict:
    """C38 and C39 of chapter 10. C38 prices both methods per new platform at the paper's budgets
    and this machine's measured speeds: Meta+RL as PPO for 1M steps at its measured fps plus the
    meta-training time amortised over the `paper_platforms` (as App C does), DE as one labelling
    run (the same DE on one platform) scaled to 128 evaluations. C39 is the pipeline's wall time,
    measured at this profile, and the paper profile's projected onto each core count of
    `projected_hours` (`costs.paper_projection`: this machine's, and PAPER_CORES)."""
    fps = float(np.mean([v["fps"] for v in ppo_runs.values()]))
    return {
        "C38": {"meta_rl_minutes": float(np.mean([v["seconds"] for v in ppo_runs.values()]) / 60),
                "meta_rl_minutes_at_1M_steps": float(1e6 / fps / 60 + meta_seconds / 60 / paper_platforms),
                "de_platform_minutes_at_128_evals": float(labelling["seconds_at_128_evals"] / 60)},
        "C39": {"hours": chapter_minutes / 60 if chapter_minutes is not None else None,
                **{f"paper_profile_projected_hours_{n}_cores": h for n, h in projected_hours.items()}},
    }
