"""Which rule judges each claim of the paper (`RULES`, and `RELEASED_RULES` for the released
setting), with the constants of every tolerance and the claim-specific tests they call; the rule
kinds are `lfpid.book.rules`', the paper's own arithmetic `lfpid.book.consistency`'."""
from __future__ import annotations

import math
from dataclasses import replace

from . import qualifiers, rules
from ..metrics import as_printed
from .claims import paper_claims
from .qualifiers import Budget, ByConstruction, Implausible, Inconsistent, SetByProfile, Uninformative
from .rules import BEFORE_RL, ERROR_SCALE, RL_GAIN, AtMost, Equals, InsideCI, Interval, Spans, Values


#: The tolerance for errors in degrees and times (relative), and for improvements (percentage points).
REL, PP = 0.25, 5.0
PPO_STEPS = ("PPO steps", 1_000_000)
#: Reading of C37: "below 5 deg per joint RL gains little" taken as an improvement under 5 %.
C37_MAE_DEG, C37_GAIN_PCT = 5.0, 5.0
#: The variants the paper generated (Table A.3: 300 virtual + 3 real), and C02's tolerance on the
#: number kept: 4 % of them, 12 variants.
PAPER_VARIANTS = 303
#: The labelled samples the paper's meta-network trains on (Sec 3.3.1: 232 kept of 303).
PAPER_SAMPLES = 232
KEPT_TOL = round(0.04 * PAPER_VARIANTS)
#: C07-C09: the KS statistic D within KS_D_TOL of the paper's, and p on the same side of KS_ALPHA.
KS_D_TOL, KS_ALPHA = 0.05, 0.05
#: C15: augmentation's relative cut of the NMAE within AUGMENT_PP percentage points of the paper's.
AUGMENT_PP = 10.0
#: C18: a parameter count within PARAMETERS_REL of a printed one.
PARAMETERS_REL = 0.10
#: C30: from-scratch PPO "converges" when it ran stable and its best validation MAE over the last
#: PLATEAU share of its steps lies within CONVERGE_REL of its best before, better or worse (a curve
#: still falling, or one that lost ground, is still moving): judged on its own curve, not on Meta+RL's.
CONVERGE_REL, PLATEAU = 0.10, 0.25
#: C05-C06: a kept sample's moments equivalent to the paper's within this share of them.
MOMENT_MARGIN = 0.10
#: The joint set, protocol and controller of the error claims, as the paper computed them (the
#: book's revolute-only and platform-left-out figures stand beside, under "book_figures").
AS_PRINTED = "every joint as printed (a finger's m x 180/pi)"
ZERO_SHOT = (AS_PRINTED + "; zero-shot Meta-LF-PID of the random split (the paper's training set), "
             "Tables 2-3's before-RL figure (`measured.one_meta_mae`)")
#: C29: a subset's count of diverged runs within this many of the paper's.
SUBSET_DIVERGED_TOL = 1


def _before(paper, measured):
    """The error before RL, which no PPO budget changes: the "before" value, or the first entry of
    every [before, after, improvement] list."""
    if "before" in paper:
        return {"before": paper["before"]}, {"before": measured.get("before")}

    def first(x):
        return {k: first(v) for k, v in x.items() if k not in rules.CONTEXT_KEYS} if isinstance(x, dict) else [x[0]]
    return first(paper), first(measured)


#: C02: a filter whose largest label error lies this many times below its threshold keeps every
#: variant of any budget (the labels of the paper's budget would have to be this much worse).
KEEPS_ALL_FACTOR = 10.0


def _kept_at_the_papers_budget(paper, m, budget):
    """C02 decided below the paper's budget: when every label lies `KEEPS_ALL_FACTOR` times below
    the threshold, the filter keeps all of the paper's variants too, which the rule then judges."""
    largest, threshold = m.get("largest_deg"), m.get("threshold_deg")
    if not (_finite(largest) and _finite(threshold)) or largest * KEEPS_ALL_FACTOR >= threshold:
        return None
    v = rules.Rule(_kept, "").judge(paper, {**m, "kept": PAPER_VARIANTS, "budget": {"variants generated": PAPER_VARIANTS}})
    return rules.Verdict(v.verdict, f"the largest label error, {largest:.3g} deg, lies {threshold / largest:.0f}x below "
                                    f"the {threshold:g} deg threshold, so the filter keeps all {PAPER_VARIANTS} of the "
                                    f"paper's variants too: {v.note}", failed=ERROR_SCALE if v.verdict == rules.NOT_REPRODUCED
                         else None)


def _minutes_at_the_papers_budget(paper, m, budget):
    """C20 decided below the paper's budget: the training time scaled linearly to the paper's
    labelled samples (an epoch visits every sample once), judged as a cost."""
    if not _finite(m.get("minutes")):
        return None
    projected = m["minutes"] * PAPER_SAMPLES / budget
    v = AtMost("minutes", "min").judge(paper, {"minutes": projected})
    return rules.Verdict(v.verdict, f"{m['minutes']:.3g} min on {budget:,} samples, {projected:.3g} min scaled to the "
                                    f"paper's {PAPER_SAMPLES}: {v.note}")


def _kept(paper, m):
    return abs(m["kept"] - paper) <= KEPT_TOL, (f"kept {m['kept']} of {m['budget']['variants generated']}, paper {paper} "
                                                f"of {PAPER_VARIANTS}")


def _ks(paper, m):
    d_ok, p_side = abs(m["D"] - paper["D"]) <= KS_D_TOL, (m["p"] >= KS_ALPHA) == (paper["p"] >= KS_ALPHA)
    return d_ok and p_side, f"D {m['D']:.3f} (paper {paper['D']}), p {m['p']:.3g} (paper {paper['p']})"


def _augmentation(paper, m):
    want = 100 * (paper["base_only"] - paper["augmented"]) / paper["base_only"]
    got = 100 * (m["base_only"] - m["augmented"]) / m["base_only"]
    return abs(got - want) <= AUGMENT_PP, (f"augmentation cuts the NMAE by {got:.1f} % ({m['base_only']:.2f} -> "
                                   f"{m['augmented']:.2f} %), the paper by {want:.1f} %")


def _parameters(paper, m):
    n = m.get("franka_head")
    if not _finite(n):
        return None, "the paper's per-DOF head was not counted"
    near = [p for p in (paper["count"], paper["also_reported"]) if abs(n - p) <= PARAMETERS_REL * p]
    return bool(near), (f"the paper's architecture with one Franka head: {n:,} parameters, "
                        + ", ".join(f"{100 * (n - p) / p:+.1f} % from {p:,}" for p in (paper["count"], paper["also_reported"]))
                        + f" (the book's per-DOF network, one head per DOF count: {m.get('dof', 0):,}; per-joint "
                        f"head: {m.get('joint', 0):,})")


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _printed(paper, m):
    """Table 4 on every joint as the paper prints it: a prismatic finger's millimetres read as
    m x 180/pi (`metrics.as_printed`), the paper's "degrees"; returns the paper's rows, the
    measured ones and how many joints were read that way."""
    p_rows, m_rows, read = {}, {}, 0
    for r, rows in m.items():
        if r not in paper or not isinstance(rows, dict):
            continue
        n = min(len(rows["units"]), len(paper[r]))
        read += sum(u != "deg" for u in rows["units"][:n])
        p_rows[r] = paper[r][:n]
        m_rows[r] = [[as_printed(x, u) for x in rows["mae"][j]] for j, u in enumerate(rows["units"][:n])]
    return p_rows, m_rows, read


def _per_joint(paper, m):
    p_rows, m_rows, read = _printed(paper, m)
    v = rules.Values(rel=REL).judge(p_rows, m_rows)
    if v.verdict == rules.NOT_MEASURABLE:
        return None, v.note
    return v.verdict == rules.REPRODUCED, v.note + (f"; {read} prismatic joints read as the paper prints them (m x 180/pi)"
                                                    if read else "")


def _per_joint_before(paper, m):
    p_rows, m_rows, _ = _printed(paper, m)
    return ({r: [[row[0]] for row in v] for r, v in p_rows.items()},
            {r: {"mae": [[row[0]] for row in v], "units": ["deg"] * len(v)} for r, v in m_rows.items()})


def _subsets_before(paper, m):
    """C29's error before RL, which no PPO budget changes: the paper's, from each subset's MAE after
    RL and its improvement (after / (1 - improvement)), averaged; the measured Meta-LF-PID's on Franka."""
    before = [mae / (1 - imp / 100) for mae, imp, _ in paper.values()]
    return {"before": sum(before) / len(before)}, {"before": m.get("before")}


def _subsets(paper, m):
    bad, parts = [], set()
    for k, (mae, imp, div) in paper.items():
        got = m.get(k)
        if got is None:
            continue
        errs = [abs(got[0] - mae) > REL * mae, abs(got[1] - imp) > PP, abs(got[2] - div) > SUBSET_DIVERGED_TOL]
        if any(errs):
            bad.append(f"{k}: paper {[mae, imp, div]}, measured {[round(x, 3) for x in got]}")
            parts.add(ERROR_SCALE if errs[0] else RL_GAIN)
    judged = [k for k in paper if k in m]
    if not judged:
        return None, "no subset run"
    note = f"{len(judged) - len(bad)} of {len(judged)} subsets within tolerance" + (f"; {bad[0]}" if bad else "")
    return not bad, note, (ERROR_SCALE if ERROR_SCALE in parts else RL_GAIN if parts else None)


def _coin_flips(paper) -> float:
    """The probability that joints improving or degrading at random, each with probability 1/2,
    land within +-1 of the paper's count of improving ones (C26's tolerance)."""
    n = paper["improve"] + paper["degrade"]
    return sum(math.comb(n, k) for k in range(paper["improve"] - 1, paper["improve"] + 2) if 0 <= k <= n) / 2 ** n


def _fps(paper, m):
    fps = m["fps"]
    return fps >= (1 - REL) * paper["fps"], (f"{fps:.0f} steps/s ({1e6 / fps / 60:.1f} min per 1M steps), paper "
                                             f"{paper['fps']} steps/s ({1e6 / paper['fps'] / 60:.1f} min)")


def _converges(paper, m):
    curve = [(int(t), float(mae)) for t, mae in m["scratch_curve"]]
    end = curve[-1][0]
    before = [mae for t, mae in curve if t < (1 - PLATEAU) * end]
    last = [mae for t, mae in curve if t >= (1 - PLATEAU) * end]
    if not before or not last:
        return None, "too few validation points on the from-scratch curve to tell a plateau"
    gain = (min(before) - min(last)) / min(last) if math.isfinite(min(last)) else math.inf
    conv = bool(m["scratch_stable"] and abs(gain) < CONVERGE_REL)
    start = m.get("scratch_start_mae", curve[0][1])
    return conv == paper, (f"from scratch: {start:.4g} deg at its start, {m['scratch_test_mae']:.4g} deg after "
                           f"{end:,} steps ({100 * (start - m['scratch_test_mae']) / start:.0f} % better), "
                           f"{100 * gain:+.1f} % gained in the last {PLATEAU:.0%} of its steps: "
                           f"{'converges' if conv else 'does not converge'} (Meta+RL {m['meta_rl_test_mae']:.4g} deg); "
                           f"paper: {'converges' if paper else 'does not'}")


def _latency(paper, m):
    sides = [(name, m["ms"][i], paper["ms"][i]) for i, name in enumerate(("Meta+RL", "DE-optimised controller"))
             if i < len(m["ms"]) and _finite(m["ms"][i])]
    if not sides:
        return None, "no latency measured"
    return all(v <= p for _, v, p in sides), "; ".join(f"{n} {v:.3g} ms (paper at most {p:g})" for n, v, p in sides)


def _every_scenario(paper, m):
    effects = m.get("franka") or {}
    if not effects:
        return None, "Franka, Table 6's platform, was not swept"
    low = {sc: e["ci"][0] for sc, e in effects.items()}
    if not all(_finite(x) for x in low.values()):
        return None, "too few paired seeds for an interval"
    helps = all(x > 0 for x in low.values())
    worst = min(low, key=low.get)
    return helps == paper, (f"RL {'improves' if helps else 'does not improve'} every scenario on Franka; weakest: "
                            f"{worst}, {effects[worst]['improvement_pct']:.2f} % [{low[worst]:.2f}, "
                            f"{effects[worst]['ci'][1]:.2f}] over {effects[worst]['pairs']} paired seeds")


def _rank(paper, m):
    lo, hi = m.get("spearman_ci", [math.nan, math.nan])
    if not (_finite(lo) and _finite(hi)):
        return None, f"too few points for an interval ({m.get('points', 0)})"
    holds = lo > 0
    return holds == paper, f"Spearman rho {m['spearman_rho']:.2f} [{lo:.2f}, {hi:.2f}] over {m.get('points')} points"


def _gains_little(paper, m):
    low = {p: v for p, v in m.items() if isinstance(v, dict) and v.get("mean_per_joint_mae", math.inf) < C37_MAE_DEG}
    if not low:
        return None, f"no platform below {C37_MAE_DEG:g} deg per joint"
    holds = all(v["rl_improvement"] < C37_GAIN_PCT for v in low.values())
    return holds == paper, "; ".join(f"{p}: {v['mean_per_joint_mae']:.3g} deg, RL {v['rl_improvement']:.2f} %"
                                     for p, v in low.items())


def _cost_order(paper, m):
    rl, de = m["meta_rl_minutes_at_1M_steps"], m["de_platform_minutes_at_128_evals"]
    ok = rl <= paper["meta_rl_minutes"] and rl < de
    return ok, f"Meta+RL {rl:.2f} min, DE per platform {de:.2f} min; paper {paper['meta_rl_minutes']} vs " \
               f"{paper['de_minutes'][0]}-{paper['de_minutes'][1]} min"


def _nothing_filtered(m) -> bool:
    return m.get("rejected") == 0


def _rule(test, tolerance, part=None):
    return rules.Rule(test, tolerance, part)


def _rules() -> dict:
    from . import consistency as c  # here: at the top, `ledger`'s loop variable `c` would shadow it (F402)
    table = Values(rel=REL, pp_index=2, pp_tol=PP, part=ERROR_SCALE, scope=AS_PRINTED + "; Meta-LF-PID of "
                   "the random split -> Meta-LF-PID+RL")
    ppo = dict(name=PPO_STEPS[0], paper_budget=PPO_STEPS[1])
    before = dict(independent=_before, part=BEFORE_RL)
    ks_rule = ByConstruction("nothing was filtered, so D = 0 and p = 1",
                             _rule(_ks, f"D within +-{KS_D_TOL:g} of the paper's, p on its side of {KS_ALPHA:g}"),
                             _nothing_filtered)
    moments = ByConstruction("nothing was filtered: the kept sample is the sampled one, its moments the sampler's",
                             InsideCI(("mean", "std"), path="post", margin=MOMENT_MARGIN), _nothing_filtered)
    return {
        "C01": SetByProfile("variants"),
        "C02": Budget(_rule(_kept, f"+-{KEPT_TOL} variants ({KEPT_TOL / PAPER_VARIANTS:.0%} of {PAPER_VARIANTS})",
                            ERROR_SCALE),
                      "variants generated", PAPER_VARIANTS, decide=_kept_at_the_papers_budget),
        "C03": Values(abs_tol=5.0, unit="pp", keys=("percent",), part=ERROR_SCALE),
        "C04": Inconsistent(c.variant_counts, ByConstruction("the profile sets the variants per base robot")),
        "C05": moments, "C06": Inconsistent(c.inertia_range, moments), "C07": ks_rule, "C08": ks_rule, "C09": ks_rule,
        "C10": ByConstruction("nothing was filtered: the kept sample is the whole one and keeps all its variance",
                              Values(abs_tol=2.0, unit="pp"), _nothing_filtered),
        "C11": Values(rel=REL, keys=("mean", "std"), part=ERROR_SCALE),
        "C12": Implausible(c.frequency_spread, Spans("range", 0.05),
                           model="a rigid body's natural frequency, sqrt(stiffness / inertia), with Algorithm 1's ranges"),
        "C13": Inconsistent(c.every(c.labelling_steps, c.labelling_time),
                            AtMost("seconds", "s", measured_key="seconds_at_128_evals")),
        "C14": Equals("every generated variant passes both checks the paper names: M(q) positive definite (which "
                      "positively scaled inertias guarantee) and the energy drift (which only a run can tell)"),
        "C15": Inconsistent(c.augmented_nmae, _rule(_augmentation, "augmentation's relative cut of the NMAE over "
                                                                   f"varying label columns within +-{AUGMENT_PP:g} pp of "
                                                                   "the paper's")),
        "C16": Values(abs_tol=1.0, unit="pp"),
        "C17": Values(abs_tol=1.0, unit="pp"),
        "C18": Inconsistent(c.parameter_count, ByConstruction(
            "architecture arithmetic: the count follows from the layer sizes the paper prints",
            _rule(_parameters, f"the paper's network with one Franka head within +-{PARAMETERS_REL:.0%} of either "
                               "printed count"), show=True)),
        "C19": AtMost("ms", "ms"),
        "C20": Inconsistent(c.meta_minutes, Budget(AtMost("minutes", "min"), "labelled samples", PAPER_SAMPLES,
                                                   decide=_minutes_at_the_papers_budget)),
        "C21": Values(rel=REL, part=ERROR_SCALE, scope=ZERO_SHOT),
        "C22": Inconsistent(c.franka_table, Budget(table, **ppo, **before)),
        "C23": Inconsistent(c.laikago_table, Budget(table, **ppo, **before)),
        "C24": Budget(Values(rel=REL, pp_index="improvement", pp_tol=PP, part=ERROR_SCALE), **ppo, **before),
        "C25": Budget(_rule(_per_joint, f"within +-{REL:.0%} of each joint's value, {AS_PRINTED}", ERROR_SCALE), **ppo,
                      independent=_per_joint_before, part=BEFORE_RL),
        "C26": Inconsistent(c.laikago_joint_row, Budget(Uninformative(Values(abs_tol=1, unit="joints", part=RL_GAIN),
                                                                      _coin_flips, "a coin flip per joint"), **ppo)),
        "C27": Inconsistent(c.weighted_improvement, Budget(Values(abs_tol=2.0, unit="pp", part=RL_GAIN,
                                                                  scope=AS_PRINTED + "; DOF-weighted"), **ppo)),
        "C28": Inconsistent(c.ppo_minutes, _rule(_fps, f"PPO's environment steps per second at least {1 - REL:.0%} of the "
                                                       "paper's (its own minutes disagree: C28's arithmetic)")),
        "C29": Budget(_rule(_subsets, f"MAE within +-{REL:.0%}, improvement +-{PP:g} pp, diverged runs "
                                      f"+-{SUBSET_DIVERGED_TOL}, per subset"), "PPO steps per run", PPO_STEPS[1],
                      independent=_subsets_before, part=BEFORE_RL, independent_rule=Values(rel=REL, part=ERROR_SCALE)),
        "C30": Budget(_rule(_converges, f"converges when the from-scratch run is stable and its best validation MAE "
                                        f"moves under {CONVERGE_REL:.0%} in the last {PLATEAU:.0%} of its steps"), **ppo),
        "C31": _rule(_latency, "at most the paper's ms, each side measured"),
        "C32": Inconsistent(c.robustness_table, Budget(replace(table, scope=table.scope + "; the no-disturbance "
                                                               "row is Table 2's (C22)"), **ppo, **before)),
        "C33": Budget(InsideCI(("mean", "std"), path="percent", margin=REL, part=RL_GAIN), **ppo),
        "C34": Inconsistent(c.representative_seed, ByConstruction("the representative seed is the median seed, by a "
                                                                  "rule fixed in advance")),
        "C35": Budget(_rule(_every_scenario, "on Franka, every scenario's 95 % CI of the paired improvement over seeds "
                                             "lies above 0", RL_GAIN), **ppo),
        "C36": Inconsistent(c.cv_gain_order,
                            Budget(_rule(_rank, "Spearman's rho of RL gain on baseline-error CV: 95 % CI above 0", RL_GAIN),
                                   **ppo)),
        "C37": Inconsistent(c.low_error_platforms,
                            Budget(_rule(_gains_little, "RL improves less than 5 % on every platform below 5 deg per "
                                                        "joint", RL_GAIN), **ppo)),
        "C38": Inconsistent(c.de_cost, _rule(_cost_order, "Meta+RL at most the paper's minutes and cheaper than DE per "
                                                          "platform, both at the paper's budgets")),
        "C39": Inconsistent(c.pipeline_hours, AtMost("hours", "h", measured_key="paper_profile_projected_hours_8_cores")),
        "C40": Interval("range", "franka", "deg", part=ERROR_SCALE, scope=ZERO_SHOT),
    }


#: How each claim is judged (`lfpid.book.rules`); `RULES[cid].tolerance` says with what tolerance.
RULES: dict = _rules()
#: The claims whose measurement is a time taken on the build machine (labelling seconds, model and
#: policy latency, training minutes, PPO's speed, the cost of Meta+RL against DE, the paper
#: profile's projected hours): two builds of the same code agree on everything else.
WALL_CLOCK = frozenset({"C13", "C19", "C20", "C28", "C31", "C38", "C39"})


def _per_joint_released(paper, m):
    """Table 4 against the released setting's per-joint MAE, every joint: the released code counts
    a finger's m x 180/pi as "degrees", and so does the paper's table."""
    rows = {r: paper[r] for r in m if r in paper and isinstance(m[r], dict)}
    v = rules.Values(rel=REL).judge(rows, {r: m[r]["mae"] for r in rows})
    return (None if v.verdict == rules.NOT_MEASURABLE else v.verdict == rules.REPRODUCED), v.note


def _per_joint_released_before(paper, m):
    return ({r: [[row[0]] for row in v] for r, v in paper.items()},
            {r: {"mae": [[row[0]] for row in v["mae"]]} for r, v in m.items() if isinstance(v, dict) and "mae" in v})


#: The claims judged in the released setting too (chapter 09_released): its figures by the rule of
#: the book's column, C25 over every joint (a finger as the paper's "degrees").
RELEASED_RULES: dict = {
    **{cid: RULES[cid] for cid in ("C21", "C22", "C23", "C24", "C26", "C27", "C40")},
    "C25": Budget(_rule(_per_joint_released, f"within +-{REL:.0%} of each joint's value, every joint (a finger's "
                                                   "m x 180/pi as the paper's degrees)"),
                        *PPO_STEPS, independent=_per_joint_released_before, part=BEFORE_RL),
}


def judge(cid: str, paper, measured) -> rules.Verdict:
    """The verdict on claim `cid` by its rule in RULES, from its measured value."""
    return qualifiers.judge(RULES[cid], paper, measured, paper_claims())
