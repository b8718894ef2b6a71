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
# # Platforms and the LF-PID controller
#
# This chapter introduces the three base robots of the paper (Sec 4.1) as this code reads them
# from their URDFs, the fuzzy machinery of the LF-PID (Sec 3.1), and a first closed-loop
# comparison: a plain PID, Ziegler-Nichols and a hand-set LF-PID tracking the random sinusoids of
# Sec 3.4 on each platform, in torque control at {glue:text}`rate-hz:.0f` Hz.

# %% tags=["parameters"]
profile = "default"
seed = 0
artifacts = "artifacts"

# %% tags=["hide-input"]
import pandas as pd

from lfpid import api, responseplot, schedule, seeds
from lfpid.baselines import ziegler_nichols
from lfpid.book import plots
from lfpid.book.chapter import Chapter
from lfpid.book.findings.platforms import joint_table, platforms_findings, zn_table
from lfpid.controller import Controller, manual_fuzzy_theta
from lfpid.references import random_reference
from lfpid.robots import FEATURE_NAMES, load_robot
from lfpid.tracking import tracking_runs, tracking_table

ch = Chapter("01_platforms", profile, seed, artifacts)
ch.banner()

# %% [markdown]
# ## The three platforms
#
# Franka Panda (9 DOF, of which 2 prismatic fingers), KUKA LBR iiwa (7 DOF) and Laikago
# (12 DOF, base fixed), each loaded by PyBullet from the URDF that `pybullet_data` ships. The
# joint table lists what the controller needs per joint: type, limits (Laikago's URDF gives none),
# effort limit, and the effective inertia $M_{ii}(q_{nom})$ that sets the joint's gain unit.

# %%
robots = {name: load_robot(name) for name in ch.sizes.robots}
joints = joint_table(robots)
joints.to_csv(ch.dir / "joints.csv", index=False)
joints.style.format(precision=4).hide(axis="index")

# %% [markdown]
# Two facts of the simulator show in this table. Laikago's URDF has no joint limits
# (PyBullet reports lower > upper), so its references use $\pm\pi$. KUKA's URDF gives every joint
# a damping of 0.5 N m s/rad; PyBullet applies joint damping explicitly, and on the last link
# ($M_{77}$ = {glue:text}`last-inertia-kuka:.4f` kg m$^2$) that flips the sign of the velocity every step, so
# the joint diverges under any controller. The loader caps the simulated damping at the stability
# limit $0.9\,M_{ii}/\Delta t$ and records both values.
#
# The 10-D physical feature vector $\mathbf f = [n_{dof}, m_{total}, \mathbf I, \mathbf L,
# \mathbf r_{com}, \boldsymbol\mu]$ of Sec 3.2.1, computed from each model:

# %%
features = pd.DataFrame({name: r.features for name, r in robots.items()}).loc[list(FEATURE_NAMES)]
features.to_csv(ch.dir / "features.csv")
features.style.format(precision=4)

# %% [markdown]
# The components: number of movable joints; total mass of all links including the base (kg);
# the sums over links of the principal inertias about each link's local axes (kg m$^2$); the total
# length of the kinematic tree (sum of joint-origin offsets) and the largest distance of a link
# frame from the base at the nominal pose (m); the distance of the robot's centre of mass from the
# base (m); mean joint friction and damping from the URDF. Franka weighs
# {glue:text}`mass-franka:.1f` kg here (paper: 18 kg), Laikago {glue:text}`mass-laikago:.1f` kg
# (paper: 25 kg).

# %% [markdown]
# ## The fuzzy partitions and the gain-scheduling surface
#
# Every joint of every robot shares the same three Gaussian memberships per input
# ({numref}`fig-partitions`); what differs per joint are the input scales $s$, which map the
# joint's error state onto these partitions, and the Takagi-Sugeno consequents.

# %% tags=["hide-input"]
ch.glue("fig-partitions", plots.memberships(schedule.membership_curves()))

# %% [markdown]
# ```{glue:figure} fig-partitions
# :name: fig-partitions
# :alt: Three panels of bell-shaped membership curves N, Z and P over each normalised fuzzy input
#
# Shared Gaussian partitions (N, Z, P) of the three normalised fuzzy inputs: error, error rate,
# integral of error. Their product gives the $R = 27$ rule activations.
# ```
#
# With the textbook rule table of the manual fuzzy-PID baseline as consequents (large error:
# raise $K_p$, lower $K_i$ and $K_d$; small error: the opposite; fast error: raise $K_d$), the
# gains of the first platform's second joint (Franka's shoulder) are scheduled over the error plane
# as in {numref}`fig-surface`. Every correction stays inside $\pm\beta = \pm 50\,\%$ of the base gain.

# %%
first = next(iter(robots.values()))
ch.glue("fig-surface", plots.gain_surface(schedule.gain_surface(first, manual_fuzzy_theta(first.n_dof), joint=1)))

# %% [markdown]
# ```{glue:figure} fig-surface
# :name: fig-surface
# :alt: Three filled contour maps of the relative gain correction over normalised error and error rate
#
# Gain-scheduling surface of the hand-set LF-PID on Franka's joint 2: relative correction
# $K/\bar K - 1$ of each gain over normalised error and error rate (integral state zero).
# ```
#
# ## PID, Ziegler-Nichols and a hand-set LF-PID on each platform
#
# Three controllers track the same random sinusoids ($A \in [0.2, 0.8]$ rad scaled into the
# joint limits, $f \in [0.1, 0.5]$ Hz) on each robot: the plain PID with the default normalised
# gains ($k_p = 1$, $k_i = 0.05$, $k_d = 2$: a critically damped loop at
# $\omega_c = 40$ rad/s on every joint), Ziegler-Nichols tuned per joint by the ultimate-gain
# experiment, and the hand-set LF-PID (the same base gains, scheduled by the rule table above).
# Errors of revolute joints are in degrees; Franka's fingers are reported separately in mm.
#
# All three share the PID implementation of `lfpid.controller`, with two additions the paper
# leaves open. *Anti-windup by conditional integration*: while the torque saturates at the effort
# limit in the direction the error pushes, the integrator holds, and $|K_i \int e|$ never exceeds
# the effort limit; otherwise a saturated joint (Franka's {glue:text}`min-effort-franka:.0f` N m
# wrists) winds up and overshoots once it leaves saturation. *Derivative on measurement with a
# low-pass*: $\dot e = \dot q_{ref} -
# \dot q$ uses the simulator's joint velocity, so a reference jump gives no derivative kick, and a
# first-order filter at {glue:text}`cutoff-hz:.0f` Hz keeps the derivative path from amplifying the step-to-step
# chatter a {glue:text}`rate-hz:.0f` Hz loop can excite, at a phase lag of {glue:text}`filter-lag:.1f`° at $\omega_c$.

# %%
zn = {name: ziegler_nichols(r, seed=seed) for name, r in robots.items()}
rng = seeds.evaluation(seed)
results, traces = [], {}
for name, r in robots.items():
    controllers = {"PID": Controller.pid(r), "Z-N": zn[name].controller(r),
                   "LF-PID (hand-set)": Controller.lfpid(r, manual_fuzzy_theta(r.n_dof))}
    rows, traces[name] = tracking_runs(r, controllers, [random_reference(r, rng) for _ in range(ch.sizes.references)],
                                       ch.sizes.steps)
    results += rows
pd.DataFrame(results).to_csv(ch.dir / "tracking.csv", index=False)
table = tracking_table(results)
table.style.format(precision=3, na_rep="-")

# %% [markdown]
# Each figure of Sec 3.4 is the mean over the stable runs; "stable runs" counts the references on
# which the loop did not diverge (an error beyond $\pi$ or a joint speed beyond 50 rad/s).
# {numref}`fig-tracking` shows the error norm over time for the first reference. How the
# Ziegler-Nichols gains came about, per robot:

# %%
zn_table(zn, robots)

# %%
ch.glue("fig-tracking", plots.tracking_errors(traces))

# %% [markdown]
# ```{glue:figure} fig-tracking
# :name: fig-tracking
# :alt: Line plots, one per platform, of the tracking error norm over time for each controller
#
# Revolute-joint tracking error norm $\|e(t)\|$ (degrees, log scale) of PID, Z-N and the hand-set
# LF-PID on each platform, first reference trajectory.
# ```
#
# On Franka the plain PID reaches an MAE of {glue:text}`mae-franka-pid:.3f`°, Z-N
# {glue:text}`mae-franka-z-n:.3f`° and the hand-set LF-PID {glue:text}`mae-franka-lf-pid:.3f`°;
# on Laikago {glue:text}`mae-laikago-pid:.3f`°, {glue:text}`mae-laikago-z-n:.3f`° and
# {glue:text}`mae-laikago-lf-pid:.3f`°. A hand-set rule table is no tuning: these are starting
# points, and what the labelling stage's optimiser makes of the same structure is the subject of
# the next chapters.
#
# **Ziegler-Nichols on a sampled rigid joint.** The ultimate-gain experiment raises a P-only gain
# until the oscillation stops decaying. On a rigid joint simulated at {glue:text}`rate-hz:.0f` Hz that happens near the
# discrete stability limit (period $T_u \approx 2\Delta t$), so the classic table prescribes gains
# set by the sampling rate rather than by the plant. The tuned loop is checked on three references;
# where the classic rule diverges, the standard conservative variants are tried and finally the
# loop's bandwidth is backed off (table above). Even so, a check on three references does not
# guarantee stability on others: the heuristic's errors and divergences are a result, not a bug.

# %% [markdown]
# ## One joint loop up close: Kuka's steps and a run
#
# A control engineer judges a loop by its step and by what it asks of the actuator. `lfpid
# evaluate --step` steps each joint in turn from the nominal pose (the others held) and reads rise
# time, overshoot and settling time as python-control's `step_info` does (`lfpid.response`);
# `--plot` draws a run per joint against its effort limit (`lfpid.responseplot`). Here for the
# plain PID on Kuka:

# %%
steps_kuka = api.step("kuka", "pid")
ch.glue("fig-steps", responseplot.steps([t for _, t in steps_kuka], [i for i, _ in steps_kuka]))
run_kuka = api.evaluate("kuka", "pid", seed=seed, steps=ch.sizes.steps)
kuka = robots["kuka"]
ch.glue("fig-run", responseplot.tracking(run_kuka.trace, [j.name for j in kuka.joints], kuka.effort))
step_table = pd.DataFrame([i._asdict() for i, _ in steps_kuka]).set_index("joint")
step_table.drop(columns="stable").style.format(precision=3)

# %% tags=["hide-input"]
ch.glue_record(platforms_findings(robots, table, step_table))
_ = ch.summary({"mae_deg": {f"{rb}/{c}": float(v) for (rb, c), v in table["MAE (deg)"].items()},
                "stable": all(row["stable"] for row in results), "steps": ch.sizes.steps,
                "references": ch.sizes.references})

# %% [markdown]
# ```{glue:figure} fig-steps
# :name: fig-steps
# :alt: Step responses of Kuka's seven joints under the plain PID, as the share of the step covered
#
# Each of Kuka's joints stepped alone under the plain PID, as the share of the step covered over
# time; dotted: the 2 % settling band.
# ```
#
# The largest overshoot is {glue:text}`step-overshoot-max:.1f` % and the slowest joint settles
# within 2 % after {glue:text}`step-settling-max:.2f` s.
#
# ```{glue:figure} fig-run
# :name: fig-run
# :alt: Per joint of Kuka, q against q_ref, the tracking error, and the torque against its effort limit
#
# One evaluation run of the plain PID on Kuka: per joint, q against $q_{ref}$ (left), the error
# (middle) and the torque with its effort limit dotted (right).
# ```
