import dataclasses
import json
import math

import numpy as np
import pytest

import lfpid.labelling as labelling
import lfpid.labels as labels
from lfpid.profile import Budget
from lfpid.controller import Theta
from lfpid.errors import UnitError
from lfpid.labelling import default_z, label_dataset, read_labels, theta_from_z, tie_break
from lfpid.paramfile import load_params
from lfpid.synthesis import read_variants, synthesize

TINY = Budget(population=5, generations=1, polish_evals=3, steps=120)


def test_default_z_is_the_default_pid():
    np.testing.assert_allclose(theta_from_z(default_z(), 4).pack(), Theta.default(4).pack(), atol=1e-12)


def test_theta_from_z_has_the_full_dimension():
    z = np.random.default_rng(0).uniform(-1, 1, len(labelling.BOUNDS))
    assert theta_from_z(z, 7).pack().shape == (2310,)


def test_tie_break_is_zero_at_the_default_and_bounded_on_the_box():
    assert tie_break(default_z()) == 0.0
    lo, hi = np.array(labelling.BOUNDS).T
    corner = np.where(np.arange(len(lo)) % 2 == 0, lo, hi)
    assert 0.0 < tie_break(corner) <= 6.0
    # the gains are free: only scales and amplitudes are pulled towards the plain PID
    z = default_z()
    z[:3] += 0.7
    assert tie_break(z) == 0.0


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    folder = tmp_path_factory.mktemp("kuka")
    synthesize("kuka", 1, 3, folder)
    return folder


def test_labels_written_resumed_and_valid(dataset, monkeypatch):
    labels = label_dataset(dataset, TINY, seed=0, workers=1, progress=False)
    assert set(labels) == {"kuka-base", "kuka-v000"}
    records = read_labels(dataset)
    for rec in records.values():
        assert rec.evals == TINY.evals + 1 and rec.stable
        # never worse than the default PID, which is DE's first member
        assert rec.rmse <= rec.history[0] + 1e-12 and rec.rmse_unit == "deg"
        theta = load_params(dataset / rec.params)
        assert theta.pack().shape == (2310,)

    def boom(*a, **k):
        raise AssertionError("a finished variant was labelled again")
    monkeypatch.setattr(labelling, "label_variant", boom)
    assert label_dataset(dataset, TINY, seed=0, workers=1, progress=False) == labels


def test_a_label_is_read_back_as_written_and_another_record_is_refused(dataset, tmp_path):
    label_dataset(dataset, TINY, seed=0, workers=1, progress=False)
    path = dataset / "labels" / "kuka-v000.json"
    label = labels.read_label(path)
    assert isinstance(label, labels.Label) and label.id == "kuka-v000" and label.params == "params/kuka-v000.json"
    stored = json.loads(path.read_text())
    assert {k: v for k, v in stored.items() if k not in ("key", "files")} == dataclasses.asdict(label)
    (tmp_path / "odd.json").write_text(json.dumps({**stored, "extra": 1}))
    with pytest.raises(TypeError, match="extra"):
        labels.read_label(tmp_path / "odd.json")


def test_a_label_is_reused_only_for_the_same_variant_budget_and_seed(dataset):
    label_dataset(dataset, TINY, seed=0, workers=1, progress=False)
    urdf = str(dataset / "kuka-v000.urdf")
    assert labelling._finished(dataset, "kuka-v000", labelling.label_key(urdf, TINY, 0)) is not None
    assert labelling._finished(dataset, "kuka-v000", labelling.label_key(urdf, Budget(5, 1, 3, 60), 0)) is None
    assert labelling._finished(dataset, "kuka-v000", labelling.label_key(urdf, TINY, 1)) is None


AUDIT_KEYS = {"id", "label", "pid", "zn", "zn_rule", "perturbed_min", "perturbed_median", "improving_share"}


@pytest.fixture(scope="module")
def audited(dataset):
    """`audit_label` of KUKA's variant on the labelling budget's own steps, with 3 perturbations."""
    label_dataset(dataset, TINY, seed=0, workers=1, progress=False)           # reuses finished labels
    rec = read_labels(dataset)["kuka-v000"]
    theta = load_params(dataset / rec.params).pack().tolist()
    return rec, theta, labelling.audit_label("kuka-v000", rec.urdf, theta, 0, TINY.steps, 3)


def test_audit_reports_the_label_against_pid_zn_and_perturbations(audited):
    from lfpid.baselines import RULES
    rec, _, audit = audited
    assert set(audit) == AUDIT_KEYS and audit["id"] == "kuka-v000"
    # the same theta on the same reference for the same steps: the label's own error, exactly
    assert audit["label"] == rec.rmse
    # the default PID is DE's first member, the first evaluation of the search; DE maps its members
    # through [0, 1] and back, which can move z by an ulp, so the two runs agree to rounding only
    assert audit["pid"] == pytest.approx(rec.history[0], rel=1e-9)
    assert audit["label"] <= audit["pid"]
    assert audit["zn_rule"] in RULES and audit["zn"] > 0
    assert audit["perturbed_min"] <= audit["perturbed_median"]


def test_audit_improving_share_agrees_with_the_best_perturbation(audited):
    _, _, audit = audited
    share = audit["improving_share"]
    assert 0.0 <= share <= 1.0
    assert share * 3 == pytest.approx(round(share * 3), abs=1e-12)          # a share of 3 perturbations
    assert (share > 0) == (audit["perturbed_min"] < audit["label"])
    # of 3 perturbations the median is the second best: below the label iff at least 2 of 3 improve
    assert (audit["perturbed_median"] < audit["label"]) == (share >= 2 / 3)


def test_audit_is_seeded_and_follows_its_steps(audited):
    rec, theta, audit = audited
    assert labelling.audit_label("kuka-v000", rec.urdf, theta, 0, TINY.steps, 3) == audit
    other = labelling.audit_label("kuka-v000", rec.urdf, theta, 1, TINY.steps, 3)
    assert other["label"] != audit["label"]                                   # another seed, another reference
    none = labelling.audit_label("kuka-v000", rec.urdf, theta, 0, TINY.steps, 0)
    assert none["label"] == audit["label"] and none["pid"] == audit["pid"]
    assert np.isnan(none["perturbed_min"]) and np.isnan(none["improving_share"])


def test_cutting_losers_short_finds_the_same_label_for_fewer_steps(dataset, monkeypatch):
    from lfpid.synthesis import read_variants
    e = read_variants(dataset)[1]
    budget = Budget(population=6, generations=4, polish_evals=4, steps=480)
    cut = labelling.label_variant(e["id"], e["urdf"], budget, 0)
    # the same search scoring every run in full (no mirror, so no target is known)
    whole = labelling.Objective.__init__
    monkeypatch.setattr(labelling.Objective, "__init__",
                        lambda self, *a, popsize=None, **k: whole(self, *a, popsize=None, **k))
    full = labelling.label_variant(e["id"], e["urdf"], budget, 0)
    assert full["stopped"] == 0 < cut["stopped"]
    assert cut["z"] == full["z"] and cut["rmse"] == full["rmse"] and cut["history"] == full["history"]
    assert cut["evals"] == full["evals"] and cut["sim_steps"] < full["sim_steps"]


def test_the_mirror_of_des_population_is_checked_every_generation():
    from types import SimpleNamespace
    obj = labelling.Objective(None, None, 10, None, popsize=3)
    obj.energies = np.array([1.0, 2.0, 3.0])
    obj.track(SimpleNamespace(population_energies=np.array([1.0, 2.0, 3.0])))
    with pytest.raises(labelling.LfpidError, match="in order"):
        obj.track(SimpleNamespace(population_energies=np.array([1.0, 2.5, 3.0])))


def test_des_acceptance_is_mirrored():
    e = np.array([2.0, 5.0, 4.0])
    labelling._accept(e, 1, 6.0)           # worse than its target: kept out
    np.testing.assert_array_equal(e, [2.0, 5.0, 4.0])
    labelling._accept(e, 2, 3.5)           # better: replaces it
    np.testing.assert_array_equal(e, [2.0, 5.0, 3.5])
    labelling._accept(e, 1, 1.0)           # better than the best: replaces and is promoted
    np.testing.assert_array_equal(e, [1.0, 2.0, 3.5])


def test_pipeline_seeds_give_other_labels_and_splits_and_a_seed_gives_the_same_ones(dataset, tmp_path):
    from lfpid.dataset import split
    from lfpid.synthesis import read_variants
    e = read_variants(dataset)[1]
    runs = {s: labelling.label_variant(e["id"], e["urdf"], TINY, s) for s in (0, 1)}
    again = labelling.label_variant(e["id"], e["urdf"], TINY, 0)
    timing = {"seconds", "finished"}
    assert {k: v for k, v in again.items() if k not in timing} == {k: v for k, v in runs[0].items() if k not in timing}
    assert runs[0]["z"] != runs[1]["z"] and runs[0]["history"][1:] != runs[1]["history"][1:]
    # the whole stage: the same seed writes the same variants, labels and parameters
    for out in ("a", "b"):
        synthesize("kuka", 2, 2, tmp_path / out)
        label_dataset(tmp_path / out, TINY, seed=2, workers=1, progress=False)
    files = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*.json"))
    for f in files:
        a, b = (json.loads((tmp_path / d / f).read_text()) for d in ("a", "b"))
        if f.parts[0] == "labels" or f.name == "labels.json":
            a, b = _without_seconds(a), _without_seconds(b)
        assert _paths_relative(a, tmp_path / "a") == _paths_relative(b, tmp_path / "b"), f
    samples = list(range(20))
    assert split(samples, 0.2, 0) != split(samples, 0.2, 1)
    assert split(samples, 0.2, 0) == split(samples, 0.2, 0)


def _without_seconds(doc):
    if isinstance(doc, dict):
        return {k: _without_seconds(v) for k, v in doc.items() if k not in ("seconds", "finished")}
    return doc


def _paths_relative(doc, folder):
    return json.loads(json.dumps(doc).replace(str(folder), "<out>"))


def test_a_label_on_a_robot_without_a_revolute_joint_says_its_error_is_in_mm(tmp_path):
    from conftest import one_joint_urdf

    from lfpid.profile import Budget
    from lfpid.labelling import label_variant
    path = tmp_path / "slider.urdf"
    path.write_text(one_joint_urdf(kind="prismatic", lower="-0.2", upper="0.2"))
    rec = label_variant("slider", str(path), Budget(population=6, generations=1, polish_evals=0, steps=120), 0)
    assert rec["rmse_unit"] == "mm" and math.isfinite(rec["rmse"])


def test_the_convergence_band_is_cut_to_the_shortest_history_and_brackets_the_median():
    band = labels.convergence_band([[5.0, 3.0, 1.0], [4.0, 2.0], [6.0, 6.0, 6.0, 6.0]])
    assert band.evaluations.tolist() == [1, 2] and band.median.tolist() == [5.0, 3.0]
    assert (band.low <= band.median).all() and (band.median <= band.high).all()
    assert band.low[0] == pytest.approx(np.quantile([5.0, 4.0, 6.0], labels.BAND[0]))


def test_a_failing_objective_names_its_cause_and_the_variant_not_scipys_map_message(dataset, monkeypatch):
    """scipy's DE turns an objective's ValueError into a message about map-like callables; the
    labelling objective's own error, with the variant, the robot and the cause, comes through."""
    def broken(self, theta, stop=math.inf):
        raise ValueError("size mismatch for tuple, expected 4 element(s) but got 6")

    monkeypatch.setattr(labelling.Objective, "score", broken)
    first = read_variants(dataset)[0]["id"]        # one worker: the first variant fails first
    with pytest.raises(UnitError) as info:
        label_dataset(dataset, TINY, seed=0, workers=1, progress=False, out=dataset.parent / "broken")
    message = str(info.value)
    assert "map-like" not in message
    assert message.startswith(f"labelling broken [variant_id {first}]: the labelling objective of {first} (7 joints) at [")
    assert message.endswith("ValueError: size mismatch for tuple, expected 4 element(s) but got 6")
