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
# # Physics-constrained synthesis
#
# This chapter generates the virtual robots of Algorithm 1 (Sec 3.3.1): for each base robot,
# variants whose link masses, inertias and lengths are scaled and whose joints get new friction and
# damping. Every variant is written as its own URDF and put through the validity checks of
# App B.1-B.2 before anything is labelled. It regenerates claims C01, C04, C12 and C14.

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %%
import pandas as pd

from lfpid import plots
from lfpid.chapter import Chapter
from lfpid.robots import load_robot
from lfpid.synthesis import RANGES, natural_frequency_bound, stale_dynamics_drift, synthesize

ch = Chapter("02_synthesis", profile, seed, artifacts)
ch.banner()

# %% [markdown]
# ## Drawing and writing the variants
#
# Per variant, one draw of each factor of Algorithm 1 for the whole robot:

# %%
pd.DataFrame(RANGES, index=["low", "high"]).T

# %% [markdown]
# Masses and inertia tensors of every link are scaled (a positive scale keeps a tensor positive
# definite and within the triangle inequality), every joint origin and centre-of-mass offset is
# scaled by the length factor, and each movable joint's `<dynamics>` gets the drawn friction and
# damping. Variant $m$ of a robot draws from the random stream $(\text{seed}, m)$, so the same seed
# gives the same variants whatever the count. The base robot itself joins its variants, as in the
# paper's 300 + 3.

# %%
variants = {name: synthesize(name, ch.sizes.count, seed, ch.dir / name) for name in ch.sizes.robots}
records = [dict(v, robot=name) for name, vs in variants.items() for v in vs]
checks = ("mass_matrix_pd", "joint_limits", "energy_drift", "inertia_physical")
summary = pd.DataFrame({
    name: {"generated": len(vs), **{c: sum(v["checks"][c]["passed"] for v in vs) for c in checks}}
    for name, vs in variants.items()}).T
summary.loc["total"] = summary.sum()
summary

# %% [markdown]
# Counts of variants passing each check: $M(q) \succ 0$ at 100 random configurations
# ($\lambda_{min} > 10^{-6}$), joint limits ordered and random references inside them, the energy
# drift over 1000 steps at rest under gravity compensation below 1 %, and physically valid inertia
# tensors. The values behind the checks:

# %%
values = pd.DataFrame([{
    "robot": r["robot"], "id": r["id"],
    "min eig M(q)": r["checks"]["mass_matrix_pd"]["value"],
    "reference margin": r["checks"]["joint_limits"]["value"],
    "energy drift": r["checks"]["energy_drift"]["value"],
    "natural-frequency ratio": r["natural_frequency_ratio"],
    "total-mass ratio": r["m_total_ratio"]} for r in records])
values.to_csv(ch.dir / "checks.csv", index=False)
values.drop(columns="id").groupby("robot").agg(["min", "max"]).style.format("{:.3g}")

# %% [markdown]
# The energy-drift check earns its place because each variant is its own body. PyBullet's
# `calculateMassMatrix` and `calculateInverseDynamics` work on a copy of the model taken when they
# are first called, and `changeDynamics` afterwards reaches the simulation but not that copy
# (bullet3 issue 4809). Query Franka's model once, then scale its link masses by 1.1 with
# `changeDynamics` instead of a rewritten URDF: the gravity compensation computed from the model no
# longer holds the simulated robot, whose energy drifts by {glue:text}`drift-change-dynamics:.1%`
# (before the change: {glue:text}`drift-before:.1e`), against {glue:text}`drift-urdf-max:.1e` for
# the worst rewritten variant.

# %%
drift_before, drift_cd = stale_dynamics_drift(load_robot("franka"))
ch.glue_all({"drift-change-dynamics": drift_cd, "drift-before": drift_before,
             "drift-urdf-max": float(values["energy drift"].max())})

# %% [markdown]
# ## The spread of the variants
#
# {numref}`fig-synthesis-factors` shows the drawn factors, and {numref}`fig-natural-frequency` the
# natural frequency of each variant relative to its base robot: the mean over joints of
# $\sqrt{M_{ii,base}/M_{ii,variant}}$ at the nominal pose, i.e. how much faster or slower each
# joint swings under the same stiffness. The paper reports 0.8-1.3x; here the range is
# {glue:text}`nf-min:.3f`-{glue:text}`nf-max:.3f`x. The paper's own ranges bound it: an effective
# inertia is a sum of $m L^2$ terms and link inertias, so it scales by at most
# $\max(\alpha_{mass}\alpha_{length}^2, \alpha_{inertia})$ and the ratio stays within
# {glue:text}`nf-bound-lo:.3f`-{glue:text}`nf-bound-hi:.3f`x. The claimed 0.8-1.3x cannot come from
# those ranges: the claim is inconsistent with the paper's own Algorithm 1.

# %%
ch.glue("fig-synthesis-factors", plots.factor_histograms({n: [v for v in vs if v["id"] != f"{n}-base"]
                                                         for n, vs in variants.items()}))
nf = {n: [v["natural_frequency_ratio"] for v in vs] for n, vs in variants.items()}
ch.glue("fig-natural-frequency", plots.per_robot_histogram(nf, "natural-frequency ratio to the base robot"))
bound = natural_frequency_bound()
ch.glue_all({"nf-min": float(values["natural-frequency ratio"].min()), "nf-bound-lo": bound[0],
             "nf-max": float(values["natural-frequency ratio"].max()), "nf-bound-hi": bound[1]})

# %% [markdown]
# ```{glue:figure} fig-synthesis-factors
# :name: fig-synthesis-factors
#
# The perturbation factors drawn for the variants of each robot (base robots excluded).
# ```
#
# ```{glue:figure} fig-natural-frequency
# :name: fig-natural-frequency
#
# Natural-frequency ratio of each variant to its base robot (mean over joints of
# $\sqrt{M_{ii,base}/M_{ii,variant}}$ at the nominal pose).
# ```
#
# In all, {glue:text}`n-generated:d` robots were generated ({glue:text}`n-variants:d` variants and
# {glue:text}`n-base:d` base robots; the paper: 303), and {glue:text}`n-all-checks:d` passed every
# check. The paper also contradicts itself on the count per robot (150 Franka and 150 KUKA variants
# in Sec 4.2.2, 100 per robot for all three in Table A.3); this book follows Table A.3.

# %%
passed_all = int(sum(all(r["checks"][c]["passed"] for c in checks) for r in records))
ch.glue_all({"n-generated": len(records), "n-variants": len(records) - len(variants), "n-base": len(variants),
             "n-all-checks": passed_all})
_ = ch.summary({
    "generated": len(records), "generated_per_robot": {n: len(vs) for n, vs in variants.items()},
    "passed_all_checks": passed_all,
    "passed": {c: int(summary.loc["total", c]) for c in checks},
    "natural_frequency_ratio": [float(values["natural-frequency ratio"].min()),
                                float(values["natural-frequency ratio"].max())],
    "natural_frequency_bound": list(bound),
    "energy_drift_max": float(values["energy drift"].max()),
    "energy_drift_change_dynamics": drift_cd,
    "min_eig_mass_matrix": float(values["min eig M(q)"].min()),
})
