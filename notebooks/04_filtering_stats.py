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
# # Filtering and dataset statistics
#
# This chapter applies the controllability filter of Sec 3.3.1 to the labelled variants of
# {doc}`03_labelling`. A variant is kept if its label's error is below the threshold
# ({glue:text}`threshold:.0f`° here), under the paper's minimum-per-robot rule. The chapter then
# asks whether filtering biased the dataset (KS tests, App B.3) or shrank its diversity (PCA,
# App B.4), and sets every dataset claim of the paper (C01-C14) beside what this code measured.

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %% tags=["hide-input"]
import pandas as pd

from lfpid.artifacts import read_json
from lfpid.book import plots
from lfpid.book.chapter import Chapter
from lfpid.book.claims import claims_table
from lfpid.book.findings.dataset import filtering_findings
from lfpid.book.measured import dataset_claims
from lfpid.filtering import factor_table, feature_pca, filter_table
from lfpid.labelling import labelled_variants
from lfpid.statistics import controllability_filter, error_distribution, ks_tests

ch = Chapter("04_filtering_stats", profile, seed, artifacts)
ch.banner()
syn_dir, lab_dir = ch.upstream("02_synthesis"), ch.upstream("03_labelling")
robots = ch.synthesised_robots()
records = labelled_variants([syn_dir / r for r in robots], [lab_dir / r for r in robots])

# %% [markdown]
# ## The controllability filter
#
# A variant's label error is the tracking RMSE that its label, the best LF-PID the search of
# {doc}`03_labelling` found for it, reaches on its labelling reference. The filter keeps a variant
# whose label error is below the threshold, so that the network learns from labels that track; a
# robot left with fewer than the minimum gets its best rejected variants back. Per base robot,
# the table counts the variants generated, those below the threshold, those the minimum rule
# brought back and all that were kept; the last row sums them.

# %%
threshold, minimum = ch.sizes.threshold_deg, ch.sizes.min_per_robot
filtered = controllability_filter(records, threshold, minimum)
kept = [r for r in filtered if r["kept"]]
counts = filter_table(filtered)
counts

# %% [markdown]
# With a threshold of {glue:text}`threshold:.0f`° and at least {glue:text}`minimum:d` variants per
# robot, {glue:text}`n-kept:d` of {glue:text}`n-generated:d` robots are kept and
# {glue:text}`n-rejected:d` ({glue:text}`rejected-share:.1%`) rejected. The paper rejects
# {glue:text}`paper-rejected:d` of {glue:text}`paper-generated:d`
# ({glue:text}`paper-rejected-share:.1%`). The largest label error here is {glue:text}`label-max:.2f`°, and
# {glue:text}`n-by-minimum:d` variants owe their place to the minimum rule.

# %% [markdown]
# ## Did filtering bias the dataset?
#
# Factor distributions before and after the filter ({numref}`fig-filter-factors`), and the
# two-sample KS test of each (`scipy.stats.ks_2samp`). The table gives, for the mass, inertia and
# friction factors, the mean and standard deviation over all generated robots (pre) and over the
# kept ones (post). $D$ is the largest distance between the two samples' empirical distribution
# functions, and $p$ the probability of a distance at least as large were both samples drawn from
# one distribution. When the filter removes nothing, the two samples are identical, so $D = 0$ and
# $p = 1$: no bias, trivially.

# %%
ks = ks_tests(filtered, kept)
ch.glue("fig-filter-factors", plots.factor_histograms({"pre-filter": filtered, "post-filter": kept}))
factor_table(filtered, kept, ks)

# %% [markdown]
# ```{glue:figure} fig-filter-factors
# :name: fig-filter-factors
# :alt: Histograms of the perturbation factors before and after the filter, one panel per factor
#
# Perturbation factors of all generated robots (pre-filter) and of the kept ones (post-filter).
# ```
#
# ## Did filtering shrink the feature space?
#
# App B.4: standardise the 10-D features with the pre-filter mean and standard deviation, fit a PCA
# on the pre-filter set, project both sets onto its first 8 components, and compare their
# variance. The first 8 components explain {glue:text}`pca-explained:.1%` of the pre-filter
# variance, and the post-filter set retains {glue:text}`pca-retention:.1%` of it (paper: 94.2 %).
# {numref}`fig-pca` shows the projection, coloured by base robot: whether it shows one cluster per
# base robot tells whether $n_{dof}$ and the morphology separate the robots more than the
# perturbations spread the variants of each.

# %%
pca = feature_pca(filtered, kept, k=8)
ch.glue("fig-pca", plots.pca_projection(pca.projection, pca.bases, pca.kept))

# %% [markdown]
# ```{glue:figure} fig-pca
# :name: fig-pca
# :alt: Scatter of every generated robot on two principal components, rejected robots crossed
#
# Every generated robot on the first two principal components of the standardised features;
# rejected robots (if any) are crossed.
# ```
#
# ## Error distribution of the kept labels
#
# The label error of a kept variant is the tracking RMSE its own label reaches on its labelling
# reference: the quality of the targets the meta-network learns from. The paper gives the same
# four figures for its kept labels (C11); the standard deviation is over variants, with one degree
# of freedom removed.

# %%
errors = error_distribution([r["rmse"] for r in kept])
pd.DataFrame([errors], index=["label RMSE (deg)"])

# %% [markdown]
# ## The dataset claims, paper and measured
#
# Counts the profile sets (C01, C02, C04) are shown as measured, beside the paper's, so that a
# reader can see the scale of this build; the ledger decides what can be judged at that scale.
#
# Every dataset claim of the paper beside this profile's measurement, all read from the artifacts
# of chapters 2-4. Verdicts are left to the claims ledger at the end of the book.

# %%
measured = dataset_claims(filtered, kept, ks, pca.fit, errors, read_json(syn_dir / "summary.json"),
                          read_json(lab_dir / "summary.json"), threshold_deg=threshold)
ledger = claims_table(measured)
ledger.to_csv(ch.dir / "dataset_claims.csv")
found = filtering_findings(filtered, threshold, minimum, pca.fit)
ch.glue_record(found)
_ = ch.summary({"measured": measured, "kept": found.n_kept, "generated": found.n_generated, "rejected": found.n_rejected,
                "kept_by_minimum": found.n_by_minimum,
                "kept_per_robot": counts["kept"].drop("total").to_dict(), "ks": ks,
                "pca_explained_pre": pca.fit["explained_pre"], "pca_retention": pca.fit["retention"],
                "errors": errors, "kept_ids": [r["id"] for r in kept]})
ledger.style.set_properties(**{"text-align": "left"})
