"""Physics-constrained robot synthesis (Algorithm 1) and the validity checks of Sec 3.3.1 / App B.

Each variant is written as its own URDF, so that PyBullet's simulation *and* its dynamics queries
(`calculateMassMatrix`, `calculateInverseDynamics`, which ignore `changeDynamics`, bullet3 #4809)
see the variant. Per variant, with factors drawn once for the whole robot:

- link masses x alpha_mass ~ U(0.9, 1.1)
- link inertia tensors x alpha_inertia ~ U(0.85, 1.15) (a positive scale keeps a tensor positive
  definite and within the triangle inequality; both are checked anyway)
- link lengths x alpha_length ~ U(0.95, 1.05): every joint origin and every link's centre of mass
  offset is scaled (meshes are not: nothing touches anything)
- joint friction mu ~ U(0.05, 0.15) and damping beta ~ U(0.05, 0.2), written into each movable
  joint's <dynamics>.
"""
from __future__ import annotations

import io
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from . import bullet, seeds, validate
from .artifacts import read_json, write_bytes, write_json
from .bullet import pb
from .errors import LfpidError
from .robots import Robot, load_robot
from .references import fastest_speed
from .urdf import read, resolve_mesh

#: Perturbation ranges of Algorithm 1.
RANGES = {"mass": (0.9, 1.1), "length": (0.95, 1.05), "inertia": (0.85, 1.15),
          "friction": (0.05, 0.15), "damping": (0.05, 0.2)}
#: The same with joint friction and damping from none to what real URDFs carry (N m, N m s/rad):
#: the wide variants of chapter 11, which measures what training on them changes.
WIDE_RANGES = {**RANGES, "friction": (0.0, 2.0), "damping": (0.0, 2.0)}
#: Check settings of App B.1-B.2.
PD_CONFIGS, PD_EPS = 100, 1e-6
DRIFT_STEPS, DRIFT_LIMIT = 1000, 0.01
INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
#: The validity checks every variant goes through, as keys of its entry's "checks".
CHECKS = ("mass_matrix_pd", "velocity_limits", "energy_drift", "inertia_physical")
#: The checks claim C14 names (App B.1-B.2); the other two are this book's additions.
PAPER_CHECKS = ("mass_matrix_pd", "energy_drift")


@dataclass(frozen=True)
class Factors:
    """The perturbation of one variant: three scale factors and two absolute joint values."""

    mass: float = 1.0
    length: float = 1.0
    inertia: float = 1.0
    friction: float | None = None   #: N m; None keeps the URDF's values
    damping: float | None = None    #: N m s/rad; None keeps the URDF's values

    @classmethod
    def draw(cls, rng: np.random.Generator, ranges: dict = RANGES) -> Factors:
        return cls(**{k: float(rng.uniform(*ranges[k])) for k in ("mass", "length", "inertia", "friction", "damping")})


def _scale_xyz(el: ET.Element | None, f: float) -> None:
    if el is not None and "xyz" in el.attrib:
        el.set("xyz", " ".join(repr(float(v) * f) for v in el.get("xyz").split()))


def inertia_is_physical(tensor: np.ndarray) -> bool:
    """Positive definite with principal moments satisfying the triangle inequality."""
    w = np.linalg.eigvalsh(tensor)
    return bool(w.min() > 0 and w[0] + w[1] >= w[2] * (1 - 1e-9))


def write_variant(base_urdf: str, factors: Factors, out: str | os.PathLike) -> dict:
    """Write the perturbed URDF of `base_urdf` to `out`; return what was applied and checked per link."""
    root = read(base_urdf)
    tree = ET.ElementTree(root)
    base_dir = os.path.dirname(os.path.abspath(base_urdf))
    valid = []
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass = inertial.find("mass")
        if mass is not None:
            mass.set("value", repr(float(mass.get("value")) * factors.mass))
        _scale_xyz(inertial.find("origin"), factors.length)
        inertia = inertial.find("inertia")
        if inertia is not None:
            vals = {k: float(inertia.get(k, 0.0)) * factors.inertia for k in INERTIA_KEYS}
            for k, v in vals.items():
                inertia.set(k, repr(v))
            t = np.array([[vals["ixx"], vals["ixy"], vals["ixz"]], [vals["ixy"], vals["iyy"], vals["iyz"]],
                          [vals["ixz"], vals["iyz"], vals["izz"]]])
            valid.append(inertia_is_physical(t))
    for joint in root.findall("joint"):
        _scale_xyz(joint.find("origin"), factors.length)
        if joint.get("type") in ("revolute", "prismatic", "continuous") and (
                factors.friction is not None or factors.damping is not None):
            dyn = joint.find("dynamics")
            if dyn is None:
                dyn = ET.SubElement(joint, "dynamics")
            if factors.friction is not None:
                dyn.set("friction", repr(factors.friction))
            if factors.damping is not None:
                dyn.set("damping", repr(factors.damping))
    for mesh in root.iter("mesh"):
        # a path that only the base robot's folder resolves (relative, or a package:// found beside
        # or above it, as pybullet_data's panda keeps its meshes) made absolute; a package:// that
        # the package path finds stays as it is, portable
        name = mesh.get("filename", "")
        if name.startswith("package://") and resolve_mesh(name, base_dir, folder_only=True) is None:
            continue
        if (found := resolve_mesh(name, base_dir)) is not None:
            mesh.set("filename", found)
    buf = io.BytesIO()
    tree.write(buf, xml_declaration=True, encoding="utf-8")
    write_bytes(out, buf.getvalue())
    return {"inertia_physical": bool(all(valid))}


def mass_matrix_check(robot: Robot, rng: np.random.Generator, cid: int, body: int,
                      configs: int = PD_CONFIGS) -> dict:
    """min over `configs` random poses within limits of lambda_min(M(q)) (App B.1)."""
    spans = [j.span() for j in robot.joints]
    worst = math.inf
    for _ in range(configs):
        q = [float(rng.uniform(lo, hi)) for lo, hi in spans]
        m = np.array(pb.calculateMassMatrix(body, q, physicsClientId=cid))
        worst = min(worst, float(np.linalg.eigvalsh(m).min()))
    return {"passed": bool(worst > PD_EPS), "value": worst}


def fastest_reference_speed(robot: Robot) -> np.ndarray:
    """(n,) the largest joint speed |qd_ref| any reference of `references.random_reference` can ask
    of each joint, rad/s or m/s (`references.fastest_speed` over the joints' spans)."""
    lo, hi = np.array([j.span() for j in robot.joints]).T
    return fastest_speed(lo, hi)


def urdf_limits(urdf: str, names: list[str]) -> list[dict]:
    """Per joint of `names`, the `<limit>` attributes lower, upper, velocity its URDF gives (floats,
    None where absent or not a number). PyBullet's own reading cannot tell an inverted range from
    no limit (both come back as lower >= upper), so the file is read directly."""
    limits = {j.get("name"): j.find("limit") for j in ET.parse(urdf).getroot().iter("joint")}

    def number(el: ET.Element | None, key: str) -> float | None:
        try:
            return float(el.get(key))
        except (AttributeError, TypeError, ValueError):
            return None
    return [{k: number(limits.get(n), k) for k in ("lower", "upper", "velocity")} for n in names]


def limits_well_formed(limit: dict) -> bool:
    """Whether one joint's `urdf_limits` entry is well-formed: a range that gives lower or upper
    gives both, finite, with lower < upper (PyBullet treats any other range as no limit, so
    references would sweep +-pi over a joint the URDF meant to stop); a velocity limit is finite
    and non-negative (0 reads as none given)."""
    lo, hi, v = limit["lower"], limit["upper"], limit["velocity"]
    range_ok = (lo is None and hi is None) or (lo is not None and hi is not None and -math.inf < lo < hi < math.inf)
    return range_ok and (v is None or 0 <= v < math.inf)


def velocity_limit_check(robot: Robot) -> dict:
    """The URDF's joint limits are well-formed (`limits_well_formed`), and the fastest reference of
    Sec 3.4 (`fastest_reference_speed`) stays within every velocity limit the URDF gives.

    Returns
    -------
    dict
        passed; value: min over the joints with a velocity limit of limit / fastest reference speed
        (passes at >= 1; None when no joint gives one); joint, velocity_limit, peak_speed: that
        joint's name, its limit and its fastest reference speed (rad/s or m/s); malformed: the
        names of the joints whose limits are not well-formed.
    """
    names = [j.name for j in robot.joints]
    limits = urdf_limits(robot.urdf, names)
    malformed = [n for n, lim in zip(names, limits) if not limits_well_formed(lim)]
    ratios = [(lim["velocity"] / p, n, lim["velocity"], p)
              for n, lim, p in zip(names, limits, fastest_reference_speed(robot).tolist())
              if lim["velocity"] is not None and 0 < lim["velocity"] < math.inf and p > 0]   # a locked joint asks none
    ratio, joint, velocity, speed = min(ratios) if ratios else (None, None, None, None)
    return {"passed": bool(not malformed and (ratio is None or ratio >= 1)), "value": ratio, "joint": joint,
            "velocity_limit": velocity, "peak_speed": speed, "malformed": malformed}


def energy_drift_check(robot: Robot, cid: int, body: int, steps: int = DRIFT_STEPS) -> dict:
    """Relative energy drift over `steps` at rest under gravity compensation, zero input (App B.2).

    E = 1/2 qd^T M(q) qd + sum_k m_k g z_k, drift = |E(T) - E(0)| / max(|E(0)|, 1e-3). The
    compensation torque comes from `calculateInverseDynamics` of this very body, so a variant whose
    dynamics queries did not see its own masses would drift.
    """
    joints = robot.joint_indices
    n = robot.n_dof
    masses = [pb.getDynamicsInfo(body, li, physicsClientId=cid)[0] for li in range(pb.getNumJoints(body, physicsClientId=cid))]
    zeros = [0.0] * n
    for j, q in zip(joints, robot.nominal):
        pb.resetJointState(body, j, float(q), 0.0, physicsClientId=cid)

    def energy() -> float:
        st = pb.getJointStates(body, joints, physicsClientId=cid)
        q, qd = [s[0] for s in st], np.array([s[1] for s in st])
        m = np.array(pb.calculateMassMatrix(body, q, physicsClientId=cid))
        links = pb.getLinkStates(body, list(range(len(masses))), physicsClientId=cid)
        pe = sum(mk * -bullet.GRAVITY * ls[0][2] for mk, ls in zip(masses, links))
        return 0.5 * float(qd @ m @ qd) + pe

    e0 = energy()
    for _ in range(steps):
        q = [s[0] for s in pb.getJointStates(body, joints, physicsClientId=cid)]
        tau = pb.calculateInverseDynamics(body, q, zeros, zeros, physicsClientId=cid)
        pb.setJointMotorControlArray(body, joints, pb.TORQUE_CONTROL, forces=list(tau), physicsClientId=cid)
        pb.stepSimulation(physicsClientId=cid)
    drift = abs(energy() - e0) / max(abs(e0), 1e-3)
    return {"passed": bool(drift < DRIFT_LIMIT), "value": float(drift)}


def natural_frequency_ratio(variant: Robot, base: Robot) -> float:
    """Mean over joints of sqrt(M_ii,base / M_ii,variant) at q_nom: each joint's natural frequency
    under the same stiffness, relative to the base robot."""
    return float(np.mean(np.sqrt(base.inertia / variant.inertia)))


def natural_frequency_bound(ranges: dict = RANGES) -> tuple[float, float]:
    """The range the natural-frequency ratio can take under the perturbation `ranges`: an effective
    inertia is a sum of m L^2 terms and link inertias, so it scales by at most
    max(alpha_mass alpha_length^2, alpha_inertia) and at least the min of the same, and the ratio
    is the inverse square root of that scale."""
    heaviest = max(ranges["mass"][1] * ranges["length"][1] ** 2, ranges["inertia"][1])
    lightest = min(ranges["mass"][0] * ranges["length"][0] ** 2, ranges["inertia"][0])
    return heaviest ** -0.5, lightest ** -0.5


def stale_dynamics_drift(robot: Robot, mass_factor: float = 1.1) -> tuple[dict, dict]:
    """Why each variant is its own body (bullet3 issue 4809): `energy_drift_check` of `robot` at
    rest under gravity compensation, before and after scaling every link mass by `mass_factor`
    with `changeDynamics` once the dynamics queries have seen the model."""
    with bullet.client() as cid:
        body = robot.load(cid)
        before = energy_drift_check(robot, cid, body)        # the queries' copy is taken here
        for link in range(pb.getNumJoints(body, physicsClientId=cid)):
            m = pb.getDynamicsInfo(body, link, physicsClientId=cid)[0]
            pb.changeDynamics(body, link, mass=mass_factor * m, physicsClientId=cid)
        return before, energy_drift_check(robot, cid, body)


def check_variant(robot: Robot, rng: np.random.Generator) -> dict:
    """The checks of `CHECKS` that need the loaded robot, each with its value (`write_variant`
    checks the inertia tensors), on poses and references drawn from `rng`."""
    with bullet.client() as cid:
        body = robot.load(cid)
        pd = mass_matrix_check(robot, rng, cid, body)
        drift = energy_drift_check(robot, cid, body)
    return {"mass_matrix_pd": pd, "velocity_limits": velocity_limit_check(robot), "energy_drift": drift}


def velocity_limit_summary(variants: dict[str, list[dict]]) -> dict[str, dict]:
    """Per robot of `variants` (name -> entries of `synthesize`): how many of its variants pass
    `velocity_limit_check`, of how many, and the check of the variant closest to a limit (lowest
    value; any variant when none gives a velocity limit)."""
    out = {}
    for name, entries in variants.items():
        checks = [e["checks"]["velocity_limits"] for e in entries]
        worst = min(checks, key=lambda c: math.inf if c["value"] is None else c["value"])
        out[name] = {"passed": sum(c["passed"] for c in checks), "variants": len(checks),
                     **{k: worst[k] for k in ("joint", "velocity_limit", "peak_speed", "value")}}
    return out


def check_failures(variants: dict[str, list[dict]], check: str) -> str:
    """The robots with a variant failing `check`, for the book's prose: "franka (3 of 3)", joined
    by commas, or "none"."""
    counts = {name: (sum(not e["checks"][check]["passed"] for e in vs), len(vs)) for name, vs in variants.items()}
    return ", ".join(f"{name} ({bad} of {n})" for name, (bad, n) in counts.items() if bad) or "none"


def synthesize(spec: str, count: int, seed: int, out: str | os.PathLike, include_base: bool = True,
               wide: bool = False) -> list[dict]:
    """Write `count` variants of robot `spec` (plus the base robot itself) into `out`, with
    `out/variants.json`. Variant m draws from `seeds.variant(seed, m)`: the same seed gives the
    same variants whatever `count` is. With `wide`, friction and damping come from `WIDE_RANGES`,
    variant m is "<name>-w<m>" and draws from `seeds.wide_variant(seed, m)`.

    Parameters
    ----------
    spec
        A base-robot name or URDF path.
    count
        Variants to draw (non-negative).
    seed
        The pipeline seed.
    out
        The folder for the variant URDFs and variants.json.
    include_base
        Also write the base robot itself, as "<name>-base".

    Returns
    -------
    list of dict
        One entry per robot written: id, base, urdf (relative), factors, checks, features, n_dof and
        the mass and natural-frequency ratios to the base robot.
    """
    if count < 0:
        raise LfpidError("--count must be non-negative")
    base = load_robot(spec)
    validate.name(base.name, "robot name", spec)           # variant ids, and so file names, start with it
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    entries = []
    tag, stream, ranges = ("w", seeds.wide_variant, WIDE_RANGES) if wide else ("v", seeds.variant, RANGES)
    todo = ([("base", Factors())] if include_base else []) + [
        (f"{tag}{m:03d}", Factors.draw(stream(seed, m), ranges)) for m in range(count)]
    for tag, factors in todo:
        vid = f"{base.name}-{tag}"
        urdf = out / f"{vid}.urdf"
        applied = write_variant(base.urdf, factors, urdf)
        variant = load_robot(str(urdf))
        checks = check_variant(variant, seeds.validity(seed))
        checks["inertia_physical"] = {"passed": applied["inertia_physical"], "value": None}
        f = asdict(factors)
        f["friction"] = f["friction"] if f["friction"] is not None else float(variant.friction.mean())
        f["damping"] = f["damping"] if f["damping"] is not None else float(variant.damping.mean())
        entries.append({
            "id": vid, "base": base.name, "urdf": urdf.name, "factors": f, "checks": checks,
            "features": variant.features, "n_dof": variant.n_dof,
            "m_total_ratio": variant.features["m_total"] / base.features["m_total"],
            "natural_frequency_ratio": natural_frequency_ratio(variant, base),
        })
    write_json(out / "variants.json", entries)
    return entries


def read_variants(folder: str | os.PathLike) -> list[dict]:
    """The entries of `folder/variants.json`, each with `urdf` made absolute and checked to exist."""
    folder = Path(folder)
    path = folder / "variants.json"
    try:
        entries = read_json(path)
    except FileNotFoundError:
        raise LfpidError(f"{folder} holds no variants.json (write it with lfpid synthesize)") from None
    except ValueError as exc:
        raise LfpidError(f"{path} is corrupt: {exc}") from None
    if not isinstance(entries, list) or not all(isinstance(e, dict) and {"id", "urdf"} <= set(e) for e in entries):
        raise LfpidError(f"{path} is corrupt: expected a list of variants with 'id' and 'urdf'")
    for e in entries:
        validate.name(e["id"], "variant id", str(path))         # an id becomes labels/<id>.json: never a path
        validate.name(os.path.basename(str(e["urdf"])), "URDF name", str(path))
        if os.path.isabs(str(e["urdf"])) or ".." in Path(str(e["urdf"])).parts:
            raise LfpidError(f"{path}: variant {e['id']}'s URDF {e['urdf']!r} lies outside the folder")
        e["urdf"] = str(folder / e["urdf"])
        if not os.path.isfile(e["urdf"]):
            raise LfpidError(f"variant {e['id']}: URDF file {e['urdf']} is missing")
    return entries
