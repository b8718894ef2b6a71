import dataclasses

import numpy as np
import pytest
import torch

from lfpid.controller import Theta, manual_fuzzy_theta
from lfpid.dataset import PER_JOINT, Sample, from_blocks, joint_descriptors, to_blocks, varying_columns
from lfpid.errors import LfpidError
from lfpid.meta import MetaModel, MetaNet, Normaliser, TrainConfig, nmae_by_robot, train, weighted_mse


def test_blocks_round_trip():
    th = Theta.unpack(np.random.default_rng(0).normal(size=330 * 4), 4)
    blocks = to_blocks(th.pack(), 4)
    assert blocks.shape == (4, 330)
    np.testing.assert_array_equal(from_blocks(blocks).pack(), th.pack())


def test_weighted_loss_with_equal_weights_is_plain_mse():
    g = torch.Generator().manual_seed(0)
    pred, target = torch.rand(5, 3, 330, generator=g), torch.rand(5, 3, 330, generator=g)
    assert torch.allclose(weighted_mse(pred, target, torch.ones(5)), torch.nn.functional.mse_loss(pred, target))
    assert not torch.allclose(weighted_mse(pred, target, torch.tensor([5.0, 0, 0, 0, 0])),
                              torch.nn.functional.mse_loss(pred, target))


def _samples(robots):
    """Synthetic labelled robots: the label's gains depend on the robot's mass, so there is something to learn."""
    rng = np.random.default_rng(1)
    out = []
    for name in ("franka", "kuka"):
        r = robots[name]
        for k in range(6):
            f = r.feature_vector() * rng.uniform(0.9, 1.1, 10)
            th = manual_fuzzy_theta(r.n_dof, (1.0 + f[1] / 20, 0.05, 2.0))
            out.append(Sample(f"{name}-{k}", name, f, joint_descriptors(r), to_blocks(th.pack(), r.n_dof),
                              float(rng.uniform(0.05, 0.2))))
    return out


@pytest.fixture(scope="module")
def trained(robots):
    return train(_samples(robots), TrainConfig(epochs=40, patience=10, seed=3))


def test_output_dimension_follows_the_dof_count_including_an_unseen_one(trained, robots):
    for name in ("franka", "kuka", "laikago"):          # laikago's 12 DOF were never trained on
        th = trained.predict(robots[name])
        assert th.pack().shape == (robots[name].param_dim,) and np.all(np.isfinite(th.pack()))


def test_per_dof_head_refuses_an_unseen_dof_count(robots):
    model = train(_samples(robots), TrainConfig(head="dof", epochs=5, patience=5))
    assert model.predict(robots["kuka"]).pack().shape == (2310,)
    with pytest.raises(LfpidError, match="no output for 12 joints"):
        model.predict(robots["laikago"])


def test_best_state_is_restored_not_the_last(robots):
    from lfpid.meta import _loss, _tensors, split
    from lfpid.parallel import torch_threads
    samples = _samples(robots)
    config = TrainConfig(epochs=60, patience=1000, lr=3e-2, seed=0)
    model = train(samples, config)
    h = model.history
    assert h["epochs"] == 60 and len(h["val_loss"]) == 60
    best = int(np.argmin(h["val_loss"]))
    assert h["best_epoch"] == best
    # the precondition of the test, asserted, not assumed: with this seed and this learning rate
    # the validation loss rises again after its minimum, so the last epoch is not the best one
    assert best < 59 and h["val_loss"][-1] > h["val_loss"][best]
    # the restored weights give the best epoch's validation loss (exactly: same data, one thread)
    _, val = split(samples, config.val_fraction, config.seed)
    with torch_threads(1):
        restored = _loss(model.net, _tensors(val, model.norm))
    assert restored == h["val_loss"][best]
    # and they are the weights the same seeded run had at the end of that epoch
    short = train(samples, dataclasses.replace(config, epochs=best + 1))
    assert short.history["val_loss"] == h["val_loss"][:best + 1]
    for (k, a), (_, b) in zip(model.net.state_dict().items(), short.net.state_dict().items()):
        assert torch.equal(a, b), k


def test_same_seed_same_model(robots):
    a = train(_samples(robots), TrainConfig(epochs=5, seed=7))
    b = train(_samples(robots), TrainConfig(epochs=5, seed=7))
    c = train(_samples(robots), TrainConfig(epochs=5, seed=8))
    for (ka, va), (_, vb) in zip(a.net.state_dict().items(), b.net.state_dict().items()):
        assert torch.equal(va, vb), ka
    assert not all(torch.equal(x, y) for x, y in zip(a.net.state_dict().values(), c.net.state_dict().values()))


def test_save_load_and_bad_model_files(trained, robots, tmp_path):
    path = tmp_path / "m.pt"
    trained.save(path)
    np.testing.assert_array_equal(MetaModel.load(path).predict(robots["kuka"]).pack(),
                                  trained.predict(robots["kuka"]).pack())
    (tmp_path / "junk.pt").write_bytes(b"not a model")
    with pytest.raises(LfpidError, match="not a readable"):
        MetaModel.load(tmp_path / "junk.pt")
    with pytest.raises(LfpidError, match="does not exist"):
        MetaModel.load(tmp_path / "missing.pt")
    torch.save({"format": "something-else"}, tmp_path / "other.pt")
    with pytest.raises(LfpidError, match="not an lfpid-meta"):
        MetaModel.load(tmp_path / "other.pt")
    doc = torch.load(path, weights_only=True)
    doc["state_dict"] = {k: v[:1] for k, v in doc["state_dict"].items()}
    torch.save(doc, tmp_path / "broken.pt")
    with pytest.raises(LfpidError, match="incompatible"):
        MetaModel.load(tmp_path / "broken.pt")


def test_meta_net_rejects_unknown_head():
    with pytest.raises(ValueError):
        MetaNet("wide")


def test_numpy_inference_matches_the_network(trained, robots):
    r = robots["franka"]
    f = (r.feature_vector() - trained.norm.f_mean) / trained.norm.f_std
    d = (joint_descriptors(r) - trained.norm.d_mean) / trained.norm.d_std
    with torch.no_grad():
        ref = trained.net(torch.tensor(f[None], dtype=torch.float32), torch.tensor(d[None], dtype=torch.float32))[0]
    np.testing.assert_allclose(trained.predictor().forward(f, d), ref.numpy(), atol=1e-5)


def test_ablation_variants_train_and_predict(robots):
    samples = _samples(robots)
    ks = train(samples, TrainConfig(epochs=5, targets="gains_scales"))
    blocks = ks.predict_blocks(samples[0].features, samples[0].joints)
    np.testing.assert_allclose(ks.norm.encode(blocks)[:, 6:], np.broadcast_to(ks.norm.mean[6:], (9, 324)))
    low = train(samples, TrainConfig(epochs=5, rank=3))
    assert low.predict(robots["laikago"]).pack().shape == (3960,)
    f = ((samples[0].features - low.norm.f_mean) / low.norm.f_std).astype(np.float32)
    d = ((samples[0].joints - low.norm.d_mean) / low.norm.d_std).astype(np.float32)
    with torch.no_grad():
        ref = low.net(torch.tensor(f[None]), torch.tensor(d[None]))[0].numpy()
    np.testing.assert_allclose(low.predictor().forward(f, d), ref, atol=1e-5)
    full = train(samples, TrainConfig(epochs=5))
    assert low.trainable_parameters < full.trainable_parameters
    with pytest.raises(ValueError):
        MetaNet("dof", (9,), rank=2)


class _Fixed(MetaModel):
    """A model whose prediction for sample i (features all i) is `history["pred"][i]`, unnormalised."""

    def predict_blocks(self, features, joints):
        return self.history["pred"][int(features[0])]


def _fixed(labels, preds):
    """Samples with blocks `labels` and a `_Fixed` model predicting `preds`, in an identity normalisation."""
    samples = [Sample(f"r-{i}", "r", np.full(10, i), np.zeros((len(b), 7)), b, 0.1) for i, b in enumerate(labels)]
    norm = Normaliser(np.zeros(10), np.ones(10), np.zeros(7), np.ones(7), np.zeros(PER_JOINT), np.ones(PER_JOINT),
                      np.zeros(PER_JOINT))
    return samples, _Fixed(MetaNet(), norm, TrainConfig(), {"pred": preds})


def test_nmae_over_varying_columns_and_its_dilution_over_all_330():
    base = np.random.default_rng(0).uniform(0, 1, PER_JOINT)
    cols = [0, 5, 100]
    labels = [np.tile(base, (n, 1)) for n in (1, 2)]
    labels[0][0, cols] = [0.1, 0.2, 0.3]           # the three columns vary, the other 327 do not
    labels[1][1, cols] = [0.9, 0.8, 0.7]
    errors = [np.array([[0.1, -0.2, 0.3]]), np.array([[0.4, 0.0, 0.2], [0.0, 0.0, -0.6]])]
    preds = [b.copy() for b in labels]
    for p_, e in zip(preds, errors):
        p_[:, cols] += e                               # constant columns predicted exactly
    samples, model = _fixed(labels, preds)
    mask = varying_columns(samples)
    assert np.flatnonzero(mask).tolist() == cols
    # by hand: sample 0 |0.1| + |-0.2| + |0.3| over 3 values, sample 1 (0.4 + 0.2 + 0.6) over 6, then their mean
    by_hand = 100 * (0.6 / 3 + 1.2 / 6) / 2
    assert model.nmae(samples, columns=mask) == pytest.approx(by_hand, rel=1e-12)
    assert model.nmae(samples) == pytest.approx(by_hand * 3 / PER_JOINT, rel=1e-12)
    assert model.nmae(samples, columns=np.ones(PER_JOINT, bool)) == model.nmae(samples)
    with pytest.raises(ValueError):
        model.nmae(samples, columns=np.zeros(PER_JOINT, bool))
    with pytest.raises(ValueError):
        model.nmae(samples, columns=mask[:6])


def test_constant_columns_normalise_to_one_half_and_nmae_by_robot_passes_the_mask(trained, robots):
    samples = _samples(robots)
    train_set = [s for s in samples if s.id in set(trained.history["train_ids"])]
    mask = varying_columns(train_set)
    assert 0 < mask.sum() < PER_JOINT
    encoded = np.concatenate([trained.norm.encode(s.blocks) for s in train_set])
    np.testing.assert_allclose(encoded[:, ~mask], 0.5, atol=1e-9)
    by_robot, paper = nmae_by_robot(trained, samples, mask), nmae_by_robot(trained, samples)
    for r in ("franka", "kuka"):
        mine = [s for s in train_set if s.base == r]
        assert by_robot[(r, "train")] == trained.nmae(mine, columns=mask)
        assert paper[(r, "train")] == trained.nmae(mine)
    assert trained.history["train_nmae"] == trained.nmae(train_set)      # the history keeps the paper's definition
