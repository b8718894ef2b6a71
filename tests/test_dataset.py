import numpy as np
import pytest

from lfpid.dataset import CONSTANT_PTP, PER_JOINT, Sample, split, varying_columns
from lfpid.errors import LfpidError


def _sample(i, blocks):
    return Sample(f"r-{i}", "r", np.zeros(10), np.zeros((len(blocks), 7)), np.asarray(blocks, float), 0.1)


def test_varying_columns_finds_the_columns_that_change_across_samples_and_joints():
    base = np.random.default_rng(0).uniform(-2, 2, PER_JOINT)    # the same in every label: constant
    a, b = np.tile(base, (2, 1)), np.tile(base, (3, 1))          # different DOF counts
    a[0, 4] += 0.5           # varies across samples
    b[1, 200] -= 1.0         # varies across the joints of one sample only
    b[:, 7] += 1e-9          # a small but real spread
    a[:, 300] += CONSTANT_PTP / 10     # below the tolerance: rounding, not information
    mask = varying_columns([_sample(0, a), _sample(1, b)])
    assert mask.dtype == bool and mask.shape == (PER_JOINT,)
    assert np.flatnonzero(mask).tolist() == [4, 7, 200]
    assert not varying_columns([_sample(0, base[None])]).any()   # one joint of one sample: nothing varies
    assert varying_columns([_sample(0, a), _sample(1, b)], tol=1e-6).sum() == 2


def test_varying_columns_refuses_no_samples():
    with pytest.raises(LfpidError):
        varying_columns([])


def test_split_is_seeded_disjoint_and_complete():
    samples = [_sample(i, np.zeros((1, PER_JOINT))) for i in range(10)]
    train, val = split(samples, 0.2, 42)
    assert len(val) == 2 and {s.id for s in train} | {s.id for s in val} == {s.id for s in samples}
    assert not {s.id for s in train} & {s.id for s in val}
    assert [s.id for s in split(samples, 0.2, 42)[1]] == [s.id for s in val]
    assert split(samples[:1], 0.2, 42) == (samples[:1], [])
