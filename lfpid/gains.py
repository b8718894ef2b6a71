"""Physical gains: what an LF-PID's parameters are on the robot, per joint, and the files a
robot stack reads (`table`, `to_csv`, `to_ros2_control` for one ROS 2 distribution).

theta holds dimensionless gains; on joint i the base gains are Kbar = softplus(theta_K) times the
joint's gain unit (`controller.gain_units`), in N m/rad, N m/(rad s) and N m s/rad (N/m ... on a
prismatic joint). The fuzzy schedule moves each gain to Kbar (1 + beta tanh dK), with dK a
weighted mean of the rules' affine consequents a . x + b over the scaled error state x. So:

- with every consequent zero, dK = 0 and the LF-PID *is* the PID with gains Kbar: a static PID
  in any robot stack reproduces it exactly (`Gains.static`);
- with the slopes a zero, dK lies between the smallest and the largest bias b (and 0, where no
  rule fires), so each gain stays in Kbar (1 + beta tanh [min(b, 0), max(b, 0)]);
- otherwise the schedule can reach any gain in Kbar (1 - beta, 1 + beta), the bound reported.

The loop these gains close runs at 1/DT = 240 Hz, takes its derivative on the measured velocity
error through a first-order low-pass at `controller.DERIVATIVE_CUTOFF_HZ`, integrates
conditionally (no integration while the torque saturates in the error's direction), bounds
|Ki int e| by the effort limit and saturates the torque there. A stack that runs another rate or
filter runs another loop: the exports say so in their comments.
"""
from __future__ import annotations

import csv
import io
import json
import math
from typing import NamedTuple

import numpy as np
import yaml

from .controller import BETA, DERIVATIVE_CUTOFF_HZ, Theta, gain_units, softplus
from .rate import DT


class JointGains(NamedTuple):
    """One joint's gains: base gains (physical units), the range the schedule moves each in, its effort limit."""

    joint: str
    prismatic: bool
    kp: float
    ki: float
    kd: float
    kp_range: tuple[float, float]
    ki_range: tuple[float, float]
    kd_range: tuple[float, float]
    effort: float
    continuous: bool = False    #: an unlimited revolute joint: its position error wraps around at +-pi

    @property
    def units(self) -> tuple[str, str, str, str]:
        """Units of Kp, Ki, Kd and the effort limit."""
        if self.prismatic:
            return "N/m", "N/(m s)", "N s/m", "N"
        return "N m/rad", "N m/(rad s)", "N m s/rad", "N m"


class Gains(NamedTuple):
    """An LF-PID as physical gains per joint (`gains_of`)."""

    robot: str
    joints: tuple[JointGains, ...]
    static: bool                #: every consequent zero: the LF-PID is exactly the PID of the base gains
    backoff: float | None       #: the stability check's bandwidth back-off, when known
    rate_hz: float = 1.0 / DT
    derivative_cutoff_hz: float = DERIVATIVE_CUTOFF_HZ
    held: tuple[str, ...] = ()  #: joints left out (`lfpid.selection`): held by the default PID, not in these gains

    def table(self) -> str:
        """The per-joint table as text (what `lfpid tune` and `lfpid evaluate --params` print)."""
        head = ("joint", "Kp", "Ki", "Kd", "effort", "units of Kp, Ki, Kd, effort", "schedule moves Kp, Ki, Kd within")
        lines = [head]
        for j in self.joints:
            ranges = ", ".join(f"{lo:.4g}-{hi:.4g}" for lo, hi in (j.kp_range, j.ki_range, j.kd_range))
            lines.append((j.joint, f"{j.kp:.4g}", f"{j.ki:.4g}", f"{j.kd:.4g}", f"{j.effort:.4g}",
                          ", ".join(j.units), "fixed (a static PID)" if self.static else ranges))
        widths = [max(len(row[k]) for row in lines) for k in range(len(head))]
        text = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in lines]
        footer = (f"{self.rate_hz:g} Hz torque loop, derivative on the velocity error low-passed at "
                  f"{self.derivative_cutoff_hz:g} Hz, conditional integration, |Ki int e| and torque capped at the effort"
                  + ("" if self.backoff is None else f"; stability back-off x{self.backoff:.3g} applied"))
        held = [f"not tuned, held by the default PID, left to their own controller: {', '.join(self.held)}"]
        return "\n".join([*text, footer, *(held if self.held else [])])

    @classmethod
    def from_dict(cls, d: dict) -> Gains:
        """The inverse of `as_dict` (a params file's "gains"; files older than `JointGains.continuous`
        read as joints that do not wrap around)."""
        joints = tuple(JointGains(j["joint"], bool(j["prismatic"]), float(j["kp"]), float(j["ki"]), float(j["kd"]),
                                  *(tuple(map(float, j[k])) for k in ("kp_range", "ki_range", "kd_range")),
                                  float(j["effort"]), bool(j.get("continuous", False))) for j in d["joints"])
        return cls(d["robot"], joints, bool(d["static"]), d["backoff"], float(d["rate_hz"]),
                   float(d["derivative_cutoff_hz"]), tuple(d.get("held", ())))

    def as_dict(self) -> dict:
        """The JSON form: what `--json` prints."""
        return {"robot": self.robot, "static": self.static, "backoff": self.backoff, "rate_hz": self.rate_hz,
                "derivative_cutoff_hz": self.derivative_cutoff_hz, "held": list(self.held),
                "joints": [{**j._asdict(), "units": dict(zip(("kp", "ki", "kd", "effort"), j.units))}
                           for j in self.joints]}


def schedule_range(kbar: float, c: np.ndarray) -> tuple[float, float]:
    """The gains the schedule can reach from Kbar, given one gain's consequents c (R, 4) on one joint."""
    if not np.any(c[:, :3]):
        lo, hi = min(float(c[:, 3].min()), 0.0), max(float(c[:, 3].max()), 0.0)
        return kbar * (1 + BETA * math.tanh(lo)), kbar * (1 + BETA * math.tanh(hi))
    return kbar * (1 - BETA), kbar * (1 + BETA)


def gains_of(robot, theta: Theta, backoff: float | None = None, held: tuple[int, ...] = ()) -> Gains:
    """`theta` on `robot` as physical gains per joint (the module docstring says how), but for the
    `held` joints (indices), which are named only.

    >>> from lfpid.robots import load_robot
    >>> g = gains_of(load_robot("kuka"), Theta.default(7))
    >>> g.static, g.joints[0].joint, g.joints[0].units[0]
    (True, 'lbr_iiwa_joint_1', 'N m/rad')
    >>> g.joints[0].kp_range == (g.joints[0].kp, g.joints[0].kp)      # no schedule: the PID itself
    True
    """
    kbar = softplus(theta.k_raw) * gain_units(robot)
    joints = []
    for i, j in enumerate(robot.joints):
        ranges = [schedule_range(float(kbar[g, i]), theta.c[g, i]) for g in range(3)]
        joints.append(JointGains(j.name, not j.revolute, *map(float, kbar[:, i]), *ranges, float(j.effort),
                                 not j.limited and j.revolute))
    tuned = [i for i in range(robot.n_dof) if i not in held]
    return Gains(robot.name, tuple(joints[i] for i in tuned), not np.any(theta.c[:, tuned]), backoff, robot.rate.hz,
                 held=tuple(robot.joints[i].name for i in held))


FORMATS = ("ros2_control", "csv", "json")


class RosDistro(NamedTuple):
    """What one ROS 2 distribution's `pid_controller` reads (`ROS_DISTROS`)."""

    gains_keys: frozenset[str]      #: every key read under gains.<dof>
    antiwindup: dict                #: lfpid's anti-windup as this distribution spells it
    releases: str                   #: the releases these keys hold for: what to check on the robot's computer


_GAINS_SINCE_JAZZY = frozenset({
    "p", "i", "d", "u_clamp_max", "u_clamp_min", "i_clamp_max", "i_clamp_min", "antiwindup_strategy",
    "tracking_time_constant", "error_deadband", "feedforward_gain", "angle_wraparound", "save_i_term",
    "activate_state_publisher", "saturation"})

#: The keys each distribution's pid_controller reads per joint, from the branch of that name (rolling:
#: master) of ros-controls/ros2_controllers, pid_controller/src/pid_controller.yaml, and of
#: ros-controls/control_toolbox, the PidROS that reads the gains (src/pid_ros.cpp on humble,
#: control_toolbox/src/pid_ros.cpp after; it alone reads "saturation"), as of August 2026.
#: Humble has no output clamp and no anti-windup strategy (`antiwindup: true` clamps the integral
#: state so |Ki int e| <= i_clamp); Jazzy added both and deprecated `antiwindup`, which only its
#: "legacy" strategy reads; Kilted and Rolling removed it.
ROS_DISTROS = {
    "humble": RosDistro(frozenset({"p", "i", "d", "i_clamp_max", "i_clamp_min", "antiwindup", "feedforward_gain",
                                   "angle_wraparound"}), {"antiwindup": True},
                        "ros2_controllers 2.37.0 on (pid_controller's first Humble release), control_toolbox 3.x"),
    "jazzy": RosDistro(_GAINS_SINCE_JAZZY | {"antiwindup"}, {"antiwindup_strategy": "conditional_integration"},
                       "ros2_controllers 4.27.0 and control_toolbox 4.5.0 on (earlier Jazzy releases have no u_clamp_*)"),
    "kilted": RosDistro(_GAINS_SINCE_JAZZY, {"antiwindup_strategy": "conditional_integration"},
                        "ros2_controllers 5.7.0 and control_toolbox 5.7.0 on (the keys written: 5.2.0 and 5.5.0 on)"),
    "rolling": RosDistro(_GAINS_SINCE_JAZZY, {"antiwindup_strategy": "conditional_integration"},
                         "ros2_controllers and control_toolbox 5.7.0 on; read at 6.9.0 and 6.3.0"),
}
#: Jazzy: a long-term-support distribution (to May 2029), and its file holds the keys Kilted's and
#: Rolling's do (Lyrical is released from master, as Rolling): only Humble needs its own.
DEFAULT_ROS_DISTRO = "jazzy"


def export(g: Gains, fmt: str, ros_distro: str = DEFAULT_ROS_DISTRO) -> str:
    """`g` as text in one of `FORMATS`.

    :param g: the gains
    :param fmt: one of `FORMATS`
    :param ros_distro: for "ros2_control", the ROS 2 distribution whose keys to write (`ROS_DISTROS`)
    """
    if fmt == "ros2_control":
        return to_ros2_control(g, ros_distro)
    if fmt == "csv":
        return to_csv(g)
    if fmt == "json":
        return json.dumps(g.as_dict(), indent=1) + "\n"
    raise ValueError(f"unknown format {fmt!r}: one of {', '.join(FORMATS)}")


def to_csv(g: Gains) -> str:
    """One row per joint: name, Kp, Ki, Kd, effort, the schedule's range of each gain, units; a
    joint name a spreadsheet would read as a formula gets a leading quote (`FORMULA_STARTS`)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["joint", "kp", "ki", "kd", "effort", "kp_min", "kp_max", "ki_min", "ki_max", "kd_min", "kd_max",
                "kp_unit", "ki_unit", "kd_unit", "effort_unit"])
    for j in g.joints:
        w.writerow([_cell(j.joint), *(repr(x) for x in (j.kp, j.ki, j.kd, j.effort, *j.kp_range, *j.ki_range,
                                                        *j.kd_range)), *j.units])
    return buf.getvalue()


#: What a spreadsheet reads as the start of a formula in a text cell (OWASP's list).
FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def _cell(text: str) -> str:
    """A text cell a spreadsheet shows as text: one that would start a formula gets a leading quote."""
    return "'" + text if text.startswith(FORMULA_STARTS) else text


def _quoted(name: str) -> str:
    """`name` as a double-quoted YAML scalar, in ASCII: a key or a comment whatever its characters."""
    return yaml.safe_dump(name, default_style='"', width=math.inf).rstrip("\n")


def _scalar(v: float | bool | str) -> str:
    """`v` as a YAML scalar of its type: a float always with a point ("1.0e-05": a YAML 1.1 reader
    such as PyYAML takes "1e-05" for a string)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return _quoted(v)
    text = repr(float(v))
    return text if "." in text or "e" not in text else text.replace("e", ".0e")


def to_ros2_control(g: Gains, ros_distro: str = DEFAULT_ROS_DISTRO, controller: str = "lfpid_pid_controller") -> str:
    """The gains as the parameters of ros2_controllers' `pid_controller` in one ROS 2 distribution
    (effort command; position and velocity reference and state, so the D term acts on the velocity
    error), with the controller manager's entry for it. Per joint: p, i, d, the integral clamp at the
    effort limit (|Ki int e| <= effort, as here), the anti-windup as the distribution spells it, the
    output clamp at the effort limit where the distribution has one, `angle_wraparound` on continuous
    joints. Comments say what the file holds, the rate and filter the gains were tuned with and
    whether a static PID reproduces the LF-PID.

    :param g: the gains
    :param ros_distro: one of `ROS_DISTROS`
    :param controller: the controller's name
    """
    if ros_distro not in ROS_DISTROS:
        raise ValueError(f"unknown ROS 2 distribution {ros_distro!r}: one of {', '.join(ROS_DISTROS)}")
    distro = ROS_DISTROS[ros_distro]
    rate = round(g.rate_hz)
    if not math.isclose(rate, g.rate_hz):               # update_rate is an integer parameter
        raise ValueError(f"the gains were tuned at {g.rate_hz:g} Hz: ros2_control runs whole Hz only")
    clamped = "u_clamp_max" in distro.gains_keys
    windup = (["# Conditional integration (antiwindup_strategy), |i int e| clamped at the effort limit (i_clamp_*),",
               "# the torque clamped there too (u_clamp_*)."] if clamped else
              ["# Humble's pid_controller has no output clamp: the torque it commands is UNCLAMPED, so enforce the",
               "# effort limit elsewhere (the hardware interface, or joint limits). Nor has it conditional integration:",
               "# antiwindup: true clamps the integral state so that |i int e| <= i_clamp_max, the effort limit."])
    out = [f"# LF-PID gains for {_quoted(g.robot)}, written by lfpid: ros2_controllers' pid_controller, ROS 2 {ros_distro}",
           f"# Its keys as read by {distro.releases}.",
           f"# Tuned at a {g.rate_hz:g} Hz torque loop: the update_rate below, of the controller manager and of the",
           "# controller (a controller manager that runs other controllers faster must run a multiple of it).",
           f"# Derivative on the velocity error through a first-order low-pass at {g.derivative_cutoff_hz:g} Hz",
           "# (pid_controller has no such filter: filter the velocity state, or expect a noisier D term).",
           *windup,
           ("# Every consequent is zero: this static PID reproduces the LF-PID exactly." if g.static else
            "# The LF-PID schedules its gains; a static PID with the base gains below is its centre, and the"
            " schedule moves each gain within:")]
    if not g.static:
        out += [f"#   {_quoted(j.joint)}: p {j.kp_range[0]:.6g}..{j.kp_range[1]:.6g},"
                f" i {j.ki_range[0]:.6g}..{j.ki_range[1]:.6g}, d {j.kd_range[0]:.6g}..{j.kd_range[1]:.6g}" for j in g.joints]
    if g.backoff is not None:
        out.append(f"# The stability check's bandwidth back-off x{g.backoff:.6g} is applied.")
    if g.held:
        out.append(f"# Not in this controller (lfpid held them still; their own controller moves them): "
                   f"{', '.join(_quoted(n) for n in g.held)}")
    out += ["controller_manager:", "  ros__parameters:", f"    update_rate: {rate}",
            f"    {controller}:", "      type: pid_controller/PidController",
            f"{controller}:", "  ros__parameters:", f"    update_rate: {rate}",
            f"    dof_names: [{', '.join(_quoted(j.joint) for j in g.joints)}]",
            "    command_interface: effort", "    reference_and_state_interfaces: [position, velocity]", "    gains:"]
    for j in g.joints:
        e = j.effort
        keys = {"p": j.kp, "i": j.ki, "d": j.kd, "i_clamp_max": e, "i_clamp_min": -e,
                **({"u_clamp_max": e, "u_clamp_min": -e} if clamped else {}), **distro.antiwindup,
                **({"angle_wraparound": True} if j.continuous else {})}
        values = ", ".join(f"{k}: {_scalar(v)}" for k, v in keys.items())
        out.append(f"      {_quoted(j.joint)}: {{{values}}}")
    return "\n".join(out) + "\n"
