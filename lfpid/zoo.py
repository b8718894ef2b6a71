"""A procedural robot zoo: serial arms and branched legged bodies, written as URDFs, for testing
tuning on robots no training saw.

Every robot is drawn from its own stream (`seeds.zoo`), so a zoo is a pure function of (seed,
count). Its bodies are physically valid by construction:

- links are solid boxes, so each inertia tensor is that of a box (positive, within the triangle
  inequality); link masses span 0.05-20 kg (arms) and trunks 0.5-50 kg (legged bodies);
- link lengths 0.05-0.6 m, cross-sections 4-12 % of the robot's scale;
- joint damping and friction are 0 or log-uniform over 0.01-3 (N m s/rad, N m): the range real
  URDFs carry, beyond the 0.05-0.2 the variants are trained on;
- effort limits are realistic (1.5-4 times the static gravity load a joint carries), 0, or
  absent; revolute joints are limited or continuous; prismatic joints always have a stroke;
- velocity limits, where given, exceed the fastest reference of Sec 3.4 on that joint.

`generate` writes the URDFs and `zoo.json` and runs the synthesis stage's validity checks on every
robot (`lfpid.synthesis.CHECKS`); a robot that failed one would be a bug of this module, so it raises.
"""
from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from . import seeds
from .artifacts import read_json, write_json
from .errors import LfpidError

KINDS = ("arm", "legged")
#: Serial arms: joints, link length (m), link mass (kg), share of prismatic joints.
ARM_JOINTS, LINK_LENGTH, LINK_MASS, PRISMATIC_SHARE = (2, 12), (0.05, 0.6), (0.05, 20.0), 0.1
#: Legged bodies on a fixed base: legs, joints per leg, trunk mass (kg), leg mass share of the trunk.
LEGS, LEG_JOINTS, TRUNK_MASS, LEG_SHARE = (2, 4), (2, 3), (0.5, 50.0), (0.02, 0.15)
#: Joint damping (N m s/rad) and friction (N m): zero with probability ZERO_SHARE, else log-uniform.
DYNAMICS, ZERO_SHARE = (0.01, 3.0), 0.25
#: Effort limit: its multiple of the static gravity load; the shares written as 0 and left out.
EFFORT_MARGIN, ZERO_EFFORT, NO_EFFORT = (1.5, 4.0), 0.15, 0.15
#: Share of revolute joints without limits (continuous) and of joints without a velocity limit.
CONTINUOUS, NO_VELOCITY = 0.25, 0.3
GRAVITY = 9.81


@dataclass(frozen=True)
class JointSpec:
    """One movable joint of a zoo robot as written into its URDF."""

    name: str
    type: str                   #: "revolute", "continuous" or "prismatic"
    parent: str
    child: str
    origin: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float | None         #: None: no range (continuous)
    upper: float | None
    effort: float | None        #: None: attribute left out
    velocity: float | None
    damping: float
    friction: float


@dataclass(frozen=True)
class LinkSpec:
    """One link: a solid box of `size` (m, x y z) and `mass` (kg), its centre at `com` (m)."""

    name: str
    mass: float
    size: tuple[float, float, float]
    com: tuple[float, float, float]

    def inertia(self) -> tuple[float, float, float]:
        """The box's principal moments (kg m^2) about its centre: m (b^2 + c^2) / 12, ..."""
        a, b, c = self.size
        return (self.mass * (b * b + c * c) / 12, self.mass * (a * a + c * c) / 12, self.mass * (a * a + b * b) / 12)


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _dynamics(rng: np.random.Generator) -> float:
    return 0.0 if rng.random() < ZERO_SHARE else _log_uniform(rng, *DYNAMICS)


def _effort(rng: np.random.Generator, load: float) -> float | None:
    """A realistic limit for a static `load` (N m or N), or 0, or None (left out)."""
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
    """The fastest reference speed of Sec 3.4 on a joint of this range (see `synthesis.fastest_reference_speed`)."""
    from .simulation import AMPLITUDE, FREQUENCY, RANGE_USE
    half = math.pi if lower is None else RANGE_USE * (upper - lower) / 2
    return min(AMPLITUDE[1], half) * 2 * math.pi * FREQUENCY[1]


def _arm(rng: np.random.Generator) -> tuple[list[LinkSpec], list[JointSpec]]:
    n = int(rng.integers(ARM_JOINTS[0], ARM_JOINTS[1] + 1))
    scale = _log_uniform(rng, *LINK_MASS)               # the first link's mass; later links taper
    lengths = [_log_uniform(rng, *LINK_LENGTH) for _ in range(n)]
    width = 0.04 + 0.08 * rng.random()                   # m, a cross-section shared by the links
    masses = [max(LINK_MASS[0], scale * 0.85 ** k) for k in range(n)]
    links = [LinkSpec("base", max(1.0, 2 * scale), (0.2, 0.2, 0.1), (0.0, 0.0, 0.05))]
    links += [LinkSpec(f"link{k + 1}", masses[k], (width, width, lengths[k]), (0.0, 0.0, lengths[k] / 2))
              for k in range(n)]
    joints = []
    for k in range(n):
        below = sum(masses[k:])                          # what joint k carries
        reach = sum(lengths[k:])
        prismatic = k > 0 and rng.random() < PRISMATIC_SHARE
        if prismatic:
            kind, lo, hi = "prismatic", 0.0, round(rng.uniform(0.05, 0.4), 4)
            axis, load = (0.0, 0.0, 1.0), GRAVITY * below
        else:
            kind, lo, hi = _revolute_range(rng)
            axis = (0.0, 0.0, 1.0) if k == 0 else [(0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)][int(rng.integers(3))]
            load = GRAVITY * below * reach / 2
        origin = (0.0, 0.0, 0.1 if k == 0 else lengths[k - 1])
        joints.append(JointSpec(f"joint{k + 1}", kind, links[k].name, links[k + 1].name, origin, axis, lo, hi,
                                _effort(rng, load), _velocity(rng, _fastest(lo, hi)), _dynamics(rng), _dynamics(rng)))
    return links, joints


def _legged(rng: np.random.Generator) -> tuple[list[LinkSpec], list[JointSpec]]:
    legs = int(rng.integers(LEGS[0], LEGS[1] + 1))
    per_leg = int(rng.integers(LEG_JOINTS[0], LEG_JOINTS[1] + 1))
    trunk_mass = _log_uniform(rng, *TRUNK_MASS)
    size = (rng.uniform(0.2, 1.0), rng.uniform(0.1, 0.5), rng.uniform(0.05, 0.2))
    links = [LinkSpec("trunk", trunk_mass, size, (0.0, 0.0, 0.0))]
    joints = []
    leg_length = rng.uniform(0.25, 1.0) * size[0]
    width = 0.1 * min(size[:2])
    for leg in range(legs):
        angle = 2 * math.pi * (leg + 0.5) / legs          # attach points around the trunk's rim
        attach = (round(size[0] / 2 * math.cos(angle), 4), round(size[1] / 2 * math.sin(angle), 4), 0.0)
        mass = trunk_mass * rng.uniform(*LEG_SHARE)
        axes = [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 1.0, 0.0)][-per_leg:]
        seg = [leg_length * rng.uniform(0.1, 0.5) if a == (1.0, 0.0, 0.0) else leg_length / 2 * rng.uniform(0.7, 1.3)
               for a in axes]
        seg_mass = [mass * s / sum(seg) for s in seg]
        parent, origin = "trunk", attach
        for k, (axis, length, m) in enumerate(zip(axes, seg, seg_mass)):
            child = f"leg{leg + 1}_link{k + 1}"
            links.append(LinkSpec(child, max(0.02, m), (width, width, length), (0.0, 0.0, -length / 2)))
            kind, lo, hi = _revolute_range(rng)
            load = GRAVITY * sum(seg_mass[k:]) * sum(seg[k:]) / 2
            joints.append(JointSpec(f"leg{leg + 1}_joint{k + 1}", kind, parent, child, origin, axis, lo, hi,
                                    _effort(rng, load), _velocity(rng, _fastest(lo, hi)), _dynamics(rng),
                                    _dynamics(rng)))
            parent, origin = child, (0.0, 0.0, -length)
    return links, joints


def _xyz(v) -> str:
    return " ".join(f"{x:.6g}" for x in v)


def urdf_text(name: str, links: list[LinkSpec], joints: list[JointSpec]) -> str:
    """The URDF of a zoo robot: links with box inertials (no geometry: nothing collides) and joints."""
    robot = ET.Element("robot", name=name)
    for link in links:
        el = ET.SubElement(ET.SubElement(robot, "link", name=link.name), "inertial")
        ET.SubElement(el, "origin", xyz=_xyz(link.com), rpy="0 0 0")
        ET.SubElement(el, "mass", value=f"{link.mass:.6g}")
        ixx, iyy, izz = link.inertia()
        ET.SubElement(el, "inertia", ixx=f"{ixx:.6g}", ixy="0", ixz="0", iyy=f"{iyy:.6g}", iyz="0", izz=f"{izz:.6g}")
    for j in joints:
        el = ET.SubElement(robot, "joint", name=j.name, type=j.type)
        ET.SubElement(el, "parent", link=j.parent)
        ET.SubElement(el, "child", link=j.child)
        ET.SubElement(el, "origin", xyz=_xyz(j.origin), rpy="0 0 0")
        ET.SubElement(el, "axis", xyz=_xyz(j.axis))
        limit = {k: f"{v:.6g}" for k, v in (("lower", j.lower), ("upper", j.upper), ("effort", j.effort),
                                             ("velocity", j.velocity)) if v is not None}
        ET.SubElement(el, "limit", **limit)
        ET.SubElement(el, "dynamics", damping=f"{j.damping:.6g}", friction=f"{j.friction:.6g}")
    ET.indent(robot)
    return ET.tostring(robot, encoding="unicode") + "\n"


def draw(seed: int, k: int) -> tuple[str, list[LinkSpec], list[JointSpec]]:
    """Robot k of the zoo of `seed`: (kind, links, joints), from its own stream."""
    rng = seeds.zoo(seed, k)
    kind = KINDS[int(rng.random() < 0.4)]
    return (kind, *(_arm(rng) if kind == "arm" else _legged(rng)))


def generate(count: int, seed: int, out: str | os.PathLike) -> list[dict]:
    """Write `count` zoo robots of `seed` as out/<name>.urdf and out/zoo.json, each checked.

    Returns one entry per robot: name, kind, file (relative to out), n_dof, prismatic, continuous,
    efforts ("urdf" / "zero" / "absent" counts), damping and friction (max over joints), features
    (`lfpid.robots.Robot.features`) and checks (`lfpid.synthesis.CHECKS`, each with its value).

    Raises
    ------
    LfpidError
        A count below 1, or a generated robot that fails a validity check.
    """
    from .robots import load_robot
    from .synthesis import check_variant, inertia_is_physical
    if count < 1:
        raise LfpidError(f"a zoo needs at least one robot, not {count}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    entries = []
    for k in range(count):
        kind, links, joints = draw(seed, k)
        name = f"zoo{seed}_{k:03d}_{kind}{len(joints)}"
        path = out / f"{name}.urdf"
        path.write_text(urdf_text(name, links, joints))
        robot = load_robot(str(path))
        checks = check_variant(robot, seed)
        checks["inertia_physical"] = {"passed": all(inertia_is_physical(np.diag(link.inertia())) for link in links),
                                      "value": None}
        failed = [c for c, v in checks.items() if not v["passed"]]
        if failed:
            raise LfpidError(f"zoo robot {name} fails {', '.join(failed)}: the generator's ranges are wrong")
        entries.append({"name": name, "kind": kind, "file": path.name, "n_dof": len(joints),
                        "prismatic": sum(j.type == "prismatic" for j in joints),
                        "continuous": sum(j.type == "continuous" for j in joints),
                        "efforts": {"urdf": sum(bool(j.effort) for j in joints),
                                    "zero": sum(j.effort == 0.0 for j in joints),
                                    "absent": sum(j.effort is None for j in joints)},
                        "damping": max(j.damping for j in joints), "friction": max(j.friction for j in joints),
                        "joints": [asdict(j) for j in joints], "features": robot.features, "checks": checks})
    write_json(out / "zoo.json", {"seed": seed, "count": count, "robots": entries})
    return entries


def read_zoo(folder: str | os.PathLike) -> list[dict]:
    """The entries of a zoo written by `generate`, with each file made absolute."""
    folder = Path(folder)
    if not (folder / "zoo.json").exists():
        raise LfpidError(f"{folder} holds no zoo.json: write one with `lfpid zoo`")
    return [{**e, "file": str(folder / e["file"])} for e in read_json(folder / "zoo.json")["robots"]]
