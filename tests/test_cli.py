import json
import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import one_joint_urdf

from lfpid.controller import Theta
from lfpid.paramfile import load_params, save_params


def lfpid(*args):
    p = subprocess.run([sys.executable, "-m", "lfpid.cli", *args], capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


def assert_clean_error(code, out, err, match):
    assert code == 2, (code, out, err)
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err and match in lines[0], err


def test_info_json():
    code, out, _ = lfpid("info", "franka", "--json")
    d = json.loads(out)
    assert code == 0 and d["param_dim"] == 2970 and d["n_dof"] == 9 and len(d["features"]) == 10
    assert {"name", "type", "lower", "upper", "effort"} <= set(d["joints"][0])
    assert d["joints"][7]["type"] == "prismatic"


def test_evaluate_json_with_params_file(tmp_path, robots):
    r = robots["kuka"]
    path = tmp_path / "kuka.json"
    save_params(path, r, Theta.default(r.n_dof), source="test")
    code, out, err = lfpid("evaluate", "kuka", "--params", str(path), "--steps", "240", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["controller"] == "lfpid" and d["stable"] is True and len(d["per_joint"]) == 7
    assert all(isinstance(d[k], float) for k in ("mae_deg", "rmse_deg", "max_deg", "std_deg"))
    # zero consequents: the plain PID with the same base gains (the params file stores them through
    # softplus^-1, so the gains agree to rounding; the exact reduction is tested in test_controller)
    code, out_pid, _ = lfpid("evaluate", "kuka", "--controller", "pid", "--steps", "240", "--json")
    assert json.loads(out_pid)["mae_deg"] == pytest.approx(d["mae_deg"], rel=1e-9)
    assert d["unstable_because"] is None


def test_evaluate_says_why_a_run_was_unstable(tmp_path, robots):
    r = robots["kuka"]
    path = tmp_path / "stiff.json"
    save_params(path, r, Theta.default(r.n_dof, gains=(1.0, 0.05, 300.0)), source="test")    # Kd dt / J >> 2
    code, out, err = lfpid("evaluate", "kuka", "--params", str(path), "--steps", "240", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["stable"] is False and d["mae_deg"] is None
    assert re.fullmatch(r"joint \d \(lbr_iiwa_joint_\d\): \|(speed|error)\| [\d.]+ over [\d.]+ at step \d+ \([\d.]+ s\)",
                        d["unstable_because"]), d["unstable_because"]


def test_params_file_round_trip(tmp_path, robots):
    r = robots["franka"]
    th = Theta.unpack(np.random.default_rng(0).normal(size=r.param_dim), r.n_dof)
    th.s = np.abs(th.s) + 0.01                                  # scales are positive
    save_params(tmp_path / "p.json", r, th)
    np.testing.assert_array_equal(load_params(tmp_path / "p.json", r).pack(), th.pack())


@pytest.fixture
def franka_params(tmp_path, robots):
    path = tmp_path / "franka.json"
    save_params(path, robots["franka"], Theta.default(9))
    return path


def test_params_for_another_dof_count_refused(franka_params):
    assert_clean_error(*lfpid("evaluate", "kuka", "--params", str(franka_params)), "9-DOF")


def test_nan_in_params_refused(tmp_path, franka_params):
    doc = json.loads(franka_params.read_text())
    doc["k_raw"][0][0] = float("nan")
    bad = tmp_path / "nan.json"
    bad.write_text(json.dumps(doc))          # json writes the NaN token
    assert_clean_error(*lfpid("evaluate", "franka", "--params", str(bad)), "NaN")


@pytest.mark.parametrize("content,match", [
    (None, "unknown robot"),
    ("not a urdf at all", "not a URDF"),
    ('<robot name="x"><link name="a"/></robot>', "no movable"),
])
def test_bad_robot_inputs(tmp_path, content, match):
    target = "no-such-robot"
    if content is not None:
        target = str(tmp_path / "bad.urdf")
        (tmp_path / "bad.urdf").write_text(content)
    for verb in ("info", "evaluate"):
        assert_clean_error(*lfpid(verb, target), match)


def test_bad_params_file_and_usage(tmp_path):
    junk = tmp_path / "junk.json"
    junk.write_text("{not json")
    assert_clean_error(*lfpid("evaluate", "kuka", "--params", str(junk)), "not valid JSON")
    assert_clean_error(*lfpid("evaluate", "kuka", "--params", str(tmp_path / "missing.json")), "does not exist")
    assert_clean_error(*lfpid("evaluate", "kuka", "--controller", "lfpid"), "needs --params")
    assert_clean_error(*lfpid("evaluate", "kuka", "--controller", "bogus"), "invalid choice")


def test_synthesize_then_label_then_evaluate(tmp_path):
    out = tmp_path / "kuka"
    code, stdout, err = lfpid("synthesize", "kuka", "--count", "1", "--seed", "2", "--out", str(out), "--json")
    assert code == 0, err
    assert json.loads(stdout)["variants"] == 2
    entries = json.loads((out / "variants.json").read_text())
    assert {"id", "urdf", "factors", "checks"} <= set(entries[1])
    assert set(entries[1]["factors"]) == {"mass", "length", "inertia", "friction", "damping"}
    assert set(entries[1]["checks"]["energy_drift"]) == {"passed", "value"}
    code, stdout, err = lfpid("label", str(out), "--budget", "smoke", "--workers", "1", "--json")
    assert code == 0, err
    labels = json.loads((out / "labels.json").read_text())
    assert set(labels["kuka-v000"]) >= {"params", "rmse", "rmse_unit", "evals", "seconds"}
    assert labels["kuka-v000"]["rmse_unit"] == "deg"
    code, stdout, err = lfpid("evaluate", str(out / "kuka-v000.urdf"), "--params",
                              str(out / labels["kuka-v000"]["params"]), "--steps", "240", "--json")
    assert code == 0 and json.loads(stdout)["stable"], err


def test_label_refuses_a_folder_without_variants(tmp_path):
    assert_clean_error(*lfpid("label", str(tmp_path)), "no variants.json")
    assert_clean_error(*lfpid("synthesize", "no-such-robot", "--count", "1", "--out", str(tmp_path)), "unknown robot")


def test_meta_train_and_tune_any_robot(tmp_path):
    out = tmp_path / "kuka"
    assert lfpid("synthesize", "kuka", "--count", "2", "--seed", "4", "--out", str(out))[0] == 0
    assert lfpid("label", str(out), "--budget", "smoke")[0] == 0
    model = tmp_path / "meta.pt"
    code, stdout, err = lfpid("meta-train", str(out), "--out", str(model), "--epochs", "5", "--json")
    assert code == 0, err
    assert json.loads(stdout)["samples"] == 3
    params = tmp_path / "laikago.json"
    code, stdout, err = lfpid("tune", "laikago", "--model", str(model), "--out", str(params), "--json")
    assert code == 0, err                                     # 12 DOF, never seen in training
    assert json.loads(stdout)["param_dim"] == 3960
    code, stdout, err = lfpid("evaluate", "laikago", "--params", str(params), "--steps", "120", "--json")
    assert code == 0, err
    adapted = tmp_path / "kuka-adapted.json"
    code, stdout, err = lfpid("tune", "kuka", "--model", str(model), "--out", str(adapted), "--adapt-steps", "64",
                              "--n-steps", "8", "--json")
    assert code == 0, err
    rec = json.loads(stdout)
    assert rec["ppo_steps"] == 64 and (tmp_path / "kuka-adapted.ppo" / "best_model.zip").is_file()
    code, stdout, err = lfpid("evaluate", "kuka", "--params", str(adapted), "--steps", "120", "--json")
    assert code == 0 and json.loads(stdout)["stable"], err
    # a 2 kg arm 0.3 m out on a joint limited to 0.05 N m: no controller holds it, so tune refuses, naming the limit
    weak = tmp_path / "weak.urdf"
    weak.write_text(one_joint_urdf(com=0.3, axis="0 1 0", effort="0.05"))
    refused = tmp_path / "weak.json"
    assert_clean_error(*lfpid("tune", str(weak), "--model", str(model), "--out", str(refused), "--task", "paper"),
                       "weak cannot do the paper's task: on the check's corner reference 4, joint 1 (spin) needs")
    assert_clean_error(*lfpid("tune", str(weak), "--model", str(model), "--out", str(refused)),    # feasible, the default
                       "effort limit of 0.05 N m")
    assert not refused.exists()
    # a search of a fixed number of evaluations: the same params for the same seed, never worse than the default PID
    runs = []
    for k in range(2):
        path = tmp_path / f"searched{k}.json"
        code, stdout, err = lfpid("tune", "kuka", "--model", str(model), "--out", str(path), "--evaluations", "24",
                                  "--seed", "3", "--json")
        assert code == 0, err
        runs.append((json.loads(stdout), json.loads(path.read_text())))
    (rec, doc), (_, again) = runs
    assert doc["k_raw"] == again["k_raw"] and doc["s"] == again["s"] and doc["c"] == again["c"]
    search = rec["search"]
    assert set(search["candidates"]) >= {"zero-shot", "default PID", "Z-N"} and doc["search"] == search
    assert search["score"] <= search["candidates"]["default PID"] and search["evaluations"] >= 24


def test_tune_refuses_bad_model_files(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_text("garbage")
    assert_clean_error(*lfpid("tune", "kuka", "--model", str(bad), "--out", str(tmp_path / "p.json")), "not a readable")
    assert_clean_error(*lfpid("tune", "kuka", "--model", str(tmp_path / "none.pt"), "--out", str(tmp_path / "p.json")),
                       "does not exist")
    assert_clean_error(*lfpid("meta-train", str(tmp_path), "--out", str(tmp_path / "m.pt")), "no labels.json")
    assert_clean_error(*lfpid("bench", "--meta", "a", "b", "--variants", "c"), "one folder per --meta dataset")
    assert_clean_error(*lfpid("tune", "kuka", "--model", str(bad), "--out", str(tmp_path / "p.json"),
                              "--adapt-steps", "-5"), "--adapt-steps must be at least 0")


def test_evaluate_released_setting_json():
    code, out, err = lfpid("evaluate", "franka", "--setting", "released", "--gains", "0.1", "1.0", "--steps", "60", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["setting"] == "released" and d["steps"] == 60 and d["stable"] is True
    assert (d["kp"], d["kd"]) == (0.1, 1.0) and d["setting_fields"]["force"] == 100.0
    pj = d["per_joint"]
    assert [p["unit"] for p in pj] == ["deg"] * 7 + ["m*180/pi"] * 2
    assert [p["book_unit"] for p in pj] == ["deg"] * 7 + ["mm"] * 2
    assert {"joint", "type", "unit", "mae", "book_unit", "book_mae"} <= set(pj[0])
    # the released MAE averages all nine joints, the book's the seven revolute ones; fingers: 1 mm = 0.0573 "deg"
    assert d["mae_deg"] == pytest.approx(np.mean([p["mae"] for p in pj]), rel=1e-12)
    assert d["book_mae_deg"] == pytest.approx(np.mean([p["book_mae"] for p in pj[:7]]), rel=1e-12)
    assert pj[7]["mae"] == pytest.approx(pj[7]["book_mae"] * 180 / np.pi / 1000, rel=1e-9)
    assert d["overall_deg"] > d["mae_deg"] > 0 and d["book"]["mae_mm"] == d["book_mae_mm"]


def test_evaluate_setting_usage_errors():
    assert_clean_error(*lfpid("evaluate", "franka", "--setting", "released"), "needs --gains")
    assert_clean_error(*lfpid("evaluate", "franka", "--gains", "0.1", "1"), "--gains applies to --setting released")
    assert_clean_error(*lfpid("evaluate", "franka", "--setting", "released", "--gains", "0.1", "1", "--controller", "pid"),
                       "--controller applies to the book setting")
    assert_clean_error(*lfpid("evaluate", "franka", "--setting", "released", "--gains", "nan", "1"), "finite")
    assert_clean_error(*lfpid("evaluate", "franka", "--setting", "released", "--gains", "0.1", "1", "--steps", "0"),
                       "at least 1")
    assert_clean_error(*lfpid("evaluate", "franka", "--setting", "paper"), "invalid choice")


def test_evaluate_gives_a_verdict_that_names_the_limit(tmp_path):
    code, out, err = lfpid("evaluate", "kuka", "--steps", "480", "--json")
    d = json.loads(out)
    assert code == 0 and d["verdict"] == "not accepted" and d["task_scale"] == 1.0, err
    # the run tracks, but the coupled loop with a sample of delay does not hold (`lfpid.acceptance`):
    # "tracks" is kept for a controller the test accepts
    assert d["not_tracking_because"] is None and not d["acceptance"]["accepted"]
    assert d["acceptance"]["failures"][0].startswith("unstable with 1 sample of delay at the nominal pose: spectral")
    assert d["not_accepted_because"] == d["acceptance"]["failures"][0]
    assert [j["joint"] for j in d["acceptance"]["joints"]] == [pj["joint"] for pj in d["per_joint"]]
    one = tmp_path / "one.urdf"
    one.write_text(one_joint_urdf())
    d = json.loads(lfpid("evaluate", str(one), "--steps", "480", "--delay", "0", "--json")[1])
    assert d["verdict"] == "tracks" and d["acceptance"]["accepted"] and d["acceptance"]["failures"] == []
    d = json.loads(lfpid("evaluate", str(one), "--steps", "480", "--json")[1])
    assert d["verdict"] == "not accepted" and not d["acceptance"]["accepted"]
    assert d["acceptance"]["failures"][0].startswith("lightly damped at the nominal pose")
    code, _, err = lfpid("evaluate", str(one), "--steps", "48", "--phase-margin", "nan")
    assert code == 2 and err.strip() == "lfpid: error: --phase-margin must be a number of at least 0, not nan"
    weak = tmp_path / "weak.urdf"
    weak.write_text(one_joint_urdf(com=0.3, axis="0 1 0", effort="0.05"))
    d = json.loads(lfpid("evaluate", str(weak), "--steps", "480", "--json")[1])
    assert d["verdict"] == "infeasible"
    assert re.fullmatch(r"joint 1 \(spin\) needs [\d.]+ N m against its effort limit of 0.05 N m", d["infeasible_because"])


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory):
    """A meta-network trained for a few epochs on two labelled Kuka variants (smoke budget)."""
    tmp = tmp_path_factory.mktemp("model")
    assert lfpid("synthesize", "kuka", "--count", "1", "--seed", "4", "--out", str(tmp / "kuka"))[0] == 0
    assert lfpid("label", str(tmp / "kuka"), "--budget", "smoke")[0] == 0
    model = tmp / "meta.pt"
    assert lfpid("meta-train", str(tmp / "kuka"), "--out", str(model), "--epochs", "5")[0] == 0
    return model


def test_tune_refuses_in_one_line_or_hands_out_a_controller_that_tracks(tmp_path):
    """The contract of `lfpid tune` with the shipped model on a robot of every class (an arm, a
    legged body, a long chain, a hobby-servo arm, a hand, a platform): exit 2 with one line and no
    file, or params that track on fresh references `lfpid evaluate --seed` draws and the check never
    ran: verdict "tracks", or "not accepted" (a run that tracks, with the acceptance test's failure)."""
    from lfpid.zoo import generate
    entries = generate(5, 11, tmp_path / "zoo", kinds=("arm", "legged", "chain", "servo", "hand"))
    handed_out = []
    for spec in [str(tmp_path / "zoo" / e["file"]) for e in entries] + ["kuka"]:
        params = tmp_path / "p.json"
        code, out, err = lfpid("tune", spec, "--out", str(params))
        if code == 2:
            assert_clean_error(code, out, err, "lfpid: error: ")
            assert "no stable controller" in err or "cannot do" in err, err      # a refusal, not a broken model
            assert not params.exists(), spec
            continue
        handed_out.append(spec)
        assert code == 0, err
        for s in (101, 102):
            code, out, err = lfpid("evaluate", spec, "--params", str(params), "--seed", str(s), "--json")
            d = json.loads(out)
            assert code == 0 and d["verdict"] in ("tracks", "not accepted"), (
                spec, s, d["verdict"], d["unstable_because"], d["not_tracking_because"], d["infeasible_because"])
            assert (d["verdict"] == "not accepted") is (not d["acceptance"]["accepted"])
            assert d["not_accepted_because"] == (d["acceptance"]["failures"] or [None])[0]
        assert "lfpid tune --model shipped (" in json.loads(params.read_text())["source"]
        params.unlink()
    assert "kuka" in handed_out, handed_out                 # the contract is not kept by refusing everything


def test_version_and_module_entry_point():
    from lfpid import __version__
    p = subprocess.run([sys.executable, "-m", "lfpid", "--version"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.strip() == f"lfpid {__version__}"
    p = subprocess.run([sys.executable, "-m", "lfpid", "--help"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "tune" in p.stdout


def test_tune_export_and_evaluate_agree_on_the_physical_gains(tmp_path, tiny_model):
    import yaml
    params = tmp_path / "k.json"
    code, out, err = lfpid("tune", "kuka", "--model", str(tiny_model), "--out", str(params))
    assert code == 0, err
    assert "lbr_iiwa_joint_1" in out and "N m/rad" in out                # the table, not only scalars
    code, yml, err = lfpid("export", str(params), "--format", "ros2_control")
    assert code == 0, err
    gains = yaml.safe_load(yml)["lfpid_pid_controller"]["ros__parameters"]["gains"]
    assert "ROS 2 jazzy" in yml and all(row["antiwindup_strategy"] == "conditional_integration" for row in gains.values())
    code, humble, err = lfpid("export", str(params), "--ros-distro", "humble")
    assert code == 0 and "ROS 2 humble" in humble and "u_clamp_max" not in humble, err
    assert_clean_error(*lfpid("export", str(params), "--ros-distro", "foxy"), "invalid choice: 'foxy'")
    code, out, err = lfpid("evaluate", "kuka", "--params", str(params), "--steps", "240", "--json")
    evaluated = json.loads(out)["gains"]["joints"]
    assert [gains[j["joint"]][k] for j in evaluated for k in "pid"] == [j[k] for j in evaluated for k in ("kp", "ki", "kd")]
    assert lfpid("export", str(params), "--format", "csv", "--out", str(tmp_path / "k.csv"))[0] == 0
    assert (tmp_path / "k.csv").read_text().startswith("joint,kp,ki,kd")
    doc = json.loads(params.read_text())
    del doc["gains"]                                                     # as a labelling stage writes it
    (tmp_path / "bare.json").write_text(json.dumps(doc))
    assert_clean_error(*lfpid("export", str(tmp_path / "bare.json")), "give --robot URDF")
    code, again, err = lfpid("export", str(tmp_path / "bare.json"), "--robot", "kuka")
    assert code == 0 and "backoff" not in again and yaml.safe_load(again)["lfpid_pid_controller"], err


def test_the_cli_offers_the_distributions_the_export_knows():
    from lfpid import cliargs
    from lfpid.gains import DEFAULT_ROS_DISTRO, ROS_DISTROS
    assert cliargs.ROS_DISTROS == tuple(ROS_DISTROS)
    assert cliargs.parser().parse_args(["export", "p.json"]).ros_distro == DEFAULT_ROS_DISTRO


def test_every_argument_of_every_command_has_help():
    import argparse

    from lfpid.cliargs import parser
    sub = next(a for a in parser()._actions if isinstance(a, argparse._SubParsersAction))
    bare = [f"{name} {a.dest}" for name, p in sub.choices.items() for a in p._actions
            if not a.help and not isinstance(a, argparse._HelpAction)]
    assert not bare, bare


def test_evaluate_draws_the_run_and_the_steps(tmp_path):
    code, out, err = lfpid("evaluate", "kuka", "--step", "--json", "--plot", str(tmp_path / "s.png"))
    info = json.loads(out)["step_info"]
    assert code == 0 and len(info) == 7 and all(i["stable"] and i["rise_time"] > 0 for i in info), err
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"
    code, out, err = lfpid("evaluate", "kuka", "--steps", "240", "--plot", str(tmp_path / "t.png"))
    assert code == 0 and "plot" in out and (tmp_path / "t.png").stat().st_size > 0, err
    assert_clean_error(*lfpid("evaluate", "kuka", "--steps", "24", "--plot", "/dev/null/t.png"), "is not a folder")


def test_tune_at_the_users_rate_carries_it_to_the_file_the_export_and_evaluate(tmp_path, tiny_model):
    import yaml
    params = tmp_path / "k.json"
    code, out, err = lfpid("tune", "kuka", "--model", str(tiny_model), "--rate", "1000", "--substeps", "2",
                           "--out", str(params), "--json")
    assert code == 0, err
    assert json.loads(out)["rate"] == "1000 Hz, 2 physics steps per period (2000 Hz physics)"
    doc = json.loads(params.read_text())
    assert doc["rate"] == {"hz": 1000.0, "substeps": 2} and doc["constants"]["dt_s"] == 1e-3
    assert doc["gains"]["rate_hz"] == 1000.0
    code, yml, err = lfpid("export", str(params))
    assert code == 0 and yaml.safe_load(yml)["controller_manager"]["ros__parameters"]["update_rate"] == 1000, err
    code, out, err = lfpid("evaluate", "kuka", "--params", str(params), "--steps", "200", "--json")
    assert code == 0 and json.loads(out)["rate"].startswith("1000 Hz, 2 physics steps"), err
    code, out, err = lfpid("evaluate", "kuka", "--params", str(params), "--steps", "200", "--substeps", "1", "--json")
    assert code == 0 and json.loads(out)["rate"] == "1000 Hz", err


@pytest.mark.parametrize("flags, match", [(("--rate", "0"), "control rate must be"),
                                          (("--rate", "nan"), "control rate must be"),
                                          (("--rate", "1e9"), "control rate must be"),
                                          (("--substeps", "0"), "physics sub-steps must be")])
def test_a_rate_no_loop_can_run_at_is_refused_in_one_line(flags, match):
    assert_clean_error(*lfpid("info", "kuka", *flags), match)


def test_tune_accept_hands_out_a_controller_inside_the_acceptance_test_and_records_it(tmp_path):
    urdf, params = tmp_path / "bar.urdf", tmp_path / "bar.json"
    urdf.write_text(one_joint_urdf(com=0.3, axis="0 1 0"))
    code, out, err = lfpid("tune", str(urdf), "--accept", "--out", str(params), "--json")
    assert code == 0, err
    tuned = json.loads(out)
    assert tuned["tuned"] == "zero-shot, commissioned" and tuned["acceptance"]["accepted"]
    assert json.loads(params.read_text())["acceptance"]["accepted"]
    code, out, err = lfpid("evaluate", str(urdf), "--params", str(params), "--json")
    assert code == 0 and json.loads(out)["acceptance"]["accepted"], err
    assert_clean_error(*lfpid("tune", str(urdf), "--accept", "--adapt-steps", "10", "--out", str(params)),
                       "not with --adapt-steps")
    assert_clean_error(*lfpid("tune", str(urdf), "--accept", "--budget", "10", "--out", str(params)),
                       "beyond any budget of wall time")


def test_the_deployed_loops_latency_and_encoders_reach_the_run_and_bad_ones_are_refused():
    def run(*flags):
        code, out, err = lfpid("evaluate", "kuka", "--steps", "480", *flags, "--json")
        assert code == 0, err
        return json.loads(out)
    exact, late, coarse = run(), run("--latency", "1"), run("--encoder-counts", "512")
    assert exact["verdict"] != "diverged" and late["verdict"] == "diverged"     # unstable with a sample of delay
    assert coarse["mae_deg"] != exact["mae_deg"]
    assert_clean_error(*lfpid("evaluate", "kuka", "--latency", "99"), "--latency must be")
    assert_clean_error(*lfpid("evaluate", "kuka", "--encoder-counts", "-1"), "--encoder-counts must be")


def test_a_name_the_file_system_cannot_hold_is_refused_before_any_work(tmp_path):
    code, out, err = lfpid("tune", "kuka", "--out", str(tmp_path / ("a" * 250 + ".json")))
    assert_clean_error(code, out, err, "the file system takes at most 239 here")


def test_an_output_the_machine_will_not_take_is_one_line_not_a_traceback(tmp_path):
    # stdout on a full device, and a file the system refuses to create mid-command
    with open("/dev/full", "w") as full:
        p = subprocess.run([sys.executable, "-m", "lfpid", "info", "kuka"], stdout=full, stderr=subprocess.PIPE,
                           text=True, timeout=120)
    assert p.returncode == 2 and p.stderr.strip() == "lfpid: error: cannot write the output: No space left on device"
    code, out, err = lfpid("zoo", "--count", "1", "--seed", str(10 ** 300), "--out", str(tmp_path / "zoo"))
    assert_clean_error(code, out, err, "File name too long")            # the seed names the files


def test_a_model_that_is_a_fifo_is_refused_not_waited_on(tmp_path):
    import os
    fifo = tmp_path / "model.npz"
    os.mkfifo(fifo)
    assert_clean_error(*lfpid("tune", "kuka", "--model", str(fifo), "--out", str(tmp_path / "k.json")), "is not a file")
