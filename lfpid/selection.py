"""Which joints `lfpid tune` tunes: every joint, or those `--joints` / `--exclude` select (regular
expressions searched in the joint names). The joints left out are held at their nominal pose by
the default PID (`held_by_pid`), the task asks nothing of them (`references.Task.held`), and the
exports leave them to the controller that moves them (a gripper's).

A joint whose limits are one value (lower = upper) is locked there by PyBullet: it is held too,
and named. Without `--joints`, a finger or gripper joint (its name matches `GRIPPER`) is left out when its
limits cannot carry the task: when a reference of the stability check on the paper's task asks
more than `feasibility.HEADROOM` of its effort or velocity limit. Left in, it would scale the
whole arm's task down to what a 20 N finger can do. One line (`Selection.note`) says so.
"""
from __future__ import annotations

import re
from typing import NamedTuple


from .controller import Theta
from .errors import LfpidError

#: Names of the joints of a hand or gripper.
GRIPPER = re.compile(r"finger|gripper|grip|claw|jaw|thumb|knuckle|palm", re.IGNORECASE)


class Selection(NamedTuple):
    """The joints a tune holds (indices, in the robot's order) and the line that says which and why
    (None when every joint is tuned)."""

    held: tuple[int, ...]
    note: str | None


#: Every joint tuned.
EVERY_JOINT = Selection((), None)


def _pattern(text: str | None, flag: str) -> re.Pattern | None:
    if text is None:
        return None
    try:
        return re.compile(text)
    except re.error as exc:
        raise LfpidError(f"{flag} {text!r} is no regular expression: {exc}") from None


def select(robot, joints: str | None = None, exclude: str | None = None) -> Selection:
    """The joints of `robot` to hold (the module docstring): those `joints` does not match, those
    `exclude` matches, and, without `joints`, the gripper joints whose limits cannot carry the task.

    :param robot: the robot
    :param joints: a regular expression: tune only the joints whose names it matches (searched)
    :param exclude: a regular expression: hold the joints whose names it matches
    :return: the held joints and the line naming them (`Selection`)
    :raises LfpidError: a bad expression, or a selection that leaves no joint to tune
    """
    names = [j.name for j in robot.joints]
    keep, drop = _pattern(joints, "--joints"), _pattern(exclude, "--exclude")
    chosen = [i for i, name in enumerate(names)
              if (keep is None or keep.search(name)) and not (drop is not None and drop.search(name))]
    if not chosen:
        raise LfpidError(f"--joints / --exclude leave no joint of {robot.name} to tune "
                         f"(its joints: {', '.join(names)})")
    held = [i for i in range(len(names)) if i not in chosen]
    note = None if not held else f"held by the default PID, as selected: {', '.join(names[i] for i in held)}"
    if locked := [i for i in chosen if robot.joints[i].locked]:      # PyBullet holds them: nothing to tune
        held = sorted(held + locked)
        chosen = [i for i in chosen if i not in locked]
        line = f"locked by their limits (lower = upper), held: {', '.join(names[i] for i in locked)}"
        note = line if note is None else f"{note}; {line}"
        if not chosen:
            raise LfpidError(f"every joint of {robot.name} left to tune is locked by its limits (lower = upper)")
    if keep is None:
        weak = [i for i in chosen if GRIPPER.search(names[i]) and i in short_joints(robot)]
        if weak and len(weak) < len(chosen):
            held = sorted(held + weak)
            line = (f"left out, a gripper's joints whose limits cannot carry the task (--joints to tune them): "
                    f"{', '.join(names[i] for i in weak)}")
            note = line if note is None else f"{note}; {line}"
    return Selection(tuple(held), note)


def short_joints(robot) -> set[int]:
    """The joints on which some reference of the stability check on the paper's task asks more than
    `feasibility.HEADROOM` of the effort or velocity limit."""
    from .feasibility import HEADROOM, demands, exceeded, fastest_demand  # PyBullet: the selection's words load without it
    from .rate import DT
    from .references import PAPER_TASK
    from .stability import CHECK_STEPS, check_references
    short = exceeded(robot, fastest_demand(robot, PAPER_TASK), HEADROOM)
    for _, need in demands(robot, check_references(robot), CHECK_STEPS * DT):
        short |= exceeded(robot, need, HEADROOM)
    return short


def held_by_pid(theta: Theta, held: tuple[int, ...]) -> Theta:
    """`theta` with the `held` joints' columns the default PID's (`Theta.default`: its base gains,
    unit scales, no rules)."""
    if not held:
        return theta
    idx = list(held)
    pid = Theta.default(theta.n)
    k_raw, s, c = theta.k_raw.copy(), theta.s.copy(), theta.c.copy()
    k_raw[:, idx], s[idx], c[:, idx] = pid.k_raw[:, idx], pid.s[idx], pid.c[:, idx]
    return Theta(k_raw, s, c)
