"""Reading a URDF as ROS packages write it, before PyBullet does.

`check` refuses, in one line naming the link or joint, what would otherwise crash deep in the
simulator or load silently wrong: a link or joint without a name, with one too long or used twice,
a joint between links the URDF lacks, a link that is its own parent or has two (PyBullet
crashes the process on these), a mass or inertia that is negative, NaN or not a number, a joint
whose lower limit lies above its upper one, a joint type lfpid cannot control (spherical, planar,
floating), and several root links. A NUL byte or whitespace at the end of the file, which PyBullet
accepts, is accepted too.

`loadable` gives the file PyBullet loads. Most URDFs load as they are. A copy (in this process's
temporary folder, removed at exit) is written when:

- a link has no <inertial>: URDF makes it massless (a tool or sensor frame), PyBullet would give
  it 1 kg and a unit inertia, a phantom load at an arm's tip; the copy gives it `MASSLESS_KG`.
  Bullet's multibody needs a mass above 0 on a child link. A copy, not `changeDynamics`, since
  `calculateMassMatrix` and `calculateInverseDynamics` ignore the latter (bullet3 issue 4809);
- a mesh is named `package://pkg/...`: it is looked up as <dir>/pkg/... in each folder of
  ROS_PACKAGE_PATH (which `lfpid --package-path` extends), then, as PyBullet does, relative to the
  URDF's folder and the `ANCESTORS` folders above it (pkg/urdf/robot.urdf in a source tree);
- a mesh cannot be found at all: its <visual> or <collision> element is dropped, since the
  dynamics need the inertials alone, and one warning names the first missing file.

Relative mesh paths are made absolute from the original's folder in every copy.
"""
from __future__ import annotations

import atexit
import functools
import math
import os
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .errors import LfpidError

#: What a link without <inertial> weighs here (kg), and its inertia (kg m^2).
MASSLESS_KG, MASSLESS_INERTIA = 1e-6, 1e-12
#: How many folders above a URDF's own a package:// mesh is looked for.
ANCESTORS = 3
#: The largest mass (kg) and moment of inertia (kg m^2) a link may have: no robot link weighs a
#: thousand tonnes, and a value beyond is a typo or an attack (1e300 overflows the dynamics).
MASS_MAX, INERTIA_MAX = 1e6, 1e6
#: The longest link or joint name (characters): PyBullet crashes on names beyond about 1,024.
NAME_MAX = 1000
#: The joint types lfpid controls (fixed ones join their links), and those it refuses.
CONTROLLED, UNSUPPORTED = ("revolute", "continuous", "prismatic", "fixed"), ("spherical", "planar", "floating")


def read(path: str) -> ET.Element:
    """The root element of a URDF file, tolerant of the trailing NUL bytes and whitespace
    PyBullet accepts; `LfpidError` for a file that is no URDF."""
    try:
        with open(path, "rb") as fh:
            data = fh.read().rstrip(b"\0 \t\r\n")
        root = ET.fromstring(data)
    except (ET.ParseError, OSError) as exc:
        raise LfpidError(f"{path} is not a URDF file: {exc}") from None
    if root.tag != "robot":
        raise LfpidError(f"{path} is not a URDF file: root element is <{root.tag}>, expected <robot>")
    return root


def _number(el, attr: str, where: str, default: float | None = None, infinite: bool = False) -> float:
    """A numeric attribute; NaN refused, and an infinity unless `infinite` (a limit may be one)."""
    raw = el.get(attr)
    if raw is None and default is not None:
        return default
    try:
        value = float(raw)
    except (TypeError, ValueError):
        raise LfpidError(f"{where}: {attr} {raw!r} is not a number") from None
    if math.isnan(value) or (math.isinf(value) and not infinite):
        raise LfpidError(f"{where}: {attr} is {raw}")
    return value


def check(root: ET.Element, path: str) -> None:
    """Refuse, naming the link or joint, what lfpid cannot load right (the module docstring)."""
    _check_names(root, path)
    _check_links(root, path)
    _check_joints(root, path)


def _check_names(root: ET.Element, path: str) -> None:
    """The tree PyBullet can hold: every link and joint named, at most `NAME_MAX` characters, no
    name twice, every joint between two links of the URDF, no link its own parent, no link with
    two parents. PyBullet crashes the process (a segmentation fault) on the first three."""
    links = [link.get("name") for link in root.findall("link")]
    for kind, names in (("link", links), ("joint", [j.get("name") for j in root.findall("joint")])):
        seen = set()
        for name in names:
            if not name:
                raise LfpidError(f"{path}: a {kind} has no name")
            if len(name) > NAME_MAX:
                raise LfpidError(f"{path}: a {kind} name is {len(name)} characters long, beyond {NAME_MAX}")
            if name in seen:
                raise LfpidError(f"{path}: two {kind}s are named {name!r}")
            seen.add(name)
    parent_of, known = {}, set(links)
    for joint in root.findall("joint"):
        where = f"{path}: joint {joint.get('name')!r}"
        ends = [None if (e := joint.find(end)) is None else e.get("link") for end in ("parent", "child")]
        for end, link in zip(("parent", "child"), ends):
            if link not in known:
                raise LfpidError(f"{where} names a {end} link {link!r} the URDF does not have")
        parent, child = ends
        if parent == child:
            raise LfpidError(f"{where} has link {child!r} as its own parent")
        if child in parent_of:
            raise LfpidError(f"{path}: link {child!r} has two parents, joints {parent_of[child]!r} and "
                             f"{joint.get('name')!r}: a robot is one tree")
        parent_of[child] = joint.get("name")


def _check_links(root: ET.Element, path: str) -> None:
    # the robot's own <link> and <joint> elements only: a <transmission> or <gazebo> block names joints too
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        where = f"{path}: link {link.get('name')!r}"
        mass = inertial.find("mass")
        m = 0.0 if mass is None else _number(mass, "value", where + " mass")
        if m < 0:
            raise LfpidError(f"{where} has a negative mass ({mass.get('value')} kg)")
        if m > MASS_MAX:
            raise LfpidError(f"{where} has a mass of {m:g} kg, beyond {MASS_MAX:g}")
        inertia = inertial.find("inertia")
        if inertia is not None:
            v = {a: _number(inertia, a, where + " inertia", 0.0) for a in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
            if min(v["ixx"], v["iyy"], v["izz"]) < 0:
                raise LfpidError(f"{where} has a negative moment of inertia")
            if max(abs(x) for x in v.values()) > INERTIA_MAX:
                raise LfpidError(f"{where} has an inertia beyond {INERTIA_MAX:g} kg m^2")
            tensor = [[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]]
            if min(_eigenvalues(tensor)) < -1e-9 * max(1.0, max(v["ixx"], v["iyy"], v["izz"])):
                raise LfpidError(f"{where} has an inertia tensor that is not positive semi-definite")


def _check_joints(root: ET.Element, path: str) -> None:
    children = set()
    for joint in root.findall("joint"):
        kind, where = joint.get("type"), f"{path}: joint {joint.get('name')!r}"
        if kind in UNSUPPORTED:
            raise LfpidError(f"{where} is {kind}: lfpid controls revolute, continuous and prismatic joints")
        if kind not in CONTROLLED:
            raise LfpidError(f"{where} has the unknown type {kind!r}")
        limit = joint.find("limit")
        if limit is not None and kind in ("revolute", "prismatic") and {"lower", "upper"} <= set(limit.keys()):
            lo, hi = (_number(limit, a, where, infinite=True) for a in ("lower", "upper"))
            if lo > hi:
                raise LfpidError(f"{where} has its lower limit {lo:g} above its upper limit {hi:g}")
        for attr in ("effort", "velocity"):     # 0 or absent: none given (the effort falls back, `robots`)
            if limit is not None and attr in limit.keys() and _number(limit, attr, where, infinite=True) < 0:
                raise LfpidError(f"{where} has a negative {attr} limit ({limit.get(attr)})")
        child = joint.find("child")
        if child is not None:
            children.add(child.get("link"))
    roots = [link.get("name") for link in root.findall("link") if link.get("name") not in children]
    if len(roots) > 1:
        raise LfpidError(f"{path} has {len(roots)} root links ({', '.join(roots[:3])}): a robot is one tree")


def _eigenvalues(tensor: list[list[float]]) -> list[float]:
    return np.linalg.eigvalsh(np.array(tensor)).tolist()


def loadable(path: str) -> str:
    """The file PyBullet loads for `path`: itself, or a rewritten copy (the module docstring)."""
    try:
        stamp = os.stat(path).st_mtime_ns
    except OSError:                 # a name on PyBullet's search path: pybullet_data's robots load as they are
        return path
    return _loadable(os.path.abspath(path), stamp, os.environ.get("ROS_PACKAGE_PATH", ""))


@functools.lru_cache(maxsize=256)
def _loadable(path: str, stamp: int, package_path: str) -> str:
    try:
        root = read(path)
    except LfpidError:
        return path                 # not ours to judge here: PyBullet says whether it loads
    changed = False
    for link in root.findall("link"):
        if link.find("inertial") is None:
            el = ET.SubElement(link, "inertial")
            ET.SubElement(el, "mass", value=repr(MASSLESS_KG))
            ET.SubElement(el, "inertia", ixx=repr(MASSLESS_INERTIA), iyy=repr(MASSLESS_INERTIA),
                          izz=repr(MASSLESS_INERTIA), ixy="0", ixz="0", iyz="0")
            changed = True
    folder, missing = os.path.dirname(path), []
    packages = [d for d in package_path.split(os.pathsep) if d]
    for link in root.findall("link"):
        for kind in ("visual", "collision"):
            for geometry in link.findall(kind):
                mesh = geometry.find("geometry/mesh")
                name = "" if mesh is None else mesh.get("filename", "")
                if not name:
                    continue
                found = _mesh(name, folder, packages)
                if found is None:
                    link.remove(geometry)
                    missing.append(name)
                    changed = True
                elif found != name:
                    mesh.set("filename", found)     # absolute in any copy
                    # PyBullet finds package://REL beside the URDF itself; elsewhere it needs the copy
                    own = os.path.join(folder, name[len("package://"):])
                    changed = changed or (name.startswith("package://") and found != own)
    if missing:
        print(f"lfpid: warning: {path}: {len(missing)} mesh file(s) not found, first {missing[0]}; "
              "loaded without that geometry (the inertials suffice)", file=sys.stderr)
    if not changed:
        return path
    fd, copy = tempfile.mkstemp(suffix=".urdf", prefix="loadable-", dir=_scratch())
    with os.fdopen(fd, "wb") as f:
        f.write(ET.tostring(root))
    return copy


def resolve_mesh(name: str, folder: str, folder_only: bool = False) -> str | None:
    """Where the mesh reference `name` of a URDF in `folder` points, by ROS_PACKAGE_PATH (unless
    `folder_only`) for a package:// one, then by the folder and those above it: an absolute path
    that exists, or None."""
    packages = [] if folder_only else [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    return _mesh(name, folder, packages)


def _mesh(name: str, folder: str, packages: list[str]) -> str | None:
    """Where a mesh reference points: an absolute path that exists, or None."""
    if name.startswith("package://"):
        rel = name[len("package://"):]
        # ROS's package path first; then as PyBullet reads it (relative to the URDF's folder), and
        # the folders above it, where a package sits in a ROS source tree (pkg/urdf/robot.urdf)
        up = [folder, *[str(p) for p in list(Path(folder).parents)[:ANCESTORS]]]
        hits = [os.path.join(d, rel) for d in [*packages, *up] if os.path.isfile(os.path.join(d, rel))]
        return hits[0] if hits else None
    if name.startswith("file://"):
        name = name[len("file://"):]
    full = name if os.path.isabs(name) else os.path.join(folder, name)
    return full if os.path.isfile(full) else None


@functools.lru_cache(maxsize=1)
def _scratch() -> str:
    folder = tempfile.mkdtemp(prefix="lfpid-")
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return folder
