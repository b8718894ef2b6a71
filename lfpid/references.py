"""The references a joint tracks: the random sinusoids of Sec 3.4 inside the joint limits, and the
fixed one of the authors' released code.

A `Reference` is q_ref,i(t) = A_i sin(2 pi f_i t + phi_i) + q0_i per joint; every stage (labelling,
evaluation, PPO, the sweep, the stability check) draws its references here from its own stream
(`lfpid.seeds`), and `reference_for` gives a setting's (`lfpid.settings`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .errors import LfpidError
from .settings import RELEASED_AMPLITUDE, RELEASED_FREQUENCY, RELEASED_PHASE_STEP, Setting

if TYPE_CHECKING:          # robots sizes its effort fallback from these ranges
    from .robots import Robot

#: Reference ranges of Sec 3.4: amplitude (rad), frequency (Hz).
AMPLITUDE = (0.2, 0.8)
FREQUENCY = (0.1, 0.5)
#: Share of a joint's range a reference may use (keeps clear of the limit stops).
RANGE_USE = 0.9


@dataclass(frozen=True)
class Task:
    """The tracking task: the random sinusoids of Sec 3.4 with amplitude and frequency ranges both
    scaled by `scale` (1: the paper's task; `feasibility.feasible_task` finds a smaller one for a
    robot whose actuators cannot do it), on every joint but the `held` ones (indices), which hold
    their nominal pose (`lfpid tune --joints/--exclude`: joints another controller moves)."""

    scale: float = 1.0
    held: tuple[int, ...] = ()

    def __post_init__(self):
        if not 0 < self.scale <= 1:
            raise LfpidError(f"a task's scale lies in (0, 1], not {self.scale}")

    def still(self, robot: Robot, reference: Reference) -> Reference:
        """`reference` with the held joints at rest at their nominal pose (the draws of the others
        unchanged, so a task's references do not depend on which joints it holds)."""
        if not self.held:
            return reference
        idx = list(self.held)
        a, off = reference.amplitude.copy(), reference.offset.copy()
        a[idx], off[idx] = 0.0, np.asarray(robot.nominal, float)[idx]
        return Reference(a, reference.frequency, reference.phase, off)

    @property
    def amplitude(self) -> tuple[float, float]:
        """Amplitude range (rad, or m before fitting into a joint's range)."""
        return AMPLITUDE[0] * self.scale, AMPLITUDE[1] * self.scale

    @property
    def frequency(self) -> tuple[float, float]:
        """Frequency range (Hz)."""
        return FREQUENCY[0] * self.scale, FREQUENCY[1] * self.scale

    @property
    def corners(self) -> tuple[tuple[float, float], ...]:
        """The four corners (amplitude, frequency) of the task's distribution."""
        return tuple((a, f) for a in self.amplitude for f in self.frequency)

    def reference(self, robot: Robot, rng: np.random.Generator) -> Reference:
        """A reference of this task (`random_reference` over its ranges, the held joints still)."""
        return self.still(robot, random_reference(robot, rng, self.amplitude, self.frequency))


PAPER_TASK = Task()
#: The tasks `lfpid tune` and `lfpid evaluate` take (`--task`): the paper's, or the largest one the
#: robot's limits allow (`stability.task_for`).
TASKS = ("paper", "feasible")

@dataclass(frozen=True)
class Reference:
    """q_ref,i(t) = A_i sin(2 pi f_i t + phi_i) + q0_i, all arrays of shape (n,)."""

    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray
    offset: np.ndarray

    def at(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q_ref, qd_ref) at time(s) t (s); shapes (n,) or (T, n)."""
        t = np.asarray(t, float)[..., None]
        w = 2 * np.pi * self.frequency
        arg = w * t + self.phase
        return self.amplitude * np.sin(arg) + self.offset, self.amplitude * w * np.cos(arg)


def random_reference(robot: Robot, rng: np.random.Generator,
                     amplitude: tuple[float, float] = AMPLITUDE,
                     frequency: tuple[float, float] = FREQUENCY) -> Reference:
    """Random sinusoids of Sec 3.4, scaled and offset so that they stay inside every joint's limits
    (`fitted_reference`): amplitude, frequency and phase drawn per joint."""
    n = robot.n_dof
    a = rng.uniform(*amplitude, size=n)
    f = rng.uniform(*frequency, size=n)
    phi = rng.uniform(0, 2 * np.pi, size=n)
    return fitted_reference(robot, a, f, phi, amplitude[1])


def fitted_reference(robot: Robot, amplitude: np.ndarray, frequency: np.ndarray, phase: np.ndarray,
                     amplitude_max: float = AMPLITUDE[1]) -> Reference:
    """Sinusoids of the given amplitudes (rad, or m), frequencies (Hz) and phases (n,), fitted into
    every joint's limits: a joint whose usable half-range is smaller than its amplitude (e.g.
    Franka's 4 cm fingers, in m) gets A_i <- A_i / `amplitude_max` * half-range, and the offsets
    keep the whole swing inside the range, as near the nominal pose as that allows."""
    lo, hi = np.array([j.span() for j in robot.joints]).T
    half = RANGE_USE * (hi - lo) / 2
    a = np.where(amplitude > half, amplitude / amplitude_max * half, amplitude)
    offset = np.clip(robot.nominal, lo + (hi - lo) * (1 - RANGE_USE) / 2 + a, hi - (hi - lo) * (1 - RANGE_USE) / 2 - a)
    return Reference(a, np.asarray(frequency, float), np.asarray(phase, float), offset)


def peak_motion(task: Task = PAPER_TASK) -> tuple[float, float]:
    """The largest speed and acceleration of a reference of `task` on a span that does not clamp
    it: A_max omega and A_max omega^2, at omega = 2 pi f_max."""
    omega = _omega_max(task)
    return task.amplitude[1] * omega, task.amplitude[1] * omega ** 2


def _omega_max(task: Task) -> float:
    return 2 * np.pi * task.frequency[1]


def fastest_speed(lower, upper, task: Task = PAPER_TASK):
    """The largest joint speed |qd_ref| (rad/s or m/s; arrays or floats) any reference of `task`
    can ask of a joint with span [lower, upper]: its amplitude is at most min(A_max, its usable
    half-range) (larger draws are scaled into the range), at the highest frequency f_max, so the
    bound is min(A_max, RANGE_USE (upper - lower) / 2) 2 pi f_max (`peak_motion` on a wide span)."""
    half = RANGE_USE * (np.asarray(upper) - np.asarray(lower)) / 2
    return np.minimum(task.amplitude[1], half) * _omega_max(task)


def released_reference(robot: Robot) -> Reference:
    """The released code's reference: 0.3 sin(2 pi 0.5 t + 0.5 i) rad (m on a prismatic joint) on
    movable joint i = 0..n-1, the same for every episode and *not* fitted to the joint limits
    (it leaves Franka's joints 4 and 6 and its 0-0.04 m fingers)."""
    n = robot.n_dof
    return Reference(np.full(n, RELEASED_AMPLITUDE), np.full(n, RELEASED_FREQUENCY),
                     RELEASED_PHASE_STEP * np.arange(n), np.zeros(n))


def reference_for(setting: Setting, robot: Robot, rng: np.random.Generator | None = None) -> Reference:
    """The reference of `setting`: drawn from `rng` by `random_reference` ("book"), or the fixed
    `released_reference` ("released", `rng` unused)."""
    if setting.reference == "released":
        return released_reference(robot)
    if rng is None:
        raise LfpidError("the book setting draws its reference at random: give a random generator")
    return random_reference(robot, rng)
