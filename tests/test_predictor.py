"""The numpy predictor and its portable file; the model shipped as package data."""
import json

import numpy as np
import pytest

from lfpid import shipped
from lfpid.api import load_model
from lfpid.errors import LfpidError
from lfpid.predictor import Predictor, sha256


@pytest.fixture(scope="module")
def model(robots):
    from lfpid.dataset import Sample, joint_descriptors
    from lfpid.meta import TrainConfig, train
    rng = np.random.default_rng(0)
    samples = [Sample(f"{n}-{i}", n, r.feature_vector() * (1 + 0.05 * i), joint_descriptors(r),
                      rng.uniform(0, 1, (r.n_dof, 330)), 0.1) for n, r in robots.items() for i in range(3)]
    return train(samples, TrainConfig(epochs=3))


def test_the_npz_predicts_exactly_what_the_torch_model_predicts(model, robots, tmp_path):
    model.predictor().save(tmp_path / "m.npz")
    back = load_model(tmp_path / "m.npz")
    assert isinstance(back, Predictor) and not list(tmp_path.glob("*.tmp"))
    for r in robots.values():
        np.testing.assert_array_equal(back.predict(r).pack(), model.predict(r).pack())
    model.save(tmp_path / "m.pt")
    np.testing.assert_array_equal(load_model(tmp_path / "m.pt").predict(robots["kuka"]).pack(),
                                  model.predict(robots["kuka"]).pack())


def test_a_file_that_is_no_predictor_is_refused_in_one_line(tmp_path):
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    np.savez(tmp_path / "foreign.npz", a=np.zeros(3))
    for name, match in (("missing.npz", "does not exist"), ("junk.npz", "not a readable lfpid model"),
                        ("foreign.npz", "not a readable lfpid model")):
        with pytest.raises(LfpidError, match=match):
            Predictor.load(tmp_path / name)


def test_the_shipped_model_loads_matches_its_recorded_sha256_and_says_where_it_came_from(robots):
    record = shipped.provenance()
    assert record.sha256 == sha256(shipped.DATA / shipped.MODEL)
    assert len(record.commit) == 40 and record.source.startswith(shipped.CHAPTER) and record.why
    theta = shipped.load().predict(robots["kuka"])
    assert theta.n == 7 and np.all(np.isfinite(theta.pack()))


def test_a_shipped_model_whose_bytes_changed_is_refused(tmp_path):
    for f in (shipped.MODEL, shipped.RECORD):
        (tmp_path / f).write_bytes((shipped.DATA / f).read_bytes())
    shipped.load(tmp_path)
    raw = bytearray((tmp_path / shipped.MODEL).read_bytes())
    raw[-100] ^= 1
    (tmp_path / shipped.MODEL).write_bytes(bytes(raw))
    with pytest.raises(LfpidError, match=r"has sha256 .* not the recorded"):
        shipped.load(tmp_path)


def test_ship_exports_chapter_11s_choice_with_its_provenance(model, tmp_path):
    from lfpid.artifacts import write_json
    run = tmp_path / "artifacts" / "smoke" / "seed-3"
    model.save(run / shipped.CHAPTER / "meta_x.pt")
    write_json(run / "build.json", {"commit": "a" * 40, "dirty": False})
    with pytest.raises(LfpidError, match="names no model to ship"):
        write_json(run / shipped.CHAPTER / "summary.json", {})
        shipped.ship(tmp_path / "artifacts", "smoke", 3, tmp_path / "data")
    write_json(run / shipped.CHAPTER / "summary.json", {"shipped": {"model": "X", "file": "meta_x.pt", "why": "w"}})
    record = shipped.ship(tmp_path / "artifacts", "smoke", 3, tmp_path / "data")
    assert record == shipped.provenance(tmp_path / "data")
    assert (record.commit, record.profile, record.seed, record.model) == ("a" * 40, "smoke", 3, "X")
    assert json.loads((tmp_path / "data" / shipped.RECORD).read_text())["sha256"] == sha256(tmp_path / "data" / "meta.npz")
    with pytest.raises(LfpidError, match="build chapter 11_beyond"):
        shipped.ship(tmp_path / "artifacts", "default", 0, tmp_path / "data")
