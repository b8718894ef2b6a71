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
# # Across pipeline seeds
#
# Every other chapter of this book comes from one pipeline seed: its variants, labels, training
# split, meta-network, PPO runs, references and disturbances. This page asks of each verdict of
# the claims ledger ({doc}`10_claims`) whether it holds for another seed. It reads the ledger of
# every seed built for this profile (`make seeds SEEDS="0 1 2"` builds them; `lfpid.seeds` keeps
# their random streams apart by construction), and sets them side by side: the verdicts, the
# spread of the measured values, and the headline effects with one point per seed.

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %% tags=["hide-input"]
import numpy as np
from IPython.display import display

from lfpid.book.chapter import Chapter
from lfpid.book.claims import claims_table
from lfpid.book.replication import (across_seeds, builds, headline, headline_figure, ledgers, moving, seeds_table, shown,
                                    spread_table, stability_counts, verdict_display, verdict_table)

ch = Chapter("12_across_seeds", profile, seed, artifacts)
ch.banner()
by_seed = ledgers(artifacts, profile)
stamps = builds(artifacts, profile)
seeds_table(by_seed, stamps)

# %% [markdown]
# The ledgers of {glue:text}`n-seeds:d` pipeline seeds of this profile were found
# (seeds {glue:text}`seeds`). {glue:text}`coverage`
#
# ## The verdicts, seed by seed
#
# A claim is *stable* when every seed gives it the same verdict and its measurement says the same
# thing on every seed. The second condition matters for the verdicts "inconsistent in the paper"
# and "below the paper's budget": the paper's arithmetic and the profile set them, identically for
# every seed, and the ledger states beside them what the measurement alone earns (its measured
# side, shown after the verdict, "measured: ...", where it differs).

# %%
verdicts = verdict_table(by_seed)
counts = stability_counts(verdicts, next(iter(by_seed)))
verdict_display(verdicts).style.set_properties(**{"text-align": "left"})

# %% [markdown]
# Of the {glue:text}`n-claims:d` claims, {glue:text}`n-stable:d` keep their verdict on every seed
# built; the verdict of {glue:text}`n-unstable:d` depends on the seed: {glue:text}`unstable`. Per
# verdict class of the first seed:

# %%
counts

# %% [markdown]
# ## How far the measured values move
#
# Per claim, every number of its measured value (the ledger's "measured", flattened: "franka" is
# the Franka figure, "MAE[2]" the third entry of the MAE list) over the seeds that measured it: the
# median, the range (also relative to the median), and, where at least {glue:text}`ci-min:d` seeds
# were built, a 95 % percentile-bootstrap interval of the median. A value that diverged on a seed
# is not finite there; it is counted, never dropped silently. Of the {glue:text}`n-figures:d`
# figures, {glue:text}`n-moving:d` differ between seeds or are not finite on one; they are listed
# below (open the cell's output), and the others are the same on every seed.

# %% tags=["hide-output"]
spread = spread_table(by_seed, np.random.default_rng(seed))
shown(moving(spread)).style.format(precision=3, na_rep="-").format({"relative range": "{:.0%}"}, na_rep="-")

# %% [markdown]
# ## The headline effects, one point per seed
#
# The zero-shot MAE of Meta-LF-PID on each platform (claim C21, {doc}`05_meta_training`) and the
# improvement RL adds to it in each disturbance scenario (claim C35, {doc}`07_robustness`), each
# pipeline seed one marker ({numref}`fig-across-seeds`).

# %%
points = headline(by_seed)
ch.glue("fig-across-seeds", headline_figure(points))

# %% tags=["hide-input"]
found = across_seeds(stamps, verdicts, spread, points)
ch.glue_record(found)
_ = ch.summary({"seeds": list(by_seed), "stable": found.n_stable, "claims": found.n_claims,
                "unstable": list(found.unstable_ids), "counts": counts["stable on every seed"].to_dict()})

# %% [markdown]
# ```{glue:figure} fig-across-seeds
# :name: fig-across-seeds
# :alt: Left, zero-shot MAE (deg) per platform; then RL improvement (%) per scenario, a panel per platform; a marker per seed.
#
# The headline effects per pipeline seed. Left: zero-shot Meta-LF-PID MAE (deg) per platform.
# Then, per platform: RL improvement (%) per scenario; the grey line is no improvement.
# {glue:text}`n-missing:d` values were not finite and are not drawn.
# ```
#
# ## Each seed's ledger
#
# The claims ledger of every seed built, as {doc}`10_claims` gives it for the seed of this book
# (open the cell's output).

# %% tags=["hide-output"]
for s in by_seed:
    display(claims_table({}, by_seed[s]).style.set_caption(f"Seed {s}").set_properties(**{"text-align": "left"}))
