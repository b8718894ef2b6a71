"""A procedural robot zoo: serial arms and branched legged bodies (and, on request, long chains,
hobby-servo arms and hands), written as URDFs, for testing tuning on robots no training saw.

Every robot is drawn from its own stream (`seeds.zoo`), so a zoo is a pure function of (seed,
count). Its bodies are physically valid by construction:

- links are solid boxes of one density per robot (300-3000 kg/m^3: structure and actuators), so
  each inertia tensor is that of a box (positive, within the triangle inequality) and the masses
  follow the sizes, over several orders of magnitude: arms reach 0.2-2 m over 2-12 links that
  taper to half their width, legged trunks are 0.15-1.2 m long;
- joint friction and damping are 0 or a share of the static gravity load the joint carries, as
  real URDFs pair large values with heavy joints; on the large robots they reach several N m,
  far beyond the 0.05-0.2 the variants are trained on;
- effort limits are realistic (1.5-4 times the task load a joint carries: the static gravity
  load plus the torque that accelerates the outstretched chain beyond it at the fastest
  reference's peak acceleration, as an actuator is sized for its task), 0, or absent;
- revolute joints are limited or continuous; prismatic joints always have a stroke;
- velocity limits, where given, exceed the fastest reference of Sec 3.4 on that joint.

A body is a list of links and joints (`bodyspec.LinkSpec`, `bodyspec.JointSpec`), written as
URDF by `bodyspec.urdf_text`. Like real URDFs, some robots carry quirks (`quirks.add_quirks`,
drawn from a child of the robot's stream, so the body is the one drawn without them): a massless
frame (a link without <inertial>, as ROS's tool0 or a sensor frame) on a fixed joint at a tip, a
point-mass link (mass, zero inertia), a joint that mimics its parent joint (<mimic>). The frame
loads massless (`bullet.load`); PyBullet ignores <mimic>, so the mimic joint is an ordinary
actuated joint (see `generate`).

`generate` writes the URDFs and `zoo.json` and runs the synthesis stage's validity checks on every
robot (`lfpid.synthesis.CHECKS`); a robot that failed one would be a bug of this module, so it raises.
"""
from __future__ import annotations

import math
import os
from dataclasses import asdict
from pathlib import Path

import numpy as np

from . import seeds
from .artifacts import read_json, write_json, write_text
from .bodyspec import JointSpec, LinkSpec, urdf_text
from .errors import LfpidError
from .quirks import add_quirks
from .references import FREQUENCY, fastest_speed

KINDS = ("arm", "legged")
#: Kinds a zoo may also be asked for (`generate(kinds=...)`): long chains with light distal links,
#: hobby-servo arms whose joints carry their task load with little effort to spare, and hands.
EXTRA_KINDS = ("chain", "servo", "hand")
#: Long chains: joints, reach (m), mass ratio of the last link to the first.
CHAIN_JOINTS, CHAIN_REACH, CHAIN_TAPER = (10, 20), (0.8, 2.0), (0.005, 0.05)
#: Hobby-servo arms: joints, reach (m), link masses (kg), effort over the task load.
SERVO_JOINTS, SERVO_REACH, SERVO_MASS, SERVO_MARGIN = (2, 6), (0.1, 0.35), (0.02, 0.15), (1.1, 1.5)
#: Serial arms: joints, total reach (m), base width share of the reach, share of prismatic joints.
ARM_JOINTS, REACH, WIDTH_SHARE, PRISMATIC_SHARE = (2, 12), (0.2, 2.0), (0.06, 0.12), 0.1
#: Link density (kg/m^3 of the link's box: structure and actuators together), the least link mass
#: (kg), length and width (m): below them a link's inertia nears the mass-matrix check's bound.
DENSITY, MIN_MASS, MIN_LINK, MIN_WIDTH = (300.0, 3000.0), 0.02, 0.06, 0.03
#: Legged bodies on a fixed base: legs, joints per leg, trunk length (m).
LEGS, LEG_JOINTS, TRUNK_LENGTH = (2, 4), (2, 3), (0.15, 1.2)
#: Joint friction (N m) and damping (N m s/rad) as shares of the static gravity load the joint
#: carries (N m; per rad/s for damping): zero with probability ZERO_SHARE, else log-uniform. Real
#: URDFs pair large values with heavy joints; the absolute values reach several N m on the large robots.
FRICTION_SHARE, DAMPING_SHARE, ZERO_SHARE = (0.005, 0.1), (0.001, 0.05), 0.25
#: Effort limit: its multiple of the task load (static gravity load + peak inertial load); the
#: shares written as 0 and left out.
EFFORT_MARGIN, ZERO_EFFORT, NO_EFFORT = (1.5, 4.0), 0.15, 0.15
#: Share of revolute joints without limits (continuous) and of joints without a velocity limit.
CONTINUOUS, NO_VELOCITY = 0.25, 0.3
#: Hands on a fixed palm: fingers, joints per finger, phalanx length (m) and mass (kg), as robot
#: hands have them (Allegro, Shadow: 0.01-0.07 kg, 0.02-0.05 m); share of fingers whose first joint
#: abducts (about the palm's normal) rather than flexes.
HAND_FINGERS, FINGER_JOINTS, PHALANX, PHALANX_MASS, ABDUCTION = (3, 5), (2, 4), (0.02, 0.06), (0.005, 0.05), 0.6
#: The least inertia of a phalanx about its centre (kg m^2): a finger's joints can move its links
#: nearly about their centres, so its least mass-matrix eigenvalue falls to a fraction of this,
#: and the check wants it above 1e-6 (`synthesis.PD_EPS`); a phalanx is made heavy enough (and, at
#: the mass bound, long enough) to carry this.
PHALANX_INERTIA = 5e-6
GRAVITY = 9.81


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _share(rng: np.random.Generator, share: tuple[float, float], load: float) -> float:
    """Friction or damping: 0, or a log-uniform share of the joint's static `load`, rounded."""
    return 0.0 if rng.random() < ZERO_SHARE else round(_log_uniform(rng, *share) * load, 6)


def _effort(rng: np.random.Generator, load: float) -> float | None:
    """A realistic limit for a task `load` (N m or N), or 0, or None (left out)."""
    u = rng.random()
    if u < ZERO_EFFORT:
        return 0.0
    if u < ZERO_EFFORT + NO_EFFORT:
        return None
    return round(max(0.5, rng.uniform(*EFFORT_MARGIN) * load), 4)


def _velocity(rng: np.random.Generator, fastest: float) -> float | None:
    """A velocity limit above `fastest` (the fastest reference speed the joint can be asked for), or None."""
    return None if rng.random() < NO_VELOCITY else round(fastest * rng.uniform(1.2, 4.0), 4)


def _revolute_range(rng: np.random.Generator) -> tuple[str, float | None, float | None]:
    if rng.random() < CONTINUOUS:
        return "continuous", None, None
    return "revolute", round(-rng.uniform(0.6, math.pi), 4), round(rng.uniform(0.6, math.pi), 4)


def _fastest(lower: float | None, upper: float | None) -> float:
    """The fastest reference of Sec 3.4 on a joint of this range (None: continuous, the span a
    `Robot` gives an unlimited joint)."""
    from .robots import UNLIMITED_HALF_RANGE  # PyBullet: `lfpid`'s parser reads this module
    if lower is None:
        lower, upper = -UNLIMITED_HALF_RANGE, UNLIMITED_HALF_RANGE
    return float(fastest_speed(lower, upper))


def _peak_acceleration(lower: float | None, upper: float | None) -> float:
    """The largest acceleration (rad/s^2 or m/s^2) a reference of Sec 3.4 asks of a joint of this range."""
    return _fastest(lower, upper) * 2 * math.pi * FREQUENCY[1]


def _chain_inertia(masses, lengths, widths, levers, prismatic: bool) -> float:
    """The outstretched chain beyond a joint: its mass (kg) for a prismatic joint, else its
    inertia about the joint (kg m^2), each box at its centre's lever plus its own moment."""
    m = np.asarray(masses, float)
    if prismatic:
        return float(m.sum())
    own = m * (np.asarray(lengths) ** 2 + np.asarray(widths) ** 2) / 12
    return float(np.dot(m, np.asarray(levers) ** 2) + own.sum())


def _box(rng_density: float, width: float, length: float) -> float:
    return max(MIN_MASS, rng_density * width * width * length)


def _joint(rng: np.random.Generator, name: str, kind: str, parent: str, child: str, origin, axis, lo, hi,
           load: float, inertia: float) -> JointSpec:
    """A joint carrying static gravity `load` (N m or N) and the chain `inertia` beyond it."""
    task = load + inertia * _peak_acceleration(lo, hi)
    return JointSpec(name, kind, parent, child, origin, axis, lo, hi, _effort(rng, task), _velocity(rng, _fastest(lo, hi)),
                     _share(rng, DAMPING_SHARE, load), _share(rng, FRICTION_SHARE, load))


def _arm(rng: np.random.Generator) -> tuple[list[LinkSpec], list[JointSpec]]:
    n = int(rng.integers(ARM_JOINTS[0], ARM_JOINTS[1] + 1))
    reach = max(_log_uniform(rng, *REACH), MIN_LINK * n)
    split = rng.uniform(0.5, 1.5, size=n)
    lengths = (reach * split / split.sum()).tolist()
    width0, density = max(MIN_WIDTH, reach * rng.uniform(*WIDTH_SHARE)), _log_uniform(rng, *DENSITY)
    widths = [max(MIN_WIDTH, width0 * (1 - 0.5 * k / max(n - 1, 1))) for k in range(n)]     # tapering to half
    masses = [_box(density, w, length) for w, length in zip(widths, lengths)]
    links = [LinkSpec("base", max(1.0, 2 * sum(masses)), (2 * width0, 2 * width0, width0), (0.0, 0.0, width0 / 2))]
    links += [LinkSpec(f"link{k + 1}", masses[k], (widths[k], widths[k], lengths[k]), (0.0, 0.0, lengths[k] / 2))
              for k in range(n)]
    joints = []
    for k in range(n):
        # the static load of the outstretched arm beyond joint k: each link's weight at its centre's distance
        levers = np.cumsum([0.0, *lengths[k:]])[:-1] + np.array(lengths[k:]) / 2
        prismatic = k > 0 and rng.random() < PRISMATIC_SHARE
        if prismatic:
            kind, lo, hi = "prismatic", 0.0, round(rng.uniform(0.1, 0.5) * lengths[k - 1], 4)
            axis, load = (0.0, 0.0, 1.0), GRAVITY * sum(masses[k:])
        else:
            kind, lo, hi = _revolute_range(rng)
            axis = (0.0, 0.0, 1.0) if k == 0 else [(0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)][int(rng.integers(3))]
            load = GRAVITY * float(np.dot(masses[k:], levers))
        origin = (0.0, 0.0, width0 if k == 0 else lengths[k - 1])
        inertia = _chain_inertia(masses[k:], lengths[k:], widths[k:], levers, prismatic)
        joints.append(_joint(rng, f"joint{k + 1}", kind, links[k].name, links[k + 1].name, origin, axis, lo, hi,
                             load, inertia))
    return links, joints


def _serial(rng: np.random.Generator, lengths: list[float], widths: list[float], masses: list[float],
            effort_margin: tuple[float, float] | None = None) -> tuple[list[LinkSpec], list[JointSpec]]:
    """A serial chain of revolute joints (limited, pitch and roll alternating after a yaw base)
    over boxes of these sizes and masses; efforts as `_joint` draws them, or `effort_margin`
    times the task load when given."""
    n = len(lengths)
    links = [LinkSpec("base", max(1.0, 2 * sum(masses)), (2 * widths[0], 2 * widths[0], widths[0]),
                      (0.0, 0.0, widths[0] / 2))]
    links += [LinkSpec(f"link{k + 1}", masses[k], (widths[k], widths[k], lengths[k]), (0.0, 0.0, lengths[k] / 2))
              for k in range(n)]
    joints = []
    for k in range(n):
        levers = np.cumsum([0.0, *lengths[k:]])[:-1] + np.array(lengths[k:]) / 2
        lo, hi = round(-rng.uniform(1.5, 2.8), 4), round(rng.uniform(1.5, 2.8), 4)
        axis = (0.0, 0.0, 1.0) if k == 0 else [(0.0, 1.0, 0.0), (1.0, 0.0, 0.0)][k % 2]
        load = GRAVITY * float(np.dot(masses[k:], levers))
        inertia = _chain_inertia(masses[k:], lengths[k:], widths[k:], levers, False)
        origin = (0.0, 0.0, widths[0] if k == 0 else lengths[k - 1])
        j = _joint(rng, f"joint{k + 1}", "revolute", links[k].name, links[k + 1].name, origin, axis, lo, hi,
                   load, inertia)
        if effort_margin is not None:
            task = load + inertia * _peak_acceleration(lo, hi)
            j = JointSpec(**{**asdict(j), "effort": round(rng.uniform(*effort_margin) * task, 6)})
        joints.append(j)
    return links, joints


def _chain(rng: np.random.Generator) -> tuple[list[LinkSpec], list[JointSpec]]:
    """A long chain whose link masses fall geometrically to `CHAIN_TAPER` of the first."""
    n = int(rng.integers(CHAIN_JOINTS[0], CHAIN_JOINTS[1] + 1))
    reach = _log_uniform(rng, *CHAIN_REACH)
    lengths = [reach / n] * n
    taper = _log_uniform(rng, *CHAIN_TAPER) ** (1 / (n - 1))
    width0, density = max(MIN_WIDTH, reach * rng.uniform(*WIDTH_SHARE) / 2), _log_uniform(rng, *DENSITY)
    mass0 = _box(density, width0, lengths[0])
    masses = [max(MIN_MASS / 4, mass0 * taper ** k) for k in range(n)]
    widths = [max(MIN_WIDTH / 2, width0 * math.sqrt(m / mass0)) for m in masses]
    return _serial(rng, lengths, widths, masses)


def _servo(rng: np.random.Generator) -> tuple[list[LinkSpec], list[JointSpec]]:
    """A hobby-servo arm: light links, every effort limit a little above its task load."""
    n = int(rng.integers(SERVO_JOINTS[0], SERVO_JOINTS[1] + 1))
    reach = _log_uniform(rng, *SERVO_REACH)
    split = rng.uniform(0.7, 1.3, size=n)
    lengths = (reach * split / split.sum()).tolist()
    masses = [_log_uniform(rng, *SERVO_MASS) for _ in range(n)]
    widths = [MIN_WIDTH] * n
    return _serial(rng, lengths, widths, masses, SERVO_MARGIN)


def _hand(rng: np.random.Generator) -> tuple[list[LinkSpec], list[JointSpec]]:
    """A hand: `HAND_FINGERS` fingers along the top edge of a fixed palm (its width along x, its
    normal y), each a chain of light phalanges tapering to the tip on revolute joints that flex it
    (about x), the first of a share `ABDUCTION` of them abducting it (about y) instead."""
    fingers = int(rng.integers(HAND_FINGERS[0], HAND_FINGERS[1] + 1))
    density, width = _log_uniform(rng, *DENSITY), rng.uniform(0.016, 0.024)
    palm = (fingers * width * rng.uniform(1.3, 1.8), width * rng.uniform(1.2, 2.0), rng.uniform(0.07, 0.11))
    links = [LinkSpec("palm", max(MIN_MASS, density * palm[0] * palm[1] * palm[2]), palm, (0.0, 0.0, palm[2] / 2))]
    joints = []
    for f in range(fingers):
        n = int(rng.integers(FINGER_JOINTS[0], FINGER_JOINTS[1] + 1))
        abducts = rng.random() < ABDUCTION
        first, taper = rng.uniform(0.035, PHALANX[1]), rng.uniform(0.7, 0.9)
        widths = [width * (1 - 0.25 * k / n) for k in range(n)]
        # a phalanx carries PHALANX_INERTIA about its centre, m (l^2 + w^2) / 12: at the mass bound it needs this length
        lengths = [float(np.clip(first * taper ** k, PHALANX[0], PHALANX[1])) for k in range(n)]
        lengths = [max(length, math.sqrt(max(0.0, 12 * PHALANX_INERTIA / PHALANX_MASS[1] - w * w)))
                   for w, length in zip(widths, lengths)]
        masses = [float(np.clip(max(density * w * w * length, 12 * PHALANX_INERTIA / (length ** 2 + w * w)), *PHALANX_MASS))
                  for w, length in zip(widths, lengths)]
        for k in reversed(range(n - 1)):            # no phalanx is lighter than the one beyond it
            masses[k] = max(masses[k], masses[k + 1])
        parent, origin = "palm", (round(palm[0] * ((f + 0.5) / fingers - 0.5), 4), 0.0, palm[2])
        for k in range(n):
            child = f"finger{f + 1}_link{k + 1}"
            links.append(LinkSpec(child, masses[k], (widths[k], widths[k], lengths[k]), (0.0, 0.0, lengths[k] / 2)))
            if k == 0 and abducts:
                axis, lo, hi = (0.0, 1.0, 0.0), round(-rng.uniform(0.3, 0.6), 4), round(rng.uniform(0.3, 0.6), 4)
            else:                                   # a finger flexes towards the palm's face, hardly back
                axis, lo, hi = (1.0, 0.0, 0.0), round(-rng.uniform(0.05, 0.3), 4), round(rng.uniform(1.2, 1.7), 4)
            levers = np.cumsum([0.0, *lengths[k:]])[:-1] + np.array(lengths[k:]) / 2
            joints.append(_joint(rng, f"finger{f + 1}_joint{k + 1}", "revolute", parent, child, origin, axis, lo, hi,
                                 GRAVITY * float(np.dot(masses[k:], levers)),
                                 _chain_inertia(masses[k:], lengths[k:], widths[k:], levers, False)))
            parent, origin = child, (0.0, 0.0, lengths[k])
    return links, joints


BUILDERS = {"chain": _chain, "servo": _servo, "hand": _hand}


def _legged(rng: np.random.Generator) -> tuple[list[LinkSpec], list[JointSpec]]:
    legs = int(rng.integers(LEGS[0], LEGS[1] + 1))
    per_leg = int(rng.integers(LEG_JOINTS[0], LEG_JOINTS[1] + 1))
    length, density = _log_uniform(rng, *TRUNK_LENGTH), _log_uniform(rng, *DENSITY)
    size = (length, length * rng.uniform(0.3, 0.6), length * rng.uniform(0.1, 0.25))
    links = [LinkSpec("trunk", max(MIN_MASS, density * size[0] * size[1] * size[2]), size, (0.0, 0.0, 0.0))]
    joints = []
    leg_length, width = length * rng.uniform(0.5, 1.2), size[2] * rng.uniform(0.3, 0.6)
    for leg in range(legs):
        angle = 2 * math.pi * (leg + 0.5) / legs          # attach points around the trunk's rim
        attach = (round(size[0] / 2 * math.cos(angle), 4), round(size[1] / 2 * math.sin(angle), 4), 0.0)
        axes = [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 1.0, 0.0)][-per_leg:]
        seg = [width * 1.5 if a == (1.0, 0.0, 0.0) else leg_length / 2 * rng.uniform(0.8, 1.2) for a in axes]
        seg_width = [width * (1 - 0.3 * k / per_leg) for k in range(per_leg)]
        seg_mass = [_box(density, w, s) for w, s in zip(seg_width, seg)]
        parent, origin = "trunk", attach
        for k, (axis, s, m) in enumerate(zip(axes, seg, seg_mass)):
            child = f"leg{leg + 1}_link{k + 1}"
            links.append(LinkSpec(child, m, (seg_width[k], seg_width[k], s), (0.0, 0.0, -s / 2)))
            kind, lo, hi = _revolute_range(rng)
            levers = np.cumsum([0.0, *seg[k:]])[:-1] + np.array(seg[k:]) / 2
            joints.append(_joint(rng, f"leg{leg + 1}_joint{k + 1}", kind, parent, child, origin, axis, lo, hi,
                                 GRAVITY * float(np.dot(seg_mass[k:], levers)),
                                 _chain_inertia(seg_mass[k:], seg[k:], seg_width[k:], levers, False)))
            parent, origin = child, (0.0, 0.0, -s)
    return links, joints



def draw(seed: int, k: int, kinds: tuple[str, ...] | None = None,
         quirks: bool = True) -> tuple[str, list[LinkSpec], list[JointSpec]]:
    """Robot k of the zoo of `seed`: (kind, links, joints), from its own stream; an arm or a
    legged body, or, with `kinds`, robot k is of kind kinds[k mod len(kinds)]. With `quirks`, the
    quirks of real URDFs (`add_quirks`) are drawn on it from a child of that stream, so the body is
    the one drawn without them."""
    rng = seeds.zoo(seed, k)
    quirk_rng = rng.spawn(1)[0]                     # spawning draws nothing from rng
    if kinds is not None:
        kind = kinds[k % len(kinds)]
        build = BUILDERS.get(kind) or {"arm": _arm, "legged": _legged}[kind]
    else:
        kind = KINDS[int(rng.random() < 0.4)]
        build = _arm if kind == "arm" else _legged
    links, joints = build(rng)
    return (kind, *add_quirks(quirk_rng, kind, links, joints)) if quirks else (kind, links, joints)


def generate(count: int, seed: int, out: str | os.PathLike, kinds: tuple[str, ...] | None = None,
             quirks: bool = True) -> list[dict]:
    """Write `count` zoo robots of `seed` as out/<name>.urdf, out/zoo.json and out/variants.json
    (the zoo as a folder of variants of base "zoo", for labelling), each robot checked. With
    `kinds` (of `KINDS` and `EXTRA_KINDS`), robot k is of kind kinds[k mod len(kinds)]; `quirks`
    as in `draw`.

    Returns one entry per robot: name, kind, file (relative to out), n_dof (movable joints: a
    fixed one is no degree of freedom), prismatic, continuous, efforts ("urdf" / "zero" / "absent"
    counts), damping and friction (max over joints), the quirks' counts (dummy_links: massless
    frames, point_masses: links of zero inertia, mimic: joints that mimic another), joints (the
    movable ones, in the order `load_robot` finds them) and fixed_joints, features
    (`lfpid.robots.Robot.features`) and checks (`lfpid.synthesis.CHECKS`, each with its value).

    What `load_robot` makes of the quirks: a frame without <inertial> is massless, as URDF says
    (`bullet.load` corrects PyBullet's default of 1 kg), a point mass is loaded as written, and
    <mimic> is ignored, so a mimic joint is one more actuated joint, controlled on its own; only
    its entry says it was one.

    Raises
    ------
    LfpidError
        A count below 1, an unknown kind, or a generated robot that fails a validity check.
    """
    from .robots import load_robot  # PyBullet: `lfpid`'s parser reads this module
    from .synthesis import check_variant, inertia_is_physical  # PyBullet: `lfpid`'s parser reads this module
    if count < 1:
        raise LfpidError(f"a zoo needs at least one robot, not {count}")
    unknown = set(kinds or ()) - set(KINDS) - set(EXTRA_KINDS)
    if unknown:
        raise LfpidError(f"unknown zoo kind {sorted(unknown)[0]!r}: one of {', '.join(KINDS + EXTRA_KINDS)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    entries = []
    for k in range(count):
        kind, links, joints = draw(seed, k, kinds, quirks)
        movable = [j for j in joints if j.type != "fixed"]
        name = f"zoo{seed}_{k:03d}_{kind}{len(movable)}"
        path = out / f"{name}.urdf"
        write_text(path, urdf_text(name, links, joints))
        robot = load_robot(str(path))
        checks = check_variant(robot, seeds.zoo_check(seed, k))
        # a point mass or a frame has no tensor to check: the zero tensor is their exact inertia
        checks["inertia_physical"] = {"passed": all(link.inertial != "box" or inertia_is_physical(np.diag(link.inertia()))
                                                    for link in links), "value": None}
        failed = [c for c, v in checks.items() if not v["passed"]]
        if failed:
            raise LfpidError(f"zoo robot {name} fails {', '.join(failed)}: the generator's ranges are wrong")
        entries.append({"name": name, "kind": kind, "file": path.name, "n_dof": len(movable),
                        "prismatic": sum(j.type == "prismatic" for j in movable),
                        "continuous": sum(j.type == "continuous" for j in movable),
                        "efforts": {"urdf": sum(bool(j.effort) for j in movable),
                                    "zero": sum(j.effort == 0.0 for j in movable),
                                    "absent": sum(j.effort is None for j in movable)},
                        "damping": max(j.damping for j in movable), "friction": max(j.friction for j in movable),
                        "dummy_links": sum(link.inertial == "none" for link in links),
                        "point_masses": sum(link.inertial == "point" for link in links),
                        "mimic": sum(j.mimic is not None for j in movable),
                        "joints": [asdict(j) for j in movable],
                        "fixed_joints": [asdict(j) for j in joints if j.type == "fixed"],
                        "features": robot.features, "checks": checks})
    write_json(out / "zoo.json", {"seed": seed, "count": count, "robots": entries})
    # a zoo folder is also a variant folder: `lfpid label` labels it, `load_dataset` reads it
    write_json(out / "variants.json", [{"id": e["name"], "base": "zoo", "urdf": e["file"], "n_dof": e["n_dof"],
                                        "checks": e["checks"]} for e in entries])
    return entries


def read_zoo(folder: str | os.PathLike) -> list[dict]:
    """The entries of a zoo written by `generate`, with each file made absolute."""
    folder = Path(folder)
    if not (folder / "zoo.json").exists():
        raise LfpidError(f"{folder} holds no zoo.json: write one with `lfpid zoo`")
    return [{**e, "file": str(folder / e["file"])} for e in read_json(folder / "zoo.json")["robots"]]
