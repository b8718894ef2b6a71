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
