import numpy as np

from lfpid.baselines import RULES, ziegler_nichols
from lfpid.simulation import random_reference, rollout


def test_ziegler_nichols_is_finite_and_stable(robots):
    r = robots["kuka"]
    zn = ziegler_nichols(r, seed=0)
    assert zn.stable and np.all(np.isfinite(zn.gains)) and np.all(zn.gains > 0)
    assert np.all(zn.ku > 0) and np.all(np.isfinite(zn.tu)) and np.all(zn.tu > 0)
    assert zn.rule in RULES and 0 < zn.backoff <= 1
    np.testing.assert_allclose(zn.gains[0], RULES[zn.rule][0] * zn.ku * zn.backoff ** 2)
    tr = rollout(r, zn.controller(r), random_reference(r, np.random.default_rng(7)), 480)
    assert tr.stable and np.isfinite(tr.metrics().mae_deg)
