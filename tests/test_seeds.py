"""lfpid.seeds: every random stream of the pipeline, and the integer episode seeds by role."""
from itertools import combinations

import numpy as np
import pytest

from lfpid import seeds
from lfpid.config import load_profile
from lfpid.errors import LfpidError
from lfpid.ppo import PPOConfig
from lfpid.references import random_reference

PIPELINE_SEEDS = range(100)


@pytest.fixture(scope="module")
def paper_sets():
    """The episode seeds of the paper profile over pipeline seeds 0-99 and the Table D.1 seeds."""
    paper = load_profile("paper")
    pa, rob = paper.ppo_adaptation, paper.robustness
    ppo = [seeds.ppo_seed(s) for s in PIPELINE_SEEDS] + list(pa.ablation_seeds)
    return seeds.episode_seed_sets(ppo, PPOConfig().n_envs, pa.validation_episodes, pa.test_episodes,
                                   rob.seeds, rob.episodes), paper


def test_the_paper_profile_sizes_every_set(paper_sets):
    sets, paper = paper_sets
    pa, rob = paper.ppo_adaptation, paper.robustness
    assert PPOConfig().n_envs == 8
    assert len(sets["validation"]) == pa.validation_episodes
    assert len(sets["test"]) == pa.test_episodes
    assert len(sets["sweep"]) == rob.seeds * rob.episodes           # no two sweep episodes share a seed
    # pipeline seeds 0-99: PPO seeds 42..141, their 8 environments 42..148; the ablation seeds add theirs
    expected = set(range(42, 149))
    for s in pa.ablation_seeds:
        expected |= set(range(s, s + 8))
    assert sets["training"] == expected


def test_training_validation_test_and_sweep_seeds_never_overlap(paper_sets):
    sets, _ = paper_sets
    for a, b in combinations(sets, 2):
        assert not sets[a] & sets[b], (a, b, sorted(sets[a] & sets[b])[:5])
    lo, hi = seeds.RESERVED
    assert all(lo <= s < hi for s in sets["validation"] | sets["test"])
    assert not any(lo <= s < hi for s in sets["training"])


def test_ppo_seed_refuses_a_pipeline_seed_whose_training_reaches_the_reserved_range():
    assert seeds.ppo_seed(0) == seeds.PPO_SEED0 == 42
    n_envs = PPOConfig().n_envs
    lo, hi = seeds.RESERVED
    # the first pipeline seed whose 8 training environments would reach the first test seed
    first_bad = lo - seeds.PPO_SEED0 - n_envs + 1
    assert max(seeds.training_seeds(seeds.PPO_SEED0 + first_bad, n_envs)) == lo
    for s in (first_bad, first_bad + 1, lo, hi - seeds.PPO_SEED0, 10 ** 6, -seeds.PPO_SEED0 - 1):
        with pytest.raises(LfpidError, match="reserved"):
            seeds.ppo_seed(s)
    # every accepted seed keeps all of its environments below the reserved range
    for s in [-seeds.PPO_SEED0, *range(0, first_bad, 97)]:
        try:
            p = seeds.ppo_seed(s)
        except LfpidError:
            continue
        assert p == seeds.PPO_SEED0 + s and max(seeds.training_seeds(p, n_envs)) < lo
    # the largest accepted seed leaves room below the reserved range even for 64 environments
    largest = first_bad
    while True:
        try:
            p = seeds.ppo_seed(largest)
            break
        except LfpidError:
            largest -= 1
    assert max(seeds.training_seeds(p, 64)) < lo


def test_training_validation_and_test_seed_lists():
    assert seeds.training_seeds(42, 3) == [42, 43, 44]
    assert seeds.validation_seeds(3) == [20_000, 20_001, 20_002]
    assert seeds.test_seeds(2) == [10_000, 10_001]
    assert PPOConfig(validation_episodes=2).validation_seeds == seeds.validation_seeds(2)


def test_sweep_episode_seeds_are_fixed_integers_distinct_by_seed_and_episode():
    assert seeds.sweep_episode_seed(3, 1) == seeds.sweep_episode_seed(3, 1)
    grid = {seeds.sweep_episode_seed(s, e) for s in range(20) for e in range(20)}
    assert len(grid) == 400
    assert all(isinstance(s, int) and 0 <= s < 2 ** 32 for s in grid)


#: Every Generator stream with two different argument tuples.
STREAMS = {
    "variant": (seeds.variant, (0, 1), (0, 2)),
    "validity": (seeds.validity, (0,), (1,)),
    "label_reference": (seeds.label_reference, (0, "kuka-v000"), (0, "kuka-v001")),
    "label_search": (seeds.label_search, (0, "kuka-v000"), (1, "kuka-v000")),
    "label_audit": (seeds.label_audit, (0, "kuka-v000"), (0, "franka-v000")),
    "zn_check": (seeds.zn_check, (0,), (1,)),
    "stability_check": (seeds.stability_check, (), (1,)),
    "meta_split": (seeds.meta_split, (42,), (43,)),
    "platform_test": (seeds.platform_test, (0, 0), (0, 1)),
    "evaluation": (seeds.evaluation, (0,), (1,)),
    "released_search": (seeds.released_search, (0, "franka"), (0, "laikago")),
    "wide_variant": (seeds.wide_variant, (0, 0), (0, 1)),
    "transfer_reference": (seeds.transfer_reference, (0, "zoo1000_000_arm3"), (0, "panda")),
    "zoo": (seeds.zoo, (0, 0), (0, 1)),
}


def _draws(rng: np.random.Generator) -> np.ndarray:
    return rng.random(16)


@pytest.mark.parametrize("name", list(STREAMS))
def test_a_stream_gives_the_same_draws_for_the_same_arguments_and_others_otherwise(name):
    func, args, other = STREAMS[name]
    first = func(*args)
    assert isinstance(first, np.random.Generator)
    np.testing.assert_array_equal(_draws(first), _draws(func(*args)))
    assert not np.array_equal(_draws(func(*args)), _draws(func(*other)))


def test_effort_fallback_stream_is_fixed():
    np.testing.assert_array_equal(_draws(seeds.effort_fallback()), _draws(seeds.effort_fallback()))


def test_the_three_streams_of_a_variant_are_distinct():
    vid = "franka-v003"
    draws = [_draws(f(5, vid)) for f in (seeds.label_reference, seeds.label_search, seeds.label_audit)]
    for a, b in combinations(draws, 2):
        assert not np.array_equal(a, b)


def test_zn_is_never_checked_on_the_references_chapter_01_evaluates_it_on(robots):
    """chapter 01 draws its references from `evaluation(seed)`, Z-N checks its gains on
    `zn_check(seed)`: for the same pipeline seed (and any other of 0..99) the streams differ."""
    for s in PIPELINE_SEEDS:
        assert not np.array_equal(_draws(seeds.zn_check(s)), _draws(seeds.evaluation(s)))
    zn_first = {tuple(_draws(seeds.zn_check(s))[:2]) for s in PIPELINE_SEEDS}
    ev_first = {tuple(_draws(seeds.evaluation(s))[:2]) for s in PIPELINE_SEEDS}
    assert not zn_first & ev_first
    r = robots["kuka"]
    checked = random_reference(r, seeds.zn_check(0))
    evaluated = random_reference(r, seeds.evaluation(0))
    assert not np.array_equal(checked.amplitude, evaluated.amplitude)
    assert not np.array_equal(checked.phase, evaluated.phase)


def test_a_wide_variant_never_shares_the_stream_of_a_paper_variant():
    assert not np.array_equal(_draws(seeds.wide_variant(0, 3)), _draws(seeds.variant(0, 3)))


def test_test_and_training_zoos_are_apart_for_every_pipeline_seed():
    tests = {seeds.test_zoo_seed(s) for s in range(seeds.ZOO_SEEDS)}
    trains = {seeds.train_zoo_seed(s) for s in range(seeds.ZOO_SEEDS)}
    assert len(tests) == len(trains) == seeds.ZOO_SEEDS and not tests & trains
    with pytest.raises(LfpidError, match=r"pipeline seed 1000 is outside 0\.\.999"):
        seeds.test_zoo_seed(seeds.ZOO_SEEDS)
