"""A robot as link and joint specifications, and its URDF text: what the zoo (`lfpid.zoo`) draws
and writes. A link is a solid box, a point mass or a massless frame; a joint is movable (revolute,
continuous or prismatic, with its limits and dynamics) or fixed. The URDF has inertials and no
geometry: nothing collides.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass


@dataclass(frozen=True)
class JointSpec:
    """One joint of a zoo robot as written into its URDF: movable, or fixed (a frame's; no axis,
    limit or dynamics written)."""

    name: str
    type: str                   #: "revolute", "continuous", "prismatic" or "fixed"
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
    mimic: str | None = None    #: the joint it mimics (multiplier 1, offset 0), or None


@dataclass(frozen=True)
class LinkSpec:
    """One link: a solid box of `size` (m, x y z) and `mass` (kg), its centre at `com` (m); or, as
    real URDFs have them, a point mass (`inertial` "point": the mass, zero inertia) or a massless
    frame ("none": no <inertial> element, mass 0)."""

    name: str
    mass: float
    size: tuple[float, float, float]
    com: tuple[float, float, float]
    inertial: str = "box"       #: "box", "point" or "none"

    def inertia(self) -> tuple[float, float, float]:
        """The box's principal moments (kg m^2) about its centre: m (b^2 + c^2) / 12, ...; zero
        for a point mass or a frame."""
        if self.inertial != "box":
            return 0.0, 0.0, 0.0
        a, b, c = self.size
        return (self.mass * (b * b + c * c) / 12, self.mass * (a * a + c * c) / 12, self.mass * (a * a + b * b) / 12)


def _xyz(v) -> str:
    return " ".join(f"{x:.6g}" for x in v)


def urdf_text(name: str, links: list[LinkSpec], joints: list[JointSpec]) -> str:
    """The URDF of a zoo robot: links with box inertials (no geometry: nothing collides), point
    masses (zero inertia) or none (a frame), and joints (a fixed one with no axis, limit or dynamics)."""
    robot = ET.Element("robot", name=name)
    for link in links:
        el = ET.SubElement(robot, "link", name=link.name)
        if link.inertial == "none":
            continue
        el = ET.SubElement(el, "inertial")
        ET.SubElement(el, "origin", xyz=_xyz(link.com), rpy="0 0 0")
        ET.SubElement(el, "mass", value=f"{link.mass:.6g}")
        ixx, iyy, izz = link.inertia()
        ET.SubElement(el, "inertia", ixx=f"{ixx:.6g}", ixy="0", ixz="0", iyy=f"{iyy:.6g}", iyz="0", izz=f"{izz:.6g}")
    for j in joints:
        el = ET.SubElement(robot, "joint", name=j.name, type=j.type)
        ET.SubElement(el, "parent", link=j.parent)
        ET.SubElement(el, "child", link=j.child)
        ET.SubElement(el, "origin", xyz=_xyz(j.origin), rpy="0 0 0")
        if j.type == "fixed":
            continue
        ET.SubElement(el, "axis", xyz=_xyz(j.axis))
        limit = {k: f"{v:.6g}" for k, v in (("lower", j.lower), ("upper", j.upper), ("effort", j.effort),
                                             ("velocity", j.velocity)) if v is not None}
        ET.SubElement(el, "limit", **limit)
        ET.SubElement(el, "dynamics", damping=f"{j.damping:.6g}", friction=f"{j.friction:.6g}")
        if j.mimic is not None:
            ET.SubElement(el, "mimic", joint=j.mimic, multiplier="1", offset="0")
    ET.indent(robot)
    return ET.tostring(robot, encoding="unicode") + "\n"
