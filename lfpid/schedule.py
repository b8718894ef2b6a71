"""The gain schedule as a map: what the fuzzy partitions and the rule consequents make of the
gains over the normalised inputs (Sec 3.1). `lfpid.book.plots` draws these records."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .controller import PARTITION, Controller, Partition, Theta


class MembershipCurves(NamedTuple):
    """The membership functions of the three fuzzy inputs, sampled on `x`."""

    x: np.ndarray           #: (points,) normalised input
    mu: np.ndarray          #: (3 inputs, points, 3 sets N/Z/P)


def membership_curves(partition: Partition = PARTITION, span: float = 2.0, points: int = 401) -> MembershipCurves:
    """Each input's Gaussian partition on [-span, span]."""
    x = np.linspace(-span, span, points)
    return MembershipCurves(x, np.stack([partition.membership(x, d) for d in range(3)]))


class GainSurface(NamedTuple):
    """K(e, de) / Kbar - 1 of one joint's three gains, integral state zero, over a grid of the
    normalised error and error rate."""

    e: np.ndarray           #: (points, points) normalised error s_e e / e_ref
    de: np.ndarray          #: (points, points) normalised error rate
    relative: np.ndarray    #: (3 gains Kp/Ki/Kd, points, points)


def gain_surface(robot, theta: Theta, joint: int, span: float = 2.0, points: int = 61) -> GainSurface:
    """The schedule of `joint` under `theta`: one batched controller step per grid point, the
    other joints at zero error."""
    ctl = Controller.lfpid(robot, theta)
    g = np.linspace(-span, span, points)
    e_n, de_n = np.meshgrid(g, g)
    refs = 1.0 / ctl.scales[0, joint]          # physical error that maps to normalised input 1
    batch, n = e_n.size, robot.n_dof
    grid = Controller(np.repeat(ctl.kbar, batch, 0), np.full((batch, n), np.inf),
                      scales=np.repeat(ctl.scales, batch, 0), consequents=np.repeat(ctl.cons, batch, 0),
                      derivative_cutoff_hz=None, dt=ctl.dt)
    e, de = np.zeros((batch, n)), np.zeros((batch, n))
    e[:, joint], de[:, joint] = e_n.ravel() * refs[0], de_n.ravel() * refs[1]
    grid.step(e, de)
    rel = grid.current_gains()[:, :, joint] / ctl.kbar[0, :, joint] - 1.0
    return GainSurface(e_n, de_n, rel.T.reshape(3, points, points))
