"""lfpid.seeds: every random stream of the pipeline, and the integer episode seeds by role."""
from itertools import combinations

import numpy as np
import pytest

from lfpid import seeds
from lfpid.profile import load_profile
from lfpid.errors import LfpidError
from lfpid.ppo import PPOConfig
from lfpid.references import random_reference

PIPELINE_SEEDS = range(100)


def _sets(seed: int, paper) -> dict[str, set[int]]:
    pa, rob = paper.ppo_adaptation, paper.robustness
    ppo = [seeds.ppo_seed(seed)] + [seeds.ppo_seed(seed, s) for s in pa.ablation_seeds]
    return seeds.episode_seed_sets(seed, ppo, PPOConfig().n_envs, pa.validation_episodes, pa.test_episodes,
                                   rob.seeds, rob.episodes)


@pytest.fixture(scope="module")
def paper_sets():
    """The episode seeds of the paper profile for pipeline seeds 0-99, by pipeline seed."""
    paper = load_profile("paper")
    return {s: _sets(s, paper) for s in PIPELINE_SEEDS}, paper


def test_the_paper_profile_sizes_every_set(paper_sets):
    sets, paper = paper_sets
    pa, rob = paper.ppo_adaptation, paper.robustness
    assert PPOConfig().n_envs == 8
    for s in (0, 1, 99):
        assert len(sets[s]["validation"]) == pa.validation_episodes
        assert len(sets[s]["test"]) == pa.test_episodes
        assert len(sets[s]["sweep"]) == rob.seeds * rob.episodes        # no two sweep episodes share a seed
        # the main run's 8 environments from block + 42, each ablation seed's from block + its seed
        expected = set(range(42, 50)).union(*(range(a, a + 8) for a in pa.ablation_seeds))
        assert sets[s]["training"] == {seeds.block(s) + x for x in expected}


def test_no_episode_seed_serves_two_roles_or_two_pipeline_seeds(paper_sets):
    sets, _ = paper_sets
    owner: dict[int, tuple[int, str]] = {}
    for s, by_role in sets.items():
        for role, values in by_role.items():
            for v in values:
                assert v not in owner, (v, owner.get(v), (s, role))
                owner[v] = (s, role)
                assert seeds.pipeline_of(v) == s
    lo, hi = seeds.RESERVED
    for by_role in sets.values():
        assert all(lo <= v % seeds.BLOCK < hi for v in by_role["validation"] | by_role["test"])
        assert not any(lo <= v % seeds.BLOCK < hi for v in by_role["training"] | by_role["sweep"])
    assert max(owner) < 2 ** 31


def test_ppo_seed_is_the_papers_42_at_seed_0_and_refuses_runs_that_reach_the_reserved_range():
    assert seeds.ppo_seed(0) == seeds.PPO_SEED0 == 42
    assert seeds.ppo_seed(3) == 3 * seeds.BLOCK + 42 and seeds.ppo_seed(3, 101) == 3 * seeds.BLOCK + 101
    lo, _ = seeds.RESERVED
    seeds.check_training(seeds.ppo_seed(0, lo - 8), 8)          # its last environment: the seed below the range
    for run in (lo - 7, lo, -43):
        with pytest.raises(LfpidError, match="reserved"):
            seeds.check_training(seeds.block(1) + run, 8)
    with pytest.raises(LfpidError, match="reserved"):
        seeds.ppo_seed(0, lo)
    with pytest.raises(LfpidError, match=r"pipeline seed 1000 is outside 0\.\.999"):
        seeds.ppo_seed(seeds.SEEDS)
    assert PPOConfig(seed=seeds.ppo_seed(2)).validation_seeds == seeds.validation_seeds(2, 2)


def test_training_validation_and_test_seed_lists():
    assert seeds.training_seeds(42, 3) == [42, 43, 44]
    assert seeds.validation_seeds(0, 3) == [20_000, 20_001, 20_002]
    assert seeds.test_seeds(0, 2) == [10_000, 10_001]
    assert seeds.test_seeds(1, 2) == [seeds.BLOCK + 10_000, seeds.BLOCK + 10_001]
    with pytest.raises(LfpidError, match="do not fit"):
        seeds.test_seeds(0, 10_001)


def test_sweep_episode_seeds_are_distinct_by_pipeline_evaluation_seed_and_episode():
    grid = [x for p in range(3) for s in range(20) for x in seeds.sweep_episode_seeds(p, s, 20)]
    assert len(set(grid)) == len(grid) == 1200
    assert seeds.sweep_episode_seeds(2, 3, 4) == seeds.sweep_episode_seeds(2, 3, 4)
    with pytest.raises(LfpidError, match="outside"):
        seeds.sweep_episode_seeds(0, -1, 2)


def _state(rng: np.random.Generator) -> tuple:
    return tuple(rng.bit_generator.seed_seq.generate_state(4))


def test_no_two_streams_coincide_within_a_pipeline_seed_or_across_seeds():
    """Every stream of pipeline seeds 0-4 (a few indices and names each), the fixed streams and the
    integer episode seeds' streams (gymnasium seeds an episode with SeedSequence(seed)): all distinct."""
    states: dict[tuple, str] = {}

    def add(name, rng):
        st = _state(rng)
        assert st not in states, (name, states.get(st))
        states[st] = name

    add("effort_fallback", seeds.effort_fallback())
    add("stability_check", seeds.stability_check())
    add("stability_kicks", seeds.stability_kicks())
    for name in ("franka", "zoo1000_000_arm3"):
        add(f"leak_probe({name})", seeds.leak_probe(name))
    for p in range(5):
        for f in (seeds.validity, seeds.zn_check, seeds.meta_split, seeds.evaluation, seeds.tune_search):
            add(f"{f.__name__}({p})", f(p))
        for k in range(3):
            for f in (seeds.variant, seeds.wide_variant, seeds.platform_test):
                add(f"{f.__name__}({p}, {k})", f(p, k))
        for vid in ("franka-v000", "kuka-v001", "laikago-base"):
            for f in (seeds.label_reference, seeds.label_search, seeds.label_audit, seeds.released_search,
                      seeds.transfer_reference):
                add(f"{f.__name__}({p}, {vid})", f(p, vid))
        for zs in (seeds.test_zoo_seed(p), seeds.train_zoo_seed(p), seeds.validation_zoo_seed(p)):
            for k in range(3):
                add(f"zoo({zs}, {k})", seeds.zoo(zs, k))
                add(f"zoo_check({zs}, {k})", seeds.zoo_check(zs, k))
        ints = (seeds.training_seeds(seeds.ppo_seed(p), 8) + seeds.validation_seeds(p, 3) + seeds.test_seeds(p, 3)
                + seeds.sweep_episode_seeds(p, 0, 3))
        for x in ints:
            add(f"episode {x}", np.random.default_rng(np.random.SeedSequence(x)))
    assert len(states) == 5 + 5 * (5 + 9 + 15 + 18 + 17)


def test_namespaces_are_distinct_and_none_is_a_small_index():
    assert len(set(seeds.NAMESPACES)) == len(seeds.NAMESPACES)
    assert min(seeds.NAMESPACES) >= 1000


#: Every Generator stream with two different argument tuples.
STREAMS = {
    "variant": (seeds.variant, (0, 1), (0, 2)),
    "validity": (seeds.validity, (0,), (1,)),
    "label_reference": (seeds.label_reference, (0, "kuka-v000"), (0, "kuka-v001")),
    "label_search": (seeds.label_search, (0, "kuka-v000"), (1, "kuka-v000")),
    "label_audit": (seeds.label_audit, (0, "kuka-v000"), (0, "franka-v000")),
    "zn_check": (seeds.zn_check, (0,), (1,)),
    "meta_split": (seeds.meta_split, (0,), (1,)),
    "platform_test": (seeds.platform_test, (0, 0), (0, 1)),
    "evaluation": (seeds.evaluation, (0,), (1,)),
    "released_search": (seeds.released_search, (0, "franka"), (0, "laikago")),
    "wide_variant": (seeds.wide_variant, (0, 0), (0, 1)),
    "transfer_reference": (seeds.transfer_reference, (0, "zoo1000_000_arm3"), (0, "panda")),
    "zoo": (seeds.zoo, (1000, 0), (1000, 1)),
    "tune_search": (seeds.tune_search, (0,), (1,)),
    "leak_probe": (seeds.leak_probe, ("franka",), ("kuka",)),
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


def test_the_fixed_streams_are_fixed():
    for f in (seeds.effort_fallback, seeds.stability_check, seeds.stability_kicks):
        np.testing.assert_array_equal(_draws(f()), _draws(f()))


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


def test_test_training_and_validation_zoos_are_apart_for_every_pipeline_seed():
    tests = {seeds.test_zoo_seed(s) for s in range(seeds.SEEDS)}
    trains = {seeds.train_zoo_seed(s) for s in range(seeds.SEEDS)}
    vals = {seeds.validation_zoo_seed(s) for s in range(seeds.SEEDS)}
    assert len(tests) == len(trains) == len(vals) == seeds.SEEDS
    assert not tests & trains and not tests & vals and not trains & vals
    with pytest.raises(LfpidError, match=r"pipeline seed 1000 is outside 0\.\.999"):
        seeds.test_zoo_seed(seeds.SEEDS)
