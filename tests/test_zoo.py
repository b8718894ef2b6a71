"""lfpid.zoo: procedurally generated robots, deterministic by seed, valid by construction."""
import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from lfpid.cli import main
from lfpid.errors import LfpidError
from lfpid.robots import load_robot
from lfpid.synthesis import CHECKS, inertia_is_physical
from lfpid.zoo import ARM_JOINTS, LEG_JOINTS, LEGS, LinkSpec, draw, generate, read_zoo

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
            assert link.mass > 0 and inertia_is_physical(np.diag(link.inertia()))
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
    with pytest.raises(LfpidError, match="unknown zoo kind 'hand'"):
        generate(1, 7, tmp_path, kinds=("hand",))
