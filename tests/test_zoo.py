"""lfpid.zoo: procedurally generated robots, deterministic by seed, valid by construction."""
import json
import math
import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest

from lfpid.bodyspec import LinkSpec, urdf_text
from lfpid.cli import main
from lfpid.errors import LfpidError
from lfpid.robots import load_robot
from lfpid.synthesis import CHECKS, inertia_is_physical
from lfpid.zoo import ARM_JOINTS, LEG_JOINTS, LEGS, draw, generate, read_zoo

COUNT = 24


@pytest.fixture(scope="module")
def zoo(tmp_path_factory):
    out = tmp_path_factory.mktemp("zoo")
    return out, generate(COUNT, 3, out)


def test_every_robot_passes_the_synthesis_checks_and_loads(zoo):
    out, entries = zoo
    assert len(entries) == COUNT and {e["kind"] for e in entries} == {"arm", "legged"}
    for e in entries:
        assert set(e["checks"]) == set(CHECKS) and all(c["passed"] for c in e["checks"].values()), e["name"]
        robot = load_robot(str(out / e["file"]))
        assert robot.n_dof == e["n_dof"] and robot.features == pytest.approx(e["features"])
        assert [j.name for j in robot.joints] == [j["name"] for j in e["joints"]]       # the movable ones, in order
        assert len(e["fixed_joints"]) == e["dummy_links"] and e["mimic"] == sum(bool(j["mimic"]) for j in e["joints"])


def test_the_zoo_spans_what_the_issue_asks_for(zoo):
    out, entries = zoo
    arms = [e for e in entries if e["kind"] == "arm"]
    legged = [e for e in entries if e["kind"] == "legged"]
    assert all(ARM_JOINTS[0] <= e["n_dof"] <= ARM_JOINTS[1] for e in arms)
    for e in legged:                                     # legs x joints per leg, from the names
        legs = {j["name"].split("_")[0] for j in e["joints"]}
        assert LEGS[0] <= len(legs) <= LEGS[1] and e["n_dof"] % len(legs) == 0
        assert LEG_JOINTS[0] <= e["n_dof"] // len(legs) <= LEG_JOINTS[1]
    joints = [j for e in entries for j in e["joints"]]
    assert {j["type"] for j in joints} == {"revolute", "continuous", "prismatic"}
    assert {e["efforts"]["zero"] > 0 for e in entries} == {True, False} and any(e["efforts"]["absent"] for e in entries)
    assert min(j["damping"] for j in joints) == 0 and max(j["damping"] for j in joints) > 2
    assert min(j["friction"] for j in joints) == 0 and max(j["friction"] for j in joints) > 2
    masses = [e["features"]["m_total"] for e in entries]
    assert max(masses) / min(masses) > 100                  # several orders of magnitude
    # an absent effort is absent from the file, not written as 0
    e = next(e for e in entries if e["efforts"]["absent"])
    j = next(j for j in e["joints"] if j["effort"] is None)
    limit = next(x for x in ET.parse(out / e["file"]).getroot().iter("joint") if x.get("name") == j["name"]).find("limit")
    assert "effort" not in limit.attrib


def test_the_zoo_is_deterministic_by_seed_and_robots_do_not_depend_on_its_size(tmp_path, zoo):
    out, entries = zoo
    again = generate(4, 3, tmp_path / "a")
    assert [(tmp_path / "a" / e["file"]).read_bytes() for e in again] == [(out / e["file"]).read_bytes()
                                                                          for e in entries[:4]]
    other = generate(4, 4, tmp_path / "b")
    assert all((tmp_path / "b" / a["file"]).read_bytes() != (out / b["file"]).read_bytes()
               for a, b in zip(other, entries))
    assert [e["name"] for e in read_zoo(tmp_path / "a")] == [e["name"] for e in again]


def test_box_inertias_are_physical_over_the_drawn_shapes():
    for k in range(40):
        _, links, _ = draw(11, k)
        for link in links:
            if link.inertial == "box":
                assert link.mass > 0 and inertia_is_physical(np.diag(link.inertia()))
            else:                                           # a point mass, or a massless frame
                assert link.inertia() == (0, 0, 0) and (link.mass > 0) == (link.inertial == "point")
    a, b, c = 0.1, 0.2, 0.3
    assert LinkSpec("x", 12.0, (a, b, c), (0, 0, 0)).inertia() == pytest.approx((b * b + c * c, a * a + c * c, a * a + b * b))


def test_velocity_limits_clear_the_fastest_reference(zoo):
    from lfpid.synthesis import fastest_reference_speed
    out, entries = zoo
    for e in entries:
        fastest = fastest_reference_speed(load_robot(str(out / e["file"])))
        for j, peak in zip(e["joints"], fastest):
            assert j["velocity"] is None or j["velocity"] > peak
            assert (j["lower"] is None) == (j["type"] == "continuous") and (j["lower"] is None or j["lower"] < j["upper"])
            assert j["type"] != "prismatic" or (j["lower"] == 0 and 0 < j["upper"] < math.inf)


def test_cli_zoo_writes_the_folder_and_refuses_bad_counts(tmp_path, capsys):
    assert main(["zoo", "--count", "2", "--seed", "1", "--out", str(tmp_path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["robots"] == 2 == report["passed_all_checks"] and (tmp_path / "zoo.json").exists()
    assert main(["zoo", "--count", "0", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip().count("\n") == 0
    with pytest.raises(LfpidError, match=r"no zoo\.json"):
        read_zoo(tmp_path / "missing")


def test_a_robot_that_fails_a_check_stops_the_zoo(tmp_path, monkeypatch):
    import lfpid.synthesis as synthesis
    real = synthesis.check_variant

    def drifting(robot, seed):
        out = real(robot, seed)
        return {**out, "energy_drift": {"passed": False, "value": 0.5}}
    monkeypatch.setattr(synthesis, "check_variant", drifting)
    with pytest.raises(LfpidError, match="fails energy_drift"):
        generate(1, 0, tmp_path)
    assert not (tmp_path / "zoo.json").exists()             # nothing half-written is published


def test_a_zoo_folder_is_a_variant_folder(zoo):
    from lfpid.synthesis import read_variants
    out, entries = zoo
    variants = read_variants(out)
    assert [v["id"] for v in variants] == [e["name"] for e in entries] and {v["base"] for v in variants} == {"zoo"}
    assert all(load_robot(v["urdf"]).n_dof == e["n_dof"] for v, e in zip(variants[:3], entries))


def test_effort_limits_carry_the_inertial_load_of_the_task():
    """The inertial term acts: the same draw with the chain's inertia gives a larger limit."""
    from lfpid import zoo as z
    def limit(inertia):
        rng = np.random.default_rng(4)       # a draw that writes a limit (neither 0 nor absent)
        return z._joint(rng, "j", "revolute", "a", "b", (0, 0, 0), (0, 1, 0), -1.0, 1.0, 10.0, inertia).effort
    assert limit(0.0) is not None and limit(2.0) == pytest.approx(limit(0.0) * (10 + 2.0 * z._peak_acceleration(-1, 1)) / 10,
                                                                   rel=1e-3)


def test_a_zoo_of_chains_and_servo_arms(tmp_path):
    from lfpid.zoo import CHAIN_JOINTS, SERVO_JOINTS, generate
    entries = generate(4, 7, tmp_path, kinds=("chain", "servo"))
    assert [e["kind"] for e in entries] == ["chain", "servo", "chain", "servo"]
    for e in entries:
        lo, hi = CHAIN_JOINTS if e["kind"] == "chain" else SERVO_JOINTS
        assert lo <= e["n_dof"] <= hi and all(c["passed"] for c in e["checks"].values())
    with pytest.raises(LfpidError, match="unknown zoo kind 'humanoid'"):
        generate(1, 7, tmp_path, kinds=("hand", "humanoid"))


def test_a_hand_has_three_to_five_fingers_of_light_phalanges_and_passes_the_checks(tmp_path):
    from lfpid.zoo import FINGER_JOINTS, HAND_FINGERS, PHALANX, PHALANX_MASS
    entries = generate(3, 7, tmp_path, kinds=("hand",))
    for k, e in enumerate(entries):
        assert e["kind"] == "hand" and all(c["passed"] for c in e["checks"].values()), e["name"]
        fingers = [j["name"].split("_")[0] for j in e["joints"]]
        assert HAND_FINGERS[0] <= len(set(fingers)) <= HAND_FINGERS[1]
        assert all(FINGER_JOINTS[0] <= fingers.count(f) <= FINGER_JOINTS[1] for f in set(fingers))
        assert {j["type"] for j in e["joints"]} == {"revolute"}
        assert all(j["effort"] is None or j["effort"] < 1 for j in e["joints"])       # tenths of N m
        _, links, _ = draw(7, k, ("hand",))
        for link in links[1:]:
            if link.inertial != "none":                 # a phalanx (a fingertip frame has no mass)
                assert PHALANX_MASS[0] <= link.mass <= PHALANX_MASS[1] and PHALANX[0] <= link.size[2] <= PHALANX[1]
    # a finger's first joint abducts (about the palm's normal y) on some fingers, flexes (about x) on others
    firsts = {tuple(j["axis"]) for e in entries for j in e["joints"] if j["name"].endswith("_joint1")}
    assert firsts == {(0.0, 1.0, 0.0), (1.0, 0.0, 0.0)}


def _quirks(links, joints) -> dict:
    return {"dummy": [link for link in links if link.inertial == "none"],
            "point": [link for link in links if link.inertial == "point"],
            "mimic": [j for j in joints if j.mimic is not None]}


def test_each_quirk_of_real_urdfs_occurs_is_written_as_such_and_loads(tmp_path):
    """Over a few dozen draws every quirk occurs; what load_robot makes of each: a fixed joint is
    no degree of freedom, a frame without <inertial> is massless (not PyBullet's 1 kg), a mimic joint is an
    ordinary actuated joint (PyBullet ignores <mimic>)."""
    found = {"dummy": 0, "point": 0, "mimic": 0}
    for k in range(40):
        kind, links, joints = draw(5, k, ("arm", "legged", "hand", "servo"))
        quirks = _quirks(links, joints)
        if not any(quirks.values()):
            continue
        path = tmp_path / f"r{k}.urdf"
        path.write_text(urdf_text(f"r{k}", links, joints))
        root = ET.parse(path).getroot()
        robot = load_robot(str(path))
        movable = [j.name for j in joints if j.type != "fixed"]
        assert [j.name for j in robot.joints] == movable, kind
        for link in quirks["dummy"]:
            el = next(x for x in root.iter("link") if x.get("name") == link.name)
            assert el.find("inertial") is None
            fixed = next(x for x in root.iter("joint") if x.find("child").get("link") == link.name)
            assert fixed.get("type") == "fixed" and fixed.find("axis") is None and fixed.find("limit") is None
        for link in quirks["point"]:
            el = next(x for x in root.iter("link") if x.get("name") == link.name).find("inertial")
            assert float(el.find("mass").get("value")) > 0
            assert all(float(el.find("inertia").get(a)) == 0 for a in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"))
        for j in quirks["mimic"]:
            el = next(x for x in root.iter("joint") if x.get("name") == j.name).find("mimic")
            assert el.attrib == {"joint": j.mimic, "multiplier": "1", "offset": "0"}
            assert next(p.type for p in joints if p.child == j.parent) == "revolute"
        mass = sum(link.mass for link in links if link.inertial != "none")          # a frame weighs nothing
        assert robot.features["m_total"] == pytest.approx(mass, rel=1e-5)             # masses written to 6 digits
        for q, v in quirks.items():
            found[q] += len(v)
    assert all(found.values()), found


def test_a_zoo_with_quirks_passes_the_checks_and_counts_them(tmp_path):
    entries = generate(7, 22, tmp_path, kinds=("arm", "legged", "hand", "servo"))      # all three quirks
    assert all(all(c["passed"] for c in e["checks"].values()) for e in entries)
    assert all(sum(e[q] for e in entries) > 0 for q in ("dummy_links", "point_masses", "mimic"))
    for e in entries:
        assert load_robot(str(tmp_path / e["file"])).n_dof == e["n_dof"] == len(e["joints"])
        assert e["name"].endswith(f"{e['kind']}{e['n_dof']}")              # named by its movable joints
        assert all(j["type"] == "fixed" and j["effort"] is None for j in e["fixed_joints"])


def test_quirks_are_deterministic_and_leave_the_body_as_drawn_without_them():
    for k in range(30):
        kinds = ("arm", "legged", "hand", "chain")
        _, links, joints = draw(9, k, kinds)
        assert urdf_text("r", links, joints) == urdf_text("r", *draw(9, k, kinds)[1:])
        _, plain_links, plain_joints = draw(9, k, kinds, quirks=False)
        # the quirks only add a frame, make a link a point mass, or a joint a mimic joint
        assert [(x.name, x.mass, x.size, x.com) for x in links[:len(plain_links)]] == \
            [(x.name, x.mass, x.size, x.com) for x in plain_links]
        assert [replace(j, mimic=None) for j in joints[:len(plain_joints)]] == plain_joints
        assert all(j.type == "fixed" for j in joints[len(plain_joints):])
