# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: lfpid (.venv)
#     language: python
#     name: lfpid
# ---

# %% [markdown]
# # What the meta-network is worth: zero-shot tuning and warm starts on robots no training saw
#
# The paper's title promises *cross-platform* tuning, and its thesis is that meta-learning gives a
# useful initialisation. A practitioner runs `lfpid tune` on a robot of their own. This chapter
# goes beyond the paper to test both. It draws a test zoo of procedurally generated robots from zoo
# seeds that no training and no choice ever used: industrial-size arms and legged bodies,
# hobby-servo arms, hands of many light joints and long chains (`lfpid.zoo`). On every robot, and
# on the three platforms, it runs the controllers of the book on the same fresh references:
#
# - **Meta-LF-PID**: the meta-network of {doc}`05_meta_training`, zero-shot, through the
#   stability check that `lfpid tune` applies (a refusal counts as a failure);
# - **Meta-LF-PID (widened)**: the same network trained on a set widened towards real robots
#   (below), checked alike;
# - **default PID**, **manual fuzzy-PID** and **Z-N**: the baselines, brought up as a careful
#   engineer would on a new robot, through the same check and back-off;
# - **DE**: the labelling optimiser of {doc}`03_labelling`, tuned on that robot at the labelling
#   budget, the per-robot optimum the zero-shot predictions are measured against.
#
# Of the two networks, a validation zoo chooses the one `lfpid tune` ships. The chapter then runs
# the search of `lfpid tune --budget` from four starts and counts what a warm start at the
# prediction saves. A run that diverges counts as failed, and a controller's MAE on a robot exists
# only when all its runs stayed stable. A robot whose effort or speed limits cannot do the task is
# counted apart. Leave-one-platform-out stays in {doc}`05_meta_training`.

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %% tags=["hide-input"]
from dataclasses import replace

import numpy as np
import pandas as pd

from lfpid import acceptance, seeds, transfer, widening, worth
from lfpid.rate import DT
from lfpid.artifacts import read_json
from lfpid.book import transferplot
from lfpid.book.chapter import Chapter
from lfpid.book.findings.beyond import beyond_findings
from lfpid.profile import load_profile
from lfpid.dataset import load_dataset
from lfpid.meta import MetaModel, TrainConfig, train
from lfpid.synthesis import read_variants
from lfpid.zoo import generate

ch = Chapter("11_beyond", profile, seed, artifacts)
ch.banner()
sz, cfg = ch.sizes, ch.config
meta = MetaModel.load(ch.upstream("05_meta_training") / "meta.pt")
zoo = generate(sz.robots, seeds.test_zoo_seed(seed), ch.dir / "zoo", transfer.ZOO_KINDS)

# %% [markdown]
# ## The test zoo
#
# Every robot passed the validity checks of {doc}`02_synthesis`. Joint friction and damping are 0
# or a share of the gravity load a joint carries; the largest friction in this zoo is
# {glue:text}`zoo-friction:.2f` N m and the largest damping {glue:text}`zoo-damping:.2f` N m s/rad,
# against at most {glue:text}`paper-friction:.2f` N m and {glue:text}`paper-damping:.2f` N m s/rad in
# the paper's variants. Effort limits are sized from the task (the gravity
# load plus the torque of the fastest reference), or 0 or absent: {glue:text}`zoo-fallback:d` of the
# {glue:text}`zoo-size:d` robots have a joint whose limit is the fallback of `lfpid.robots`
# ({glue:text}`effort-margin:.1f` times the torque the fastest reference asks of it). Like real
# URDFs, {glue:text}`zoo-quirky:d` carry a quirk: a massless frame on a fixed joint (a link without
# `<inertial>`, loaded massless), a link of zero inertia, or a joint that mimics its parent
# (PyBullet ignores `<mimic>`, so it is controlled as one more joint). The kinds:
# {glue:text}`zoo-kinds`.

# %%
robots = pd.DataFrame([{"robot": e["name"], "kind": e["kind"], "DOF": e["n_dof"], "prismatic": e["prismatic"],
                        "continuous": e["continuous"], "mimic": e["mimic"], "massless frames": e["dummy_links"],
                        "point masses": e["point_masses"],
                        "effort 0 / absent": e["efforts"]["zero"] + e["efforts"]["absent"],
                        "mass (kg)": e["features"]["m_total"], "reach (m)": e["features"]["L_reach"],
                        "friction max": e["friction"], "damping max": e["damping"]} for e in zoo])
robots.set_index("robot").style.format(precision=3)

# %% [markdown]
# ## Training that covers real robots
#
# The paper's variants draw joint friction and damping from narrow ranges (`synthesis.RANGES`),
# which real URDFs leave far behind. The widened training set adds, to the controllable variants
# that {doc}`05_meta_training` trained on, platform variants whose friction reaches
# {glue:text}`wide-friction:.1f` N m and damping {glue:text}`wide-damping:.1f` N m s/rad
# (`synthesis.WIDE_RANGES`, the other factors as in the paper), and robots of a training zoo of the
# test zoo's mix of kinds, drawn from zoo seeds apart from every test zoo. Both are labelled by the same optimiser and
# budget, and filtered by the controllability rule of {doc}`04_filtering_stats`. The widened
# network is trained exactly as the book's, with the same epochs, patience and split.

# %%
syn, lab = ch.upstream("02_synthesis"), ch.upstream("03_labelling")
kept = set(read_json(ch.upstream("04_filtering_stats") / "summary.json")["kept_ids"])
book_samples = load_dataset([lab / r for r in ch.synthesised_robots()], [syn / r for r in ch.synthesised_robots()],
                            ids=kept)
folders = widening.training_set(ch.dir / "training", list(cfg.synthesis.robots), sz.wide_variants,
                                        sz.train_robots, cfg.labelling.budget, seed, sz.workers, ch.scheduler)
controllable = widening.controllable(folders, cfg.filtering_stats.threshold_deg)
new_samples = load_dataset(folders, ids=controllable)
config = TrainConfig(epochs=cfg.meta_training.epochs, patience=cfg.meta_training.patience, seed=seed)
widened = train(book_samples + new_samples, replace(config, head="joint"))
widened.save(ch.dir / "meta_widened.pt")
ids = {f"{f.parent.name}/{f.name}": {v["id"] for v in read_variants(f)} for f in folders}
pd.DataFrame([{"set": "the book's kept variants (chapter 05)", "labelled": len(kept), "kept": len(book_samples)},
              *[{"set": name, "labelled": len(i), "kept": len(i & controllable)} for name, i in ids.items()]])

# %% [markdown]
# ## The model `lfpid tune` ships
#
# The two networks are candidates for the model `lfpid tune` uses when it is given none. The choice
# is made on a validation zoo of {glue:text}`val-size:d` robots of the same mix, drawn from zoo seeds
# apart from the test and training zoos (`seeds.validation_zoo_seed`), so that no test robot steers
# it. On each validation robot each candidate's zero-shot prediction goes through the stability
# check and runs on fresh references beside the default PID. The rule (`transfer.choose`) takes
# the candidate that fails (refused or diverged) on the fewest validation robots, then the smallest
# median MAE over the default PID's.

# %%
val = generate(sz.validation_robots, seeds.validation_zoo_seed(seed), ch.dir / "validation_zoo", transfer.ZOO_KINDS)
WIDE = "Meta-LF-PID (widened)"
candidates = {transfer.TUNED: meta, WIDE: widened}
val_rows = transfer.study([str(ch.dir / "validation_zoo" / e["file"]) for e in val],
                          {name: m.predict for name, m in candidates.items()}, ch.dir / "validation",
                          cfg.labelling.budget, seed, sz.references, sz.steps, workers=sz.workers,
                          scheduler=ch.scheduler, baselines=False)
choice = transfer.choose(val_rows, list(candidates))
shipped = candidates[choice.model]
shipped.save(ch.dir / "meta_shipped.pt")
pd.DataFrame({"median MAE / default PID's": choice.median_ratio, "validation robots failed": choice.failed})

# %% [markdown]
# The model shipped is **{glue:text}`shipped-model`**: it failed on {glue:text}`shipped-failed:d`
# validation robots, and its median MAE there is {glue:text}`shipped-ratio:.2f` times the default
# PID's. `make model` exports it from this chapter's artifacts into the package
# (`lfpid/data/meta.npz`) with the commit, profile, seed and sha256 it came from (`lfpid.shipped`).

# %%
urdfs = [str(ch.dir / "zoo" / e["file"]) for e in zoo] + list(cfg.platforms.robots)
rows = transfer.study(urdfs, {name: m.predict for name, m in candidates.items()}, ch.dir, cfg.labelling.budget,
                      seed, sz.references, sz.steps, workers=sz.workers, scheduler=ch.scheduler)
kinds = {e["name"]: e["kind"] for e in zoo}
zoo_rows = [r for r in rows if r.robot in kinds]
df = transfer.frame(rows, kinds)
names = transfer.controller_names(rows)

# %% [markdown]
# ## Stability per controller
#
# A robot counts as stable for a controller when the check passed it and every one of its runs
# stayed stable. The check's refusals and the runs that diverged after it are counted apart.

# %%
rates = transfer.stability_rates(rows)
pd.DataFrame(rates).T.style.format({"stable run share": "{:.0%}"}, precision=0)

# %%

# %% [markdown]
# Of the {glue:text}`n-robots:d` robots ({glue:text}`n-zoo:d` from the test zoo, and the
# platforms), the checked Meta-LF-PID was stable on every run on {glue:text}`meta-stable:d`; the
# check refused it on {glue:text}`meta-refused:d`, and {glue:text}`meta-diverged:d` of its runs
# diverged after passing the check. The widened network was stable on {glue:text}`wide-stable:d`,
# the default PID on {glue:text}`pid-stable:d`, the manual fuzzy-PID on {glue:text}`fuzzy-stable:d`,
# Z-N on {glue:text}`zn-stable:d` and DE on {glue:text}`de-stable:d`. A refusal says that no
# back-off of that controller's loop (its bandwidth scaled by {glue:text}`backoff:.1f` up to
# {glue:text}`max-backoffs:d` times) held the robot
# through the check; the table of misses below gives, for the zero-shot network, the run, joint
# and criterion that failed.
#
# {glue:text}`n-infeasible:d` of the robots cannot do the paper's task at all: a joint's effort or
# velocity limit lies below what some reference of the check asks (`lfpid.feasibility`), and no
# controller can track there. They stay in the stability counts and are kept out of every ratio
# and goal below:

# %%
infeasible = [{"robot": r.robot, "why": r.infeasible.split(": ", 1)[-1]} for r in rows if r.infeasible]
pd.DataFrame(infeasible).set_index("robot") if infeasible else "every robot can do the paper's task"

# %% [markdown]
# ## The engineer's acceptance test
#
# The check asks that a controller neither diverge nor fail to track. An engineer about to deploy
# it asks more (`lfpid.acceptance`): the loop linearised at the nominal pose and
# {glue:text}`accept-poses:d` test poses, the joints coupled through the full mass matrix, at the
# controller's {glue:text}`accept-rate:.0f` Hz with {glue:text}`accept-delay:d` sample(s) of
# actuation delay, must be stable with a multiloop disk phase margin of at least
# {glue:text}`accept-pm:.0f` deg and every dominant pole damped at least
# {glue:text}`accept-damping:.2f`; each joint's step, from a settled hold and with the same delay in
# the simulation, must overshoot by at most
# {glue:text}`accept-overshoot:.0f` % and end within {glue:text}`accept-sse:.0f` % of its target; a
# hold at the nominal pose may spend at most {glue:text}`accept-clamp:.0%` of its time at an effort
# limit. Every controller the check passed, on every robot, through that test (the medians over
# the robots it was judged on; the first failure is the criterion named most often first):

# %%
crit = acceptance.DEFAULT
ch.glue_all({"accept-poses": acceptance.POSES, "accept-rate": 1 / DT, "accept-delay": crit.delay,
             "accept-pm": crit.phase_margin_deg, "accept-damping": crit.damping,
             "accept-overshoot": crit.overshoot_pct, "accept-sse": crit.steady_state_pct,
             "accept-clamp": crit.clamp_share})
accept_rows = transfer.acceptance_table(rows, names)
by_name = {line["controller"]: line for line in accept_rows}
for key, name in (("meta", transfer.TUNED), ("pid", "default PID"), ("de", "DE")):
    ch.glue(f"judged-{key}", by_name[name]["passed the check"])
    ch.glue(f"accepted-{key}", by_name[name]["accepted"])
pd.DataFrame(accept_rows).set_index("controller").style.format(precision=2)

# %% [markdown]
# The test accepts the zero-shot Meta-LF-PID on {glue:text}`accepted-meta:d` of the
# {glue:text}`judged-meta:d` robots the check passed it on, the default PID on
# {glue:text}`accepted-pid:d` of {glue:text}`judged-pid:d`, and DE, the optimum of the paper's
# objective, on {glue:text}`accepted-de:d` of {glue:text}`judged-de:d`. That objective, the
# tracking error in a noise-free, delay-free {glue:text}`accept-rate:.0f` Hz simulation, prefers
# the stiffest loop that stays bounded, and says nothing of the margin that loop keeps against a sample of delay; the
# table measures it. The controllers this chapter compares are those of the paper's method and
# its baselines, checked but not commissioned into the acceptance test (which `lfpid tune --accept`
# does, `lfpid.commissioning`).

# %% [markdown]
#
# ## MAE against per-robot DE
#
# Each controller's MAE over DE's on the same robot and references, across the test zoo: a curve
# that reaches 1 to the left of the dashed line has every robot within the goal's factor of DE.

# %%
on_zoo = df[(df.kind != "platform") & df.feasible]
ratios = {c: on_zoo[f"{c} /DE"].to_numpy(float) for c in names[:-1]}
ch.glue("fig-ratio", transferplot.ratio_ecdf(ratios, transfer.GOAL_RATIO))
medians = {c: float(np.nanmedian(r)) if np.isfinite(r).any() else np.inf for c, r in ratios.items()}

# %% [markdown]
# ```{glue:figure} fig-ratio
# :name: fig-beyond-ratio
# :alt: Cumulative distribution curves of each controller's MAE ratio to DE on a log axis
#
# The MAE of each controller over DE's on each test-zoo robot, as the share of robots at or below
# a ratio (log axis). A robot where the controller failed keeps its curve below 1.
# ```
#
# The median ratio to DE is {glue:text}`meta-median-ratio:.2f` for the zero-shot Meta-LF-PID,
# {glue:text}`wide-median-ratio:.2f` for the widened one and {glue:text}`pid-median-ratio:.2f` for
# the default PID.
#
# ## By DOF count and by friction

# %%
ch.glue("fig-features", transferplot.ratio_by_feature(on_zoo, [transfer.TUNED, WIDE, "default PID"]))
on_zoo.groupby("DOF")[[f"{c} /DE" for c in names[:-1]]].median().style.format(precision=2)

# %% [markdown]
# ```{glue:figure} fig-features
# :name: fig-beyond-features
# :alt: Two scatter plots of the MAE ratio to DE against the number of joints and the largest friction
#
# The two Meta-LF-PIDs' and the default PID's MAE over DE's per test-zoo robot, against the number
# of joints (left) and the largest joint friction (right). Crosses at the top edge are robots
# where the controller failed.
# ```
#
# The table gives the median ratio per DOF count. Every robot, platforms included, with its MAE
# per controller (deg; "failed" where it failed):

# %%
df.set_index("robot")[["kind", "DOF", "friction max", "damping max", *names]].style.format(
    precision=3, na_rep="failed")

# %% [markdown]
# Per class of robot, over the feasible ones: the two networks' and the default PID's MAE over DE's
# (quartiles; a failure ranks as infinitely worse), and the share of robots on which each network
# is at least as good as the default PID.

# %%
shown = [transfer.TUNED, WIDE, "default PID"]
pd.DataFrame(transfer.class_table(rows, kinds, shown)).set_index("class").style.format(
    {f"{c} >= default PID": "{:.0%}" for c in shown[:2]})

# %% [markdown]
# ## Where zero-shot fails, and why
#
# Every robot where the zero-shot Meta-LF-PID misses one of the goals below: refused by the
# check (the check's line says which run, joint and criterion), diverged, worse than the default
# PID, or beyond the goal's factor of DE.

# %%
features = {e["name"]: {"kind": e["kind"], "friction max": e["friction"]} for e in zoo}
misses = pd.DataFrame(transfer.zero_shot_failures(rows, features))
misses.set_index("robot").style.format(precision=3) if len(misses) else "zero-shot misses no goal on any robot"

# %% [markdown]
# {glue:text}`n-misses:d` robots miss a goal.
#
# ## The goals, and what the widened training changes
#
# The goals are judged for both networks: no divergence of a checked controller on any robot,
# at least the default PID's MAE on every robot, and within the goal's factor of DE on at least
# the goal's share of the test zoo.

# %%
g = {c: (transfer.goals(rows, c), transfer.goals(zoo_rows, c)) for c in (transfer.TUNED, WIDE)}
goal_table = pd.concat({c: pd.DataFrame(transfer.goal_rows(*g[c])).set_index("goal") for c in g}, axis=1)
goal_table

# %% [markdown]
# The book's network meets {glue:text}`goals-met:d` of the {glue:text}`n-goals:d` goals at this profile, the widened
# one {glue:text}`wide-goals-met:d`. On the three platforms the two networks compare as follows
# (MAE in degrees on the same fresh references):

# %%
df[df.kind == "platform"].set_index("robot")[[transfer.TUNED, WIDE, "default PID", "DE"]].style.format(
    precision=3, na_rep="failed")

# %% [markdown]
# ## What a search from each start buys
#
# Zero-shot is one prediction; `lfpid tune --budget` searches from it. Whether the network is worth
# having shows in how fast a search from its prediction gets where DE from scratch gets. On the
# first {glue:text}`curve-robots:d` test robots, the search of `lfpid tune --budget` runs for
# {glue:text}`curve-evals:d` evaluations (this profile's labelling budget; the paper's is
# {glue:text}`paper-evals:d`) from the shipped model's prediction, from the default PID, and from
# DE's latin hypercube, all on the same objective and stream (`lfpid.worth`). The figures give
# each start's best score so far, and its MAE on fresh references, over DE from scratch's final one.

# %%
paper_evals, curve_evals = load_profile("paper").labelling.budget.evals, cfg.labelling.budget.evals
curve_urdfs = [str(ch.dir / "zoo" / e["file"]) for e in zoo][:sz.curve_robots]
curves = worth.study(curve_urdfs, shipped.predict, ch.dir, curve_evals, (paper_evals, curve_evals), seed,
                     sz.references, sz.steps, workers=sz.workers, scheduler=ch.scheduler)
score_ratio, zero_score, evals = worth.ratios(curves)
mae_ratio, zero_mae, marks = worth.ratios(curves, "mae_deg")
ch.glue("fig-curves", transferplot.budget_curves({s: worth.quartile_band(r) for s, r in score_ratio.items()}, evals,
                                                 worth.quartile_band(zero_score), worth.REACH))
ch.glue("fig-curves-mae", transferplot.budget_curves({s: worth.quartile_band(r) for s, r in mae_ratio.items()}, marks,
                                                     worth.quartile_band(zero_mae), worth.REACH,
                                                     ylabel="MAE / DE from scratch's final MAE"))
worth_summary = worth.summary(curves)

# %% [markdown]
# ```{glue:figure} fig-curves
# :name: fig-beyond-curves
# :alt: Median ratio of the best search score to DE's final score against evaluations, per start
#
# The best score so far of each start over DE from scratch's final score (median over robots,
# interquartile band, log axis), against the evaluations spent; the diamond at 0 is the zero-shot
# prediction, the dashed line {glue:text}`reach:.1f` times DE's final score.
# ```
#
# ```{glue:figure} fig-curves-mae
# :name: fig-beyond-curves-mae
# :alt: Median ratio of MAE on fresh references to DE's final MAE at a few checkpoints, per start
#
# The same searches' best controllers at a few checkpoints, by their MAE on
# {glue:text}`curve-refs:d` fresh references over DE from scratch's final one (a diverged run
# counts as infinitely worse).
# ```
#
# The zero-shot prediction scores {glue:text}`zero-median-score:.2f` times DE's final score in the
# median. To come within {glue:text}`reach:.1f` times DE's final score, a search warm-started at
# the prediction needs in the median {glue:text}`warm-saved:.0f` evaluations fewer than DE from
# scratch (it got there on {glue:text}`warm-reached:d` of {glue:text}`curve-robots:d` robots);
# warm-started at the default PID, which needs no network, {glue:text}`pid-saved:.0f` fewer (on
# {glue:text}`pid-reached:d`). A start that never gets there counts as having spent the whole
# search; a negative count means it took longer than DE from scratch.
#
# ## What each start costs
#
# Wall time here, on a machine the other worker shares: the zero-shot prediction costs its
# stability check, each search its evaluations. The paper puts DE from scratch at
# {glue:text}`paper-de-min` min per platform (App C).

# %%
check_s = np.array([r.controllers[transfer.TUNED].check_seconds for r in rows])
costs = pd.DataFrame([{"start": worth.ZERO_SHOT, "what": "the stability check", "median s": np.median(check_s),
                       "max s": check_s.max()},
                      *[{"start": s, "what": f"{curve_evals} evaluations",
                         "median s": worth_summary["seconds"][s],
                         "max s": max(c[s]["seconds"][-1] for c in curves)} for s in worth.STARTS]])
costs.set_index("start").style.format(precision=2)

# %% [markdown]
# DE from scratch at this budget takes {glue:text}`de-seconds:.1f` s per robot in the median here.

# %% tags=["hide-input"]
found = beyond_findings(robots, choice, len(val), len(rows), len(zoo_rows), rates, WIDE, len(infeasible), medians,
                        len(misses), len(goal_table), {c: int(goal_table[(c, "met")].sum()) for c in (transfer.TUNED, WIDE)},
                        worth_summary, len(curves), curve_evals, paper_evals, zero_score, check_s)
ch.glue_record(found)
_ = ch.summary({"check_seconds": {"median": float(np.median(check_s)), "max": float(check_s.max())},
                "rates": rates, "goals": {c: {"all": a, "zoo": z} for c, (a, z) in g.items()}, "median_ratio": medians,
                "training": {"book_samples": len(book_samples), "new_samples": len(new_samples)},
                "shipped": {"model": choice.model, "file": "meta_shipped.pt", "why": choice.why},
                "validation": {"median_ratio": choice.median_ratio, "failed": choice.failed},
                "classes": transfer.class_table(rows, kinds, names[:-1]), "curves": worth_summary,
                "infeasible": infeasible,
                "rows": [{k: v for k, v in r.as_record().items() if k != "urdf"} for r in rows]})
