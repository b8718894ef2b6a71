import numpy as np

from lfpid.baselines import ziegler_nichols
from lfpid.simulation import random_reference, rollout


def test_ziegler_nichols_is_finite_and_stable(robots):
    r = robots["kuka"]
    zn = ziegler_nichols(r, seed=0)
    assert zn.stable and np.all(np.isfinite(zn.gains)) and np.all(zn.gains > 0)
    assert np.all(zn.ku > 0) and np.all(np.isfinite(zn.tu)) and np.all(zn.tu > 0)
    np.testing.assert_allclose(zn.gains[0], 0.6 * zn.ku * zn.backoff)
    tr = rollout(r, zn.controller(r), random_reference(r, np.random.default_rng(7)), 480)
    assert tr.stable and np.isfinite(tr.metrics().mae_deg)
