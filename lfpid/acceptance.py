"""The engineer's acceptance test: what a control engineer checks before deploying a controller,
measured on the robot's model, each criterion with its threshold (`Criteria`).

- **The linearised loop** (`lfpid.linearised`), coupled through the full mass matrix, in discrete
  time at the loop's rate with `Criteria.delay` samples of actuation delay, at the nominal pose
  and at `POSES` perturbed ones, with the gains the controller holds at a zero error: stable, a
  multiloop disk phase margin of at least `phase_margin_deg` and a damping ratio of at least
  `damping` on every dominant pole. A gain-scheduled (fuzzy) controller must also stay stable at
  the stiff end of its schedule, every gain as high as its rules can move it (`schedule_top`).
- **The step** of every joint (`lfpid.response`), from the settled hold: overshoot at most
  `overshoot_pct`, and a steady-state error at most `steady_state_pct` of the step at the end.
- **The hold** at the nominal pose, from rest: at most `clamp_share` of it at any joint's effort
  limit, and no chatter, that is no joint whose torque, in the hold's second half, swings by more
  than `QUIET` of its effort limit with more than `chatter_share` of that swing's power above
  `BANDWIDTH_FACTOR` times the joint's loop frequency sqrt(Kp / J).

The steps and the hold run in the nonlinear simulation with the test's delay too
(`settings.Setting.latency`), so that what the linear loop predicts and what PyBullet shows agree.

`accept` returns every figure (`Acceptance`) and the failures, each naming its criterion, the
joint or the pose, and the figure against its threshold. The default thresholds follow the
field's practice: 30 deg of disk phase margin is the usual floor of a multiloop design (MATLAB's
`pidtune` aims at 60 deg for one loop), 0.5 the damping below which a step overshoots by more
than 16 %, and 20 % the overshoot a positioning loop is commonly allowed.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import NamedTuple

import numpy as np

from .linearised import LoopFigures, LoopGains, linearise, loop_figures

#: Perturbed poses besides the nominal one, and how far each joint moves (share of its half span).
POSES, POSE_SHARE = 2, 0.25
#: The hold: its length (periods at 240 Hz, 2 s; as long at any rate), and the torque swing (share of the effort limit) below
#: which its second half counts as quiet.
HOLD_STEPS, QUIET = 480, 1e-3
#: Chatter is power above this multiple of a joint's loop frequency sqrt(Kp / J).
BANDWIDTH_FACTOR = 3.0
#: A torque at its effort limit to within this share counts as clamped.
CLAMP_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Criteria:
    """The acceptance test's thresholds and the loop's conditions."""

    delay: int = 1                      #: samples of actuation delay in the linearised loop
    phase_margin_deg: float = 30.0      #: multiloop disk phase margin, at least
    damping: float = 0.5                #: damping ratio of every dominant closed-loop pole, at least
    overshoot_pct: float = 20.0         #: step overshoot, at most
    steady_state_pct: float = 10.0      #: step error at the end of the run, at most (% of the step)
    clamp_share: float = 0.01           #: share of the hold at an effort limit, at most (any joint)
    chatter_share: float = 0.5          #: share of a swinging hold torque's power above the band, at most


#: The thresholds `lfpid evaluate` uses unless told otherwise.
DEFAULT = Criteria()


class PoseFigures(NamedTuple):
    """The linearised loop at one pose: the pose (n,), the figures at the hold's gains, and the
    spectral radius at the schedule's stiff end (equal to the first for a plain PID)."""

    pose: np.ndarray
    loop: LoopFigures
    stiff_radius: float


class HoldFigures(NamedTuple):
    """The hold, per joint (n,): share of it at the effort limit, the torque's swing in its second
    half (share of the effort limit), and the share of that swing's power above the band; and
    whether the hold stayed bounded (`simulation.DIVERGED_*`)."""

    clamped: np.ndarray
    swing: np.ndarray
    above_band: np.ndarray
    stable: bool = True


class Acceptance(NamedTuple):
    """Every figure of the test and its failures (empty: accepted)."""

    criteria: Criteria
    poses: tuple[PoseFigures, ...]
    steps: tuple                        #: `response.StepInfo` per joint
    hold: HoldFigures
    failures: tuple[str, ...]

    @property
    def accepted(self) -> bool:
        return not self.failures

    def as_dict(self, names: list[str]) -> dict:
        """The JSON form `lfpid evaluate` reports: the criteria, the loop at each pose, per joint
        (named by `names`) its worst loop-at-a-time margins over the poses, its step and its hold,
        and the failures."""
        loops = [{"pose": p.pose.tolist(), "spectral_radius": p.loop.spectral_radius, "stiff_radius": p.stiff_radius,
                  "damping": p.loop.damping, "frequency_hz": p.loop.frequency_hz, "gain_margin": p.loop.gain_margin,
                  "phase_margin_deg": p.loop.phase_margin_deg} for p in self.poses]
        pm = np.min([p.loop.joint_phase_margin_deg for p in self.poses], axis=0)
        gm = np.min([p.loop.joint_gain_margin for p in self.poses], axis=0)
        joints = [{"joint": name, "phase_margin_deg": float(pm[i]), "gain_margin": float(gm[i]),
                   "overshoot_pct": s.overshoot_pct, "steady_state_error_pct": s.steady_state_error_pct,
                   "settling_time": s.settling_time, "hold_at_limit": float(self.hold.clamped[i]),
                   "hold_swing": float(self.hold.swing[i]), "hold_above_band": float(self.hold.above_band[i])}
                  for i, (name, s) in enumerate(zip(names, self.steps))]
        return {"accepted": self.accepted, "criteria": asdict(self.criteria), "loop": loops, "joints": joints,
                "failures": list(self.failures)}


def report_text(d: dict) -> str:
    """An acceptance report (`Acceptance.as_dict`) as text: one line per pose, a table per joint,
    then each failure."""
    delay = d["criteria"]["delay"]
    lines = [f"acceptance test ({delay} sample{'s' if delay != 1 else ''} of delay): "
             f"{'accepted' if d['accepted'] else 'not accepted'}"]
    for k, p in enumerate(d["loop"]):
        lines.append(f"  {'nominal pose' if k == 0 else f'test pose {k}':>12}: spectral radius {p['spectral_radius']:.3f}, "
                     f"least damping {p['damping']:.2f} at {p['frequency_hz']:.1f} Hz, multiloop disk margins "
                     f"x{p['gain_margin']:.2f} / {p['phase_margin_deg']:.1f} deg")
    rows = [("joint", "PM (deg)", "GM (x)", "overshoot %", "steady-state %", "hold at limit", "hold swing")]
    rows += [(j["joint"], f"{j['phase_margin_deg']:.1f}", f"{j['gain_margin']:.2f}", f"{j['overshoot_pct']:.1f}",
              f"{j['steady_state_error_pct']:.1f}", f"{j['hold_at_limit']:.1%}", f"{j['hold_swing']:.2%}")
             for j in d["joints"]]
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    lines += ["  ".join(cell.ljust(w) for cell, w in zip(r, widths)).rstrip() for r in rows]
    lines += [f"  - {f}" for f in d["failures"]]
    return "\n".join(lines)


def acceptance_poses(robot) -> list[np.ndarray]:
    """The nominal pose, then `POSES` poses with every joint `POSE_SHARE` of its half span off it,
    pose k in the directions (-1)^(i // k) of joint i (+-+-..., then ++--..., ...: a pose and its
    mirror image have one mass matrix up to signs), kept inside the span."""
    lo, hi = np.array([j.span() for j in robot.joints]).T
    half = (hi - lo) / 2
    poses = [np.asarray(robot.nominal, float)]
    for k in range(1, POSES + 1):
        signs = (-1.0) ** (np.arange(robot.n_dof) // k)
        poses.append(np.clip(robot.nominal + POSE_SHARE * half * signs, lo, hi))
    return poses


def hold_gains(controller) -> LoopGains:
    """The gains (3, n) the controller holds at a zero error state (a fresh copy's first step)."""
    import copy
    probe = copy.deepcopy(controller)
    probe.reset()
    n = probe.n
    probe.step(np.zeros(n), np.zeros(n))
    return LoopGains(*probe.current_gains())


def schedule_top(controller) -> np.ndarray:
    """The gains (3, n) at the stiff end of the controller's schedule, each as high as its rules can
    move it (`gains.schedule_range`): (1 + beta) Kbar where a rule reads the state, Kbar itself
    for a static PID, whose consequents are all zero."""
    from .gains import schedule_range
    kbar, cons = controller.kbar[0], controller.cons[0]
    return np.array([[schedule_range(float(kbar[g, i]), cons[g, i])[1] for i in range(kbar.shape[1])]
                     for g in range(3)])


def linear_figures(robot, controller, criteria: Criteria, gains: LoopGains) -> list[PoseFigures]:
    """The linearised loop at each of `acceptance_poses`, at the hold's `gains` and the schedule's
    stiff end (`schedule_top`, where it differs from them)."""
    from . import bullet  # PyBullet: the records and the verdict load without it
    top = schedule_top(controller)
    stiff = None if np.array_equal(top, np.asarray(gains)) else LoopGains(*top)
    out = []
    with bullet.client() as cid:
        body = robot.load(cid)
        for pose in acceptance_poses(robot):
            plant = linearise(body, cid, pose, robot.damping)
            figures = loop_figures(plant, gains, robot.rate, controller.alpha, criteria.delay)
            radius = figures.spectral_radius if stiff is None else loop_figures(
                plant, stiff, robot.rate, controller.alpha, criteria.delay).spectral_radius
            out.append(PoseFigures(pose, figures, radius))
    return out


def hold_figures(tau: np.ndarray, effort: np.ndarray, kp: np.ndarray, inertia: np.ndarray,
                 stable: bool, dt: float) -> HoldFigures:
    """The hold's figures from its torques (T, n): clamped share, swing and power above the band."""
    tau = np.asarray(tau, float)
    clamped = np.mean(np.abs(tau) >= effort * (1 - CLAMP_TOLERANCE), axis=0)
    late = tau[len(tau) // 2:] - tau[len(tau) // 2:].mean(axis=0)
    swing = np.sqrt(np.mean(late ** 2, axis=0)) / effort
    power = np.abs(np.fft.rfft(late, axis=0)) ** 2
    freq = np.fft.rfftfreq(len(late), dt)
    band = BANDWIDTH_FACTOR * np.sqrt(np.maximum(kp, 0.0) / inertia) / (2 * np.pi)
    total = power[1:].sum(axis=0)
    above = np.array([power[freq > band[i], i].sum() for i in range(tau.shape[1])])
    share = np.divide(above, total, out=np.zeros_like(total), where=total > 0)
    return HoldFigures(clamped, swing, share, stable)


def failures(robot, criteria: Criteria, poses: list[PoseFigures], steps, hold: HoldFigures) -> list[str]:
    """Each criterion that fails, in one line naming it, the pose or joint, the figure and the threshold."""
    out = []
    if getattr(robot, "plant", None) is not None and not robot.plant.stable:
        out.append(f"the plant itself is unstable: {robot.plant.text()}")
    names = [j.name for j in robot.joints]
    for k, p in enumerate(poses):
        where = "at the nominal pose" if k == 0 else f"at test pose {k}"
        late = f"with {criteria.delay} sample{'s' if criteria.delay != 1 else ''} of delay"
        f = p.loop
        if not f.stable:
            out.append(f"unstable {late} {where}: spectral radius {f.spectral_radius:.3f}")
            continue
        if p.stiff_radius >= 1.0:
            out.append(f"unstable at the schedule's stiff end {late} {where}: spectral radius {p.stiff_radius:.3f}")
        if f.phase_margin_deg < criteria.phase_margin_deg:
            out.append(f"margin {where}: multiloop disk phase margin {f.phase_margin_deg:.1f} deg "
                       f"< {criteria.phase_margin_deg:g} deg {late}")
        if f.damping < criteria.damping:
            out.append(f"lightly damped {where}: a pole at {f.frequency_hz:.1f} Hz has damping ratio "
                       f"{f.damping:.2f} < {criteria.damping:g}")
    for s in steps:
        if not s.stable:
            out.append(f"step diverges: joint {s.joint!r}")
            continue
        if s.overshoot_pct > criteria.overshoot_pct:
            out.append(f"overshoots: joint {s.joint!r} steps {s.overshoot_pct:.1f} % past its target "
                       f"(> {criteria.overshoot_pct:g} %)")
        if s.steady_state_error_pct > criteria.steady_state_pct:
            out.append(f"does not settle: joint {s.joint!r} ends {s.steady_state_error_pct:.1f} % of its step "
                       f"off target (> {criteria.steady_state_pct:g} %)")
    if not hold.stable:
        out.append("the hold diverges at the nominal pose")
    for i, name in enumerate(names):
        if hold.clamped[i] > criteria.clamp_share:
            out.append(f"saturates: joint {name!r} spends {hold.clamped[i]:.0%} of the hold at its effort limit "
                       f"(> {criteria.clamp_share:.0%})")
        elif hold.swing[i] > QUIET and hold.above_band[i] > criteria.chatter_share:
            out.append(f"chatters: joint {name!r} swings by {hold.swing[i]:.1%} of its effort limit in the hold, "
                       f"{hold.above_band[i]:.0%} of it above {BANDWIDTH_FACTOR:g}x its loop frequency")
    return out


def accept(robot, controller, criteria: Criteria = DEFAULT) -> Acceptance:
    """The acceptance test of `controller` (a `lfpid.controller.Controller` for one robot) on `robot`."""
    from .response import StepReference, step_responses  # PyBullet: the records load without it
    from .settings import BOOK
    from .simulation import rollout  # PyBullet, numba: the records and the verdict load without them
    gains = hold_gains(controller)
    poses = linear_figures(robot, controller, criteria, gains)
    late = replace(BOOK, latency=criteria.delay)              # the steps and the hold with the test's delay
    steps = tuple(info for info, _ in step_responses(robot, controller, setting=late))
    still = StepReference(np.asarray(robot.nominal, float), np.zeros(robot.n_dof))
    trace = rollout(robot, controller, still, robot.rate.periods(HOLD_STEPS), late)
    hold = hold_figures(trace.tau[:trace.steps], robot.effort, gains.kp, robot.inertia, trace.stable, robot.rate.dt)
    return Acceptance(criteria, tuple(poses), steps, hold, tuple(failures(robot, criteria, poses, steps, hold)))
