"""Hostile input, crashes and planted files: nothing half-written, nothing written outside --out,
a damaged result recomputed."""
import json
import os
import subprocess
import sys

import pytest

from lfpid.artifacts import write_bytes, write_json
from lfpid.cache import load_fresh, store


def lfpid(*args, cwd=None):
    p = subprocess.run([sys.executable, "-m", "lfpid", *args], capture_output=True, text=True, timeout=300, cwd=cwd)
    return p.returncode, p.stdout, p.stderr


def _kill_when(cmd: list[str], ready, within: float = 300) -> None:
    """Run `cmd` in a session of its own, and kill -9 it (workers and all) once `ready()` holds."""
    import signal
    import time
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + within
    while not ready() and time.time() < deadline:
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()


def test_a_write_replaces_a_planted_symlink_and_never_writes_through_it(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    (tmp_path / "out").mkdir()
    os.symlink(victim, tmp_path / "out" / "result.json")
    write_json(tmp_path / "out" / "result.json", {"a": 1})
    assert victim.read_text() == "precious" and not (tmp_path / "out" / "result.json").is_symlink()
    assert json.loads((tmp_path / "out" / "result.json").read_text()) == {"a": 1}


def test_a_failed_write_leaves_neither_the_file_nor_a_temporary(tmp_path):
    with pytest.raises(TypeError):
        write_bytes(tmp_path / "x.bin", "not bytes")
    assert list(tmp_path.iterdir()) == []


def test_synthesize_and_meta_train_never_write_through_planted_temporaries(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    out = tmp_path / "kuka"
    out.mkdir()
    for name in ("kuka-v000.tmp", "kuka-v000.urdf.tmp", ".kuka-v000.urdf.tmp"):     # every name a writer ever used
        os.symlink(victim, out / name)
    assert lfpid("synthesize", "kuka", "--count", "1", "--seed", "4", "--out", str(out))[0] == 0
    assert victim.read_text() == "precious"
    assert lfpid("label", str(out), "--budget", "smoke")[0] == 0
    os.symlink(victim, tmp_path / "meta.pt.tmp")
    assert lfpid("meta-train", str(out), "--out", str(tmp_path / "meta.pt"), "--epochs", "2")[0] == 0
    assert victim.read_text() == "precious" and (tmp_path / "meta.pt").stat().st_size > 0


def test_a_damaged_output_is_recognised_by_its_sha256_and_recomputed(tmp_path):
    (tmp_path / "params").mkdir()
    (tmp_path / "params" / "a.json").write_text('{"k": 1}')
    store(tmp_path / "rec.json", {"x": 1}, "key", files=[tmp_path / "params" / "a.json"])
    rec = load_fresh(tmp_path / "rec.json", "key")
    assert list(rec["files"]) == ["params/a.json"] and len(rec["files"]["params/a.json"]) == 64
    (tmp_path / "params" / "a.json").write_text('{"k": ')                   # truncated
    assert load_fresh(tmp_path / "rec.json", "key") is None
    (tmp_path / "params" / "a.json").unlink()
    assert load_fresh(tmp_path / "rec.json", "key") is None


def test_a_truncated_label_is_relabelled_on_resume(tmp_path):
    out = tmp_path / "kuka"
    assert lfpid("synthesize", "kuka", "--count", "1", "--seed", "4", "--out", str(out))[0] == 0
    assert lfpid("label", str(out), "--budget", "smoke")[0] == 0
    params = out / "params" / "kuka-v000.json"
    whole = params.read_text()
    params.write_text(whole[: len(whole) // 2])
    assert lfpid("label", str(out), "--budget", "smoke")[0] == 0
    assert params.read_text() == whole                                      # recomputed, and the same


def _refused(code, out, err, match, tmp_path=None, before=None):
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err and match in lines[0], (code, err)
    if tmp_path is not None:
        assert sorted(p.name for p in tmp_path.iterdir()) == before, "something was left on disk"


@pytest.fixture
def kuka_params(tmp_path_factory, robots):
    from lfpid.controller import Theta
    from lfpid.paramfile import save_params
    path = tmp_path_factory.mktemp("p") / "k.json"
    save_params(path, robots["kuka"], Theta.default(7))
    return path


@pytest.mark.parametrize("args, match", [
    (["zoo", "--count", "2", "--seed", "-1", "--out", "{tmp}/z"], "--seed must be at least 0"),
    (["zoo", "--count", "0", "--out", "{tmp}/z"], "--count must be at least 1"),
    (["synthesize", "kuka", "--count", "1", "--seed", "-1", "--out", "{tmp}/s"], "--seed must be at least 0"),
    (["synthesize", "kuka", "--count", "1", "--out", "/dev/null/s"], "/dev/null is not a folder"),
    (["synthesize", "kuka", "--count", "1", "--out", "{tmp}/file"], "exists and is not a folder"),
    (["bench", "--steps", "0"], "--steps must be at least 1"),
    (["bench", "--rounds", "0"], "--rounds must be at least 1"),
    (["label", "{tmp}/file"], "is not a folder"),
    (["label", "{tmp}", "--scheduler", "not a url"], "is no scheduler address"),
    (["meta-train", "{tmp}", "--out", "{tmp}"], "is a folder, not a file"),
    (["evaluate", "kuka", "--params", "{tmp}"], "is not a file"),
    (["evaluate", "kuka", "--steps", "0"], "--steps must be at least 1"),
    (["tune", "kuka", "--out", "/dev/null/p.json"], "/dev/null is not a folder"),
    (["export", "{tmp}/missing.json"], "does not exist"),
    # unwritable places that refuse even root: /proc takes no new file, whatever the permissions say
    (["zoo", "--count", "1", "--out", "/proc/z"], "--out /proc/z: /proc is not writable"),
    (["zoo", "--count", "1", "--out", "/dev/null/z"], "/dev/null is not a folder"),
    (["zoo", "--count", "1", "--out", "{tmp}/file"], "exists and is not a folder"),
    (["synthesize", "kuka", "--count", "1", "--out", "/proc/s"], "/proc is not writable"),
    (["label", "/proc/self"], "label folder /proc/self is not writable"),
    (["meta-train", "{tmp}", "--out", "/proc/m.pt"], "/proc is not writable"),
    (["meta-train", "{tmp}", "--out", "{tmp}/file/m.pt"], "is not a folder"),
    (["tune", "kuka", "--out", "/proc/p.json"], "/proc is not writable"),
    (["tune", "kuka", "--out", "{tmp}"], "is a folder, not a file"),
    (["evaluate", "kuka", "--steps", "24", "--plot", "/proc/r.png"], "/proc is not writable"),
    (["export", "{tmp}/file", "--out", "/proc/g.yaml"], "/proc is not writable"),
    # an output that would destroy the command's own input, or that names a folder by its slash
    (["tune", "{tmp}/file", "--out", "{tmp}/file"], "is the command's own input"),
    (["export", "{tmp}/file", "--out", "{tmp}/file"], "is the command's own input"),
    (["tune", "kuka", "--out", "{tmp}/file/"], "is a folder, not a file"),
    (["tune", "kuka", "--out", "{tmp}/p.json", "--budget", "inf"], "--budget must be a positive number of seconds, not inf"),
])
def test_bad_flags_and_paths_are_refused_before_any_work_in_one_line(tmp_path, args, match):
    (tmp_path / "file").write_text("x")
    before = sorted(p.name for p in tmp_path.iterdir())
    _refused(*lfpid(*[a.replace("{tmp}", str(tmp_path)) for a in args]), match, tmp_path, before)


@pytest.mark.parametrize("edit, match", [
    (lambda d: d.update(n_dof=7.5), "n_dof 7.5 is not a positive whole number"),
    (lambda d: d.update(n_dof=True), "n_dof True is not a positive whole number"),
    (lambda d: d["s"][0].__setitem__(0, True), "'s' holds True, not a number"),
    (lambda d: d["s"][0].__setitem__(0, 0.0), "scales must be positive"),
    (lambda d: d["s"][0].__setitem__(0, -1.0), "scales must be positive"),
    (lambda d: d["k_raw"][0].__setitem__(0, 1e300), "a raw gain beyond +-1000"),
    (lambda d: d["k_raw"][0].__setitem__(0, "big"), "'k_raw' holds 'big', not a number"),
])
def test_a_params_file_outside_its_schema_is_refused_naming_the_field(tmp_path, kuka_params, edit, match):
    doc = json.loads(kuka_params.read_text())
    edit(doc)
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    _refused(*lfpid("evaluate", "kuka", "--params", str(tmp_path / "bad.json"), "--steps", "24"), match)


def test_a_deeply_nested_params_file_is_refused_in_one_line(tmp_path):
    (tmp_path / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    _refused(*lfpid("evaluate", "kuka", "--params", str(tmp_path / "deep.json"), "--steps", "24"), "nests too deep")


def test_ids_from_input_files_never_become_paths_outside_the_folder(tmp_path):
    out = tmp_path / "kuka"
    assert lfpid("synthesize", "kuka", "--count", "1", "--seed", "4", "--out", str(out))[0] == 0
    entries = json.loads((out / "variants.json").read_text())
    for bad in ("../../../x", "/tmp/abs", "a/b"):
        entries[1]["id"] = bad
        (out / "variants.json").write_text(json.dumps(entries))
        _refused(*lfpid("label", str(out), "--budget", "smoke"), "is not a plain name")
    entries[1]["id"], entries[1]["urdf"] = "kuka-v000", "../../kuka-v000.urdf"
    (out / "variants.json").write_text(json.dumps(entries))
    _refused(*lfpid("label", str(out), "--budget", "smoke"), "lies outside the folder")
    assert not (tmp_path / "x.json").exists() and not list(tmp_path.parent.glob("x*"))


def test_a_truncated_labels_index_is_refused_with_its_repair(tmp_path):
    out = tmp_path / "kuka"
    assert lfpid("synthesize", "kuka", "--count", "1", "--seed", "4", "--out", str(out))[0] == 0
    assert lfpid("label", str(out), "--budget", "smoke")[0] == 0
    index = (out / "labels.json").read_text()
    (out / "labels.json").write_text(index[: len(index) // 2])
    _refused(*lfpid("meta-train", str(out), "--out", str(tmp_path / "m.pt")), "run lfpid label again to repair it")
    assert lfpid("label", str(out), "--budget", "smoke")[0] == 0
    assert (out / "labels.json").read_text() == index


def test_a_planted_policy_is_never_unpickled(tmp_path, monkeypatch):
    from stable_baselines3 import PPO

    from lfpid.errors import LfpidError
    from lfpid.policy import load_policy
    monkeypatch.setattr(PPO, "load", classmethod(lambda cls, *a, **k: pytest.fail("unpickled a planted zip")))
    (tmp_path / "best_model.zip").write_bytes(b"PK planted")
    for record in (None, {"key": "k"}, {"key": "k", "files": {"best_model.zip": "0" * 64}}):
        if record is not None:
            write_json(tmp_path / "result.json", record)
        with pytest.raises(LfpidError, match="not unpickling it"):
            load_policy.__wrapped__(tmp_path / "best_model.zip")


def test_labelling_killed_mid_way_resumes_to_the_uninterrupted_result(tmp_path):
    for name in ("once", "killed"):
        assert lfpid("synthesize", "kuka", "--count", "4", "--seed", "4", "--out", str(tmp_path / name))[0] == 0
    assert lfpid("label", str(tmp_path / "once"), "--budget", "smoke")[0] == 0
    _kill_when([sys.executable, "-m", "lfpid", "label", str(tmp_path / "killed"), "--budget", "smoke"],
               lambda: list((tmp_path / "killed" / "labels").glob("*.json")))
    done = len(list((tmp_path / "killed" / "labels").glob("*.json")))
    assert 1 <= done < 5, done                                              # it died mid-way
    assert lfpid("label", str(tmp_path / "killed"), "--budget", "smoke")[0] == 0
    for f in sorted((tmp_path / "once" / "params").glob("*.json")):
        assert (tmp_path / "killed" / "params" / f.name).read_bytes() == f.read_bytes(), f.name
    assert not [p for p in (tmp_path / "killed").rglob("*.tmp")]


def test_a_resume_removes_what_a_killed_writer_left(tmp_path):
    from lfpid.artifacts import remove_stale_temporaries
    (tmp_path / ".labels.json.abc123.tmp").write_text("half")
    (tmp_path / "labels.json").write_text("{}")
    assert remove_stale_temporaries(tmp_path) == 1 and [p.name for p in tmp_path.iterdir()] == ["labels.json"]


SWEEP = """
import sys
from lfpid.controller import Theta, manual_fuzzy_theta
from lfpid.robustness import ControllerSpec, sweep
cells = [{"robot": "kuka", "scenario": s, "seed": k, "pipeline": 0}
         for s in ("none", "random_force") for k in range(3)]
ctl = {"kuka": [ControllerSpec("PID", Theta.default(7).pack()), ControllerSpec("fuzzy", manual_fuzzy_theta(7).pack())]}
sweep(cells, ctl, sys.argv[1], 2, 240, workers=1, progress=False)
"""


def test_a_sweep_killed_mid_way_resumes_to_the_uninterrupted_result(tmp_path):
    script = tmp_path / "sweep.py"
    script.write_text(SWEEP)
    assert subprocess.run([sys.executable, str(script), str(tmp_path / "once")], timeout=300).returncode == 0
    _kill_when([sys.executable, str(script), str(tmp_path / "killed")],
               lambda: list((tmp_path / "killed" / "cells").glob("*.json")))
    assert 1 <= len(list((tmp_path / "killed" / "cells").glob("*.json"))) < 6            # it died mid-way
    assert subprocess.run([sys.executable, str(script), str(tmp_path / "killed")], timeout=300).returncode == 0
    for f in sorted((tmp_path / "once" / "cells").glob("*.json")):
        a, b = (json.loads(p.read_text()) for p in (f, tmp_path / "killed" / "cells" / f.name))
        assert a["episodes"] == b["episodes"] and a["key"] == b["key"], f.name


PPO_RUN = """
import sys
from lfpid.controller import manual_fuzzy_theta
from lfpid.ppo import PPOConfig, train_ppo
from lfpid.robots import load_robot
config = PPOConfig(total_steps=6 * 8 * 16, n_steps=16, batch_size=32, n_epochs=1, net_arch=(16,), episode_steps=40,
                   validation_episodes=1, seed=42)
train_ppo(load_robot("kuka"), manual_fuzzy_theta(7), "scales", config, out=sys.argv[1], progress=False)
"""


def test_ppo_killed_mid_way_or_with_a_truncated_policy_reruns_to_the_uninterrupted_result(tmp_path):
    script = tmp_path / "ppo.py"
    script.write_text(PPO_RUN)
    assert subprocess.run([sys.executable, str(script), str(tmp_path / "once")], timeout=600).returncode == 0
    _kill_when([sys.executable, str(script), str(tmp_path / "killed")],
               lambda: (tmp_path / "killed" / "best_model.zip").exists())
    assert not (tmp_path / "killed" / "result.json").exists()                            # it died before finishing
    assert subprocess.run([sys.executable, str(script), str(tmp_path / "killed")], timeout=600).returncode == 0
    a, b = (json.loads((tmp_path / d / "result.json").read_text()) for d in ("once", "killed"))
    assert a["validation"] == b["validation"] and a["best"] == b["best"] and a["key"] == b["key"]
    from stable_baselines3 import PPO  # the zips differ in their metadata, not their weights
    wa, wb = (PPO.load(tmp_path / d / "best_model.zip", device="cpu").policy.state_dict() for d in ("once", "killed"))
    assert all((wa[k] == wb[k]).all() for k in wa)
    zipped = tmp_path / "once" / "best_model.zip"                       # a truncated policy: trained again
    zipped.write_bytes(zipped.read_bytes()[:100])
    assert subprocess.run([sys.executable, str(script), str(tmp_path / "once")], timeout=600).returncode == 0
    assert json.loads((tmp_path / "once" / "result.json").read_text())["validation"] == b["validation"]
    assert PPO.load(zipped, device="cpu").policy.state_dict().keys() == wb.keys()


def test_a_scheduler_where_nothing_listens_is_one_line_within_the_timeout(tmp_path):
    import time
    out = tmp_path / "kuka"
    assert lfpid("synthesize", "kuka", "--count", "1", "--seed", "4", "--out", str(out))[0] == 0
    t0 = time.time()
    _refused(*lfpid("label", str(out), "--scheduler", "tcp://127.0.0.1:9"), "no Dask scheduler answers at tcp://127.0.0.1:9")
    assert time.time() - t0 < 60


def test_a_truncated_transfer_row_search_curve_or_leak_record_is_recomputed_on_resume(tmp_path):
    from conftest import one_joint_urdf

    from lfpid import leaks, transfer, worth
    from lfpid.profile import Budget
    from lfpid.controller import Theta
    urdf = tmp_path / "one.urdf"
    urdf.write_text(one_joint_urdf(com=0.1, axis="0 1 0"))
    budget = Budget(population=5, generations=1, polish_evals=2, steps=120)
    predict = {"A": lambda robot: Theta.default(robot.n_dof)}
    rows = transfer.study([str(urdf)], predict, tmp_path / "t", budget, 0, 1, 120, progress=False)
    curves = worth.study([str(urdf)], predict["A"], tmp_path / "w", 24, (24,), 0, 1, 120, progress=False)
    leaked = leaks.study([(str(urdf), "arm")], predict, tmp_path / "l", 1, 2, 120, progress=False)
    for path in (tmp_path / "t" / "rows" / "one.json", tmp_path / "w" / "curves" / "one.json",
                 tmp_path / "l" / "leaks" / "one.json"):
        text = path.read_text()
        path.write_text(text[: len(text) // 2])
    redone = transfer.study([str(urdf)], predict, tmp_path / "t", budget, 0, 1, 120, progress=False)[0].controllers
    assert {k: v.mae_deg for k, v in redone.items()} == {k: v.mae_deg for k, v in rows[0].controllers.items()}
    again = worth.study([str(urdf)], predict["A"], tmp_path / "w", 24, (24,), 0, 1, 120, progress=False)
    assert again[0][worth.SCRATCH]["scores"] == curves[0][worth.SCRATCH]["scores"]
    redone = leaks.study([(str(urdf), "arm")], predict, tmp_path / "l", 1, 2, 120, progress=False)
    untimed = [r._replace(check_seconds=0) for r in redone]                 # measured again: its time differs
    assert untimed == [r._replace(check_seconds=0) for r in leaked] and redone != leaked


@pytest.mark.parametrize("command", [["info"], ["evaluate", "--steps", "24"], ["tune", "--out", "{tmp}/p.json"],
                                     ["synthesize", "--count", "1", "--out", "{tmp}/v"]])
@pytest.mark.parametrize("urdf, match", [
    (lambda u: u.replace('<mass value="2.0"/>', '<mass value="-2.0"/>'), "has a negative mass"),
    (lambda u: u.replace('<mass value="2.0"/>', '<mass value="nan"/>'), "mass: value is nan"),
    (lambda u: u, "has its lower limit 1 above its upper limit -1"),
])
def test_every_command_that_reads_a_urdf_refuses_bad_physics_before_any_work(tmp_path, command, urdf, match):
    from conftest import one_joint_urdf
    path = tmp_path / "bad.urdf"
    path.write_text(urdf(one_joint_urdf(lower="1", upper="-1") if "limit" in match else one_joint_urdf()))
    before = sorted(p.name for p in tmp_path.iterdir())
    args = [command[0], str(path), *[a.replace("{tmp}", str(tmp_path)) for a in command[1:]]]
    _refused(*lfpid(*args), match, tmp_path, before)
