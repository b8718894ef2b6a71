"""The quirks of real URDFs, drawn on a zoo body (`add_quirks`), and what the loader makes of each:

- a massless frame: a link without <inertial> (as ROS's tool0, ee_link or a sensor frame) on a
  fixed joint at the far end of a tip link. URDF says it has no mass; PyBullet would give it
  1 kg, so `bullet.load` corrects it to massless, and the fixed joint is no degree of freedom;
- a point mass: a link with its mass and zero inertia, loaded as written; only a link whose joint
  still moves enough of it (`POINT_MASS_INERTIA`) is made one, so the mass matrix stays positive
  definite;
- a mimic joint: a revolute joint that mimics the revolute joint before it on the same axis
  (<mimic>, multiplier 1, offset 0). PyBullet ignores <mimic>, so the loaded robot controls it as
  an ordinary actuated joint, on its own; only the zoo's entry says it was one.

`lfpid.zoo.draw` draws them from their own stream (a child of the robot's), so the body is the
one drawn without them.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .bodyspec import JointSpec, LinkSpec

#: Quirks of real URDFs, each drawn per robot with its probability (`add_quirks`): a massless frame (no
#: <inertial>) on a fixed joint at a tip, a link with mass but zero inertia (a point mass), a joint
#: that mimics its parent joint (<mimic>).
DUMMY_SHARE, POINT_MASS_SHARE, MIMIC_SHARE = 0.15, 0.1, 0.1
#: Names of a serial robot's massless tip frame, as ROS URDFs name them (a branched robot's is
#: named after its leg or finger).
FRAME_NAMES = ("tool0", "ee_link", "tcp", "camera_link")
#: The least inertia (kg m^2) a point-mass link keeps about its joint, m r^2 (r: its centre's distance
#: from the axis), so that the mass matrix stays above the check's bound (`synthesis.PD_EPS`, 1e-6):
#: at 1e-5 a fingertip point mass brought a hand's least eigenvalue to 1.04e-6.
POINT_MASS_INERTIA = 2e-5


def _point_mass_keeps_inertia(link: LinkSpec, joint: JointSpec) -> bool:
    """Whether `link` may be a point mass: its joint still moves POINT_MASS_INERTIA of it (a
    prismatic joint its mass; a revolute one its mass at the centre's distance from the axis), so
    that the mass matrix stays positive definite."""
    if joint.type == "prismatic":
        return True
    com, axis = np.asarray(link.com), np.asarray(joint.axis)
    return link.mass * float(np.sum((com - np.dot(com, axis) * axis) ** 2)) >= POINT_MASS_INERTIA


def add_quirks(rng: np.random.Generator, kind: str, links: list[LinkSpec],
               joints: list[JointSpec]) -> tuple[list[LinkSpec], list[JointSpec]]:
    """The quirks of real URDFs on a drawn body, each with its probability, from their own stream
    `rng`: a box link made a point mass (`POINT_MASS_SHARE`, where its joint still moves mass),
    a revolute joint made to mimic the revolute joint before it on the same axis (`MIMIC_SHARE`),
    and a massless frame (`DUMMY_SHARE`, no <inertial>) on a fixed joint at the end of a tip link."""
    links, joints = list(links), list(joints)
    by_child = {j.child: j for j in joints}
    point, mimic, dummy = rng.random(3)             # one draw each: a quirk's odds do not hang on another's
    if point < POINT_MASS_SHARE:
        fits = [i for i, link in enumerate(links) if link.name in by_child
                and _point_mass_keeps_inertia(link, by_child[link.name])]
        if fits:
            i = fits[int(rng.integers(len(fits)))]
            links[i] = replace(links[i], inertial="point")
    if mimic < MIMIC_SHARE:
        fits = [i for i, j in enumerate(joints) if j.type == "revolute" and j.parent in by_child
                and by_child[j.parent].type == "revolute" and by_child[j.parent].axis == j.axis]
        if fits:
            i = fits[int(rng.integers(len(fits)))]
            joints[i] = replace(joints[i], mimic=by_child[joints[i].parent].name)
    if dummy < DUMMY_SHARE:
        starts = {j.parent for j in joints}
        tips = [link for link in links if link.name in by_child and link.name not in starts]
        tip = tips[int(rng.integers(len(tips)))]
        if kind in ("legged", "hand"):              # leg1_link3 -> leg1_foot, finger2_link3 -> finger2_tip
            name = f"{tip.name.split('_')[0]}_{'foot' if kind == 'legged' else 'tip'}"
        else:
            name = FRAME_NAMES[int(rng.integers(len(FRAME_NAMES)))]
        links.append(LinkSpec(name, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), inertial="none"))
        # the frame sits at the tip's far end: every link's box reaches twice its centre's offset
        joints.append(JointSpec(f"{name}_joint", "fixed", tip.name, name, tuple(2 * c for c in tip.com),
                                (0.0, 0.0, 0.0), None, None, None, None, 0.0, 0.0))
    return links, joints
