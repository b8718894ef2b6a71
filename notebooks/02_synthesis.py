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
# damping. Every variant is written as its own URDF and put through validity checks (those of
# App B.1-B.2 and two this book adds) before anything is labelled. It regenerates claims C01, C04, C12 and C14.

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %% tags=["hide-input"]
import pandas as pd

from lfpid.book import plots
from lfpid.book.chapter import Chapter
from lfpid.book.findings.synthesis import check_counts, check_values, synthesis_findings, synthesis_summary
from lfpid.robots import load_robot
from lfpid.synthesis import RANGES, stale_dynamics_drift, synthesize, velocity_limit_summary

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
# gives the same variants whatever the count. The base robot itself joins its variants, as the
# paper counts its real robots among the robots it generated (C01).

# %%
variants = {name: synthesize(name, ch.sizes.count, seed, ch.dir / name) for name in ch.sizes.robots}
counts = check_counts(variants)
counts

# %% [markdown]
# Counts of variants passing each check: `mass_matrix_pd`, $M(q) \succ 0$ at
# {glue:text}`pd-configs:d` random configurations ($\lambda_{min} >$ {glue:text}`pd-eps:.0e`);
# `velocity_limits`, the URDF's joint limits well-formed and the fastest reference inside every
# velocity limit (below); `energy_drift`, the relative energy drift over
# {glue:text}`drift-steps:d` steps at rest under gravity compensation below
# {glue:text}`drift-limit:.0%`; and `inertia_physical`, every inertia tensor positive definite and
# within the triangle inequality. Claim C14 names the first and the third (App B.1-B.2).
#
# ## Joint limits and the speed of the references
#
# The references of Sec 3.4 stay inside the joint limits by construction, so checking their
# positions could catch nothing. What can fail is what the URDF states and the references ask. A
# `<limit>` that gives a lower or an upper bound must give both, finite and ordered: PyBullet reads
# any other range as no limit, and the references would then sweep $\pm\pi$ over a joint the URDF
# meant to stop. And the fastest joint speed a reference can ask, $2\pi f_{max}$ times the largest
# amplitude it can give the joint, $\min(A_{max}, \text{usable half-range})$ with
# $A_{max} =$ {glue:text}`a-max:.1f` rad and $f_{max} =$ {glue:text}`f-max:.1f` Hz, must not exceed
# the joint's URDF velocity limit. PyBullet reports that limit but does not enforce it under torque
# control, so without the check nothing in the pipeline would notice. Per robot, the joint closest
# to its limit: its velocity limit and fastest reference speed (rad/s, or m/s for a prismatic
# joint), and `value`, their ratio (the check passes at 1 or more):

# %%
pd.DataFrame(velocity_limit_summary(variants)).T

# %% [markdown]
# Synthesis leaves the joint limits as they are, so the variants of a robot share their base
# robot's result. Robots with variants failing the check: {glue:text}`velocity-failing`. A failing
# robot is labelled and evaluated all the same, since the checks filter nothing, but the fastest of
# its references ask some joint for more speed than its URDF allows.
#
# The values behind the checks:

# %%
values = check_values(variants)
values.to_csv(ch.dir / "checks.csv", index=False)
values.drop(columns="id").groupby("robot").agg(["min", "max"]).style.format("{:.3g}")

# %% [markdown]
# Why each variant is written as its own URDF, seen through the energy-drift check. PyBullet's
# `calculateMassMatrix` and `calculateInverseDynamics` work on a copy of the model taken when they
# are first called, and `changeDynamics` afterwards reaches the simulation but not that copy
# (bullet3 issue 4809). The experiment: query Franka's model once, scale its link masses by 1.1
# with `changeDynamics` instead of a rewritten URDF, and hold the robot at rest with the gravity
# compensation computed from the model. Its energy drifts by
# {glue:text}`drift-change-dynamics:.1%` (before the change: {glue:text}`drift-before:.1e`; the
# worst rewritten variant: {glue:text}`drift-urdf-max:.1e`), and the check
# {glue:text}`drift-verdict` the changed robot.

# %%
drift = stale_dynamics_drift(load_robot("franka"))
pd.DataFrame(dict(zip(("masses as loaded", "masses x 1.1 by changeDynamics"), drift))).T

# %% [markdown]
# ## The spread of the variants
#
# {numref}`fig-synthesis-factors` shows the drawn factors, and {numref}`fig-natural-frequency` the
# natural frequency of each variant relative to its base robot: the mean over joints of
# $\sqrt{M_{ii,base}/M_{ii,variant}}$ at the nominal pose, i.e. how much faster or slower each
# joint swings under the same stiffness. The paper reports
# {glue:text}`nf-paper-lo`-{glue:text}`nf-paper-hi`x; here the range is
# {glue:text}`nf-min:.3f`-{glue:text}`nf-max:.3f`x. The paper's own ranges bound it: an effective
# inertia is a sum of $m L^2$ terms and link inertias, so it scales by at most
# $\max(\alpha_{mass}\alpha_{length}^2, \alpha_{inertia})$ and at least the min of the same, and
# the ratio stays within {glue:text}`nf-bound-lo:.3f`-{glue:text}`nf-bound-hi:.3f`x. The printed
# range {glue:text}`nf-verdict`.

# %%
ch.glue("fig-synthesis-factors", plots.factor_histograms({n: [v for v in vs if v["id"] != f"{n}-base"]
                                                         for n, vs in variants.items()}))
nf = {n: [v["natural_frequency_ratio"] for v in vs] for n, vs in variants.items()}
ch.glue("fig-natural-frequency", plots.per_robot_histogram(nf, "natural-frequency ratio to the base robot"))

# %% [markdown]
# ```{glue:figure} fig-synthesis-factors
# :name: fig-synthesis-factors
# :alt: Histograms of each perturbation factor drawn for the variants, one panel per factor
#
# The perturbation factors drawn for the variants of each robot (base robots excluded).
# ```
#
# ```{glue:figure} fig-natural-frequency
# :name: fig-natural-frequency
# :alt: Distribution of each variant's natural-frequency ratio to its base robot, per robot
#
# Natural-frequency ratio of each variant to its base robot (mean over joints of
# $\sqrt{M_{ii,base}/M_{ii,variant}}$ at the nominal pose).
# ```
#
# In all, {glue:text}`n-generated:d` robots were generated ({glue:text}`n-variants:d` variants and
# {glue:text}`n-base:d` base robots; the paper: {glue:text}`paper-generated:d`).
# {glue:text}`n-all-checks:d` passed every check, and {glue:text}`n-paper-checks:d` the two the
# paper names (C14). The paper also contradicts itself on the count per robot
# ({glue:text}`paper-franka:d` Franka and {glue:text}`paper-kuka:d` KUKA variants in Sec 4.2.2,
# {glue:text}`paper-per-robot:d` per robot for all three in Table A.3); this book follows Table A.3.

# %% tags=["hide-input"]
found = synthesis_findings(variants, values, drift)
ch.glue_record(found)
_ = ch.summary(synthesis_summary(variants, counts, values, found))
