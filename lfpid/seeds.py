"""Every random stream of the pipeline, in one place, by what it draws.

A stream is a `numpy.random.Generator` made from explicit entropy (never global state). The
episode streams of the RL environment and the robustness sweep are integer seeds, because
gymnasium seeds an episode by `reset(seed=...)`: those integers are the training, validation and
test seeds of the book, and `episode_seed_sets` lists them so that a test can show that they
never overlap.

| stream                | entropy                               | draws                               |
| --------------------- | ------------------------------------- | ----------------------------------- |
| `variant`             | (seed, m)                             | the factors of variant m            |
| `wide_variant`        | (seed, 90001, m)                      | the factors of wide variant m       |
| `validity`            | seed                                  | poses of the validity checks        |
| `effort_fallback`     | 0                                     | poses of the effort-limit fallback  |
| `label_reference`     | (seed, crc32(id))                     | a variant's labelling reference     |
| `label_search`        | (seed, crc32(id), 1)                  | DE's initial population and updates |
| `label_audit`         | (seed, crc32(id), 2)                  | the audit's perturbations           |
| `zn_check`            | (seed, 104729)                        | Z-N's check references              |
| `released_search`     | (seed, 60013, crc32(robot))           | DE of the released shared gains     |
| `zoo`                 | (seed, 70001, k)                      | zoo robot k (`lfpid.zoo`)           |
| `transfer_reference`  | (seed, 80021, crc32(robot))           | chapter 11's fresh references       |
| `test_zoo_seed`       | 1000 + seed                           | chapter 11's test zoo               |
| `train_zoo_seed`      | 2000 + seed                           | chapter 11's training zoo           |
| `stability_check`     | 4242                                  | `checked_prediction`'s references   |
| `meta_split`          | split seed (42)                       | the meta train/validation split     |
| `platform_test`       | (seed, 7919, k)                       | chapter 05's test references        |
| `evaluation`          | seed                                  | `lfpid evaluate`, chapter 01        |
| PPO training episodes | PPO seed + env index (SB3's seeding)  | training references                 |
| `validation_seeds`    | 20000 + k                             | PPO model selection                 |
| `test_seeds`          | 10000 + k                             | the reported PPO test episodes      |
| `sweep_episode_seed`  | SeedSequence(30000, seed, episode)    | robustness episodes                 |
"""
from __future__ import annotations

import zlib

import numpy as np

from .errors import LfpidError

#: Offsets of the integer episode seeds: validation (model selection) and test (reported numbers).
VALIDATION_SEED0, TEST_SEED0 = 20_000, 10_000
#: The PPO seed of a pipeline seed is PPO_SEED0 + seed (the paper's seed 42 at pipeline seed 0).
PPO_SEED0 = 42
#: Namespace of the robustness sweep's episode seeds.
SWEEP_NAMESPACE = 30_000
#: Fixed reference seed of the stability check (never a test seed).
STABILITY_SEED = 4242
#: Namespaces of the streams that share a pipeline seed.
ZN_NAMESPACE, PLATFORM_TEST_NAMESPACE = 104_729, 7919
#: Namespace of the DE over the released setting's shared gains (chapter 09_released).
RELEASED_NAMESPACE = 60_013
#: Namespace of the procedural robot zoo.
ZOO_NAMESPACE = 70_001
#: Namespace of the transfer study's references, the first zoo seeds of its test and training
#: zoos (apart for every pipeline seed below 1000), and the namespace of the wide variants.
TRANSFER_NAMESPACE, TEST_ZOO0, TRAIN_ZOO0, ZOO_SEEDS = 80_021, 1000, 2000, 1000
WIDE_NAMESPACE = 90_001
#: The reserved integer range of the validation and test episode seeds.
RESERVED = (TEST_SEED0, SWEEP_NAMESPACE)


def _crc(variant_id: str) -> int:
    return zlib.crc32(variant_id.encode())


def variant(seed: int, m: int) -> np.random.Generator:
    """The perturbation factors of variant m of a base robot (independent of the count drawn)."""
    return np.random.default_rng([seed, m])


def validity(seed: int) -> np.random.Generator:
    """The random poses and references of a variant's validity checks."""
    return np.random.default_rng(seed)


def effort_fallback() -> np.random.Generator:
    """The poses of the effort-limit fallback of a joint without one (fixed: a robot is a robot)."""
    return np.random.default_rng(0)


def label_reference(seed: int, variant_id: str) -> np.random.Generator:
    """The reference a variant is labelled on (independent of the order of labelling)."""
    return np.random.default_rng([seed, _crc(variant_id)])


def label_search(seed: int, variant_id: str) -> np.random.Generator:
    """DE's Latin-hypercube population and updates for one variant."""
    return np.random.default_rng([seed, _crc(variant_id), 1])


def label_audit(seed: int, variant_id: str) -> np.random.Generator:
    """The random full-theta perturbations of a label's audit."""
    return np.random.default_rng([seed, _crc(variant_id), 2])


def zn_check(seed: int) -> np.random.Generator:
    """The references Z-N's gains are checked on: a stream of their own, so that no chapter
    evaluates Z-N on the references it was checked on."""
    return np.random.default_rng([seed, ZN_NAMESPACE])


def released_search(seed: int, robot: str) -> np.random.Generator:
    """DE's population and updates over the shared (Kp, Kd) of the released setting on base robot
    `robot`: a stream of its own, apart from every variant's LF-PID label search."""
    return np.random.default_rng([seed, RELEASED_NAMESPACE, _crc(robot)])


def zoo(seed: int, k: int) -> np.random.Generator:
    """Robot k of the zoo of `seed` (`lfpid.zoo.draw`): one stream per robot, so that a zoo's
    first robots do not depend on its size."""
    return np.random.default_rng([seed, ZOO_NAMESPACE, k])


def _zoo_seed(first: int, seed: int) -> int:
    if not 0 <= seed < ZOO_SEEDS:
        raise LfpidError(f"pipeline seed {seed} is outside 0..{ZOO_SEEDS - 1}: its zoos would meet another seed's")
    return first + seed


def test_zoo_seed(seed: int) -> int:
    """The zoo seed of the test zoo of pipeline seed `seed` (chapter 11_beyond): no training draws it."""
    return _zoo_seed(TEST_ZOO0, seed)


def train_zoo_seed(seed: int) -> int:
    """The zoo seed of the training zoo of pipeline seed `seed` (chapter 11_beyond), apart from every test zoo."""
    return _zoo_seed(TRAIN_ZOO0, seed)


def wide_variant(seed: int, m: int) -> np.random.Generator:
    """The factors of wide variant m of a base robot (`synthesis.WIDE_RANGES`), apart from `variant`'s."""
    return np.random.default_rng([seed, WIDE_NAMESPACE, m])


def transfer_reference(seed: int, robot: str) -> np.random.Generator:
    """The fresh references of `robot` in the transfer study (`lfpid.transfer`): apart from the
    stability check's, the labelling's and every test stream."""
    return np.random.default_rng([seed, TRANSFER_NAMESPACE, _crc(robot)])


def stability_check(seed: int = STABILITY_SEED) -> np.random.Generator:
    """The references of the stability check of a zero-shot prediction."""
    return np.random.default_rng(seed)


def meta_split(split_seed: int) -> np.random.Generator:
    """The random train/validation split of the meta-network (the paper's: seed 42)."""
    return np.random.default_rng(split_seed)


def platform_test(seed: int, k: int) -> np.random.Generator:
    """The held-out test references of platform k in chapter 05 (no labelling or training run uses them)."""
    return np.random.default_rng([seed, PLATFORM_TEST_NAMESPACE, k])


def evaluation(seed: int) -> np.random.Generator:
    """The references of `lfpid evaluate --seed` and of chapter 01's comparison."""
    return np.random.default_rng(seed)


def ppo_seed(seed: int) -> int:
    """The PPO seed of pipeline seed `seed`. Its training episodes use the seeds ppo_seed + i of
    the n_envs environments (SB3 seeds environment i with seed + i), which must stay below the
    reserved validation and test range."""
    if not 0 <= PPO_SEED0 + seed < RESERVED[0] - 64:
        raise LfpidError(f"pipeline seed {seed} would give PPO training episodes the seeds reserved for "
                         f"validation and test ({RESERVED[0]}-{RESERVED[1] - 1})")
    return PPO_SEED0 + seed


def training_seeds(ppo: int, n_envs: int) -> list[int]:
    """The episode seeds of PPO training: environment i of the vector env is seeded ppo + i."""
    return [ppo + i for i in range(n_envs)]


def validation_seeds(episodes: int) -> list[int]:
    """Reference seeds of PPO model selection."""
    return [VALIDATION_SEED0 + k for k in range(episodes)]


def test_seeds(episodes: int) -> list[int]:
    """Reference seeds of the reported test episodes (never used in training or model selection)."""
    return [TEST_SEED0 + k for k in range(episodes)]


def sweep_episode_seed(seed: int, episode: int) -> int:
    """The seed of episode `episode` of evaluation seed `seed` in the robustness sweep. It draws the
    episode's reference, then its disturbance: the same reference in every scenario and for every
    controller, so that both comparisons are paired.

    Examples
    --------
    >>> sweep_episode_seed(0, 0) == sweep_episode_seed(0, 0) != sweep_episode_seed(0, 1)
    True
    """
    return int(np.random.SeedSequence([SWEEP_NAMESPACE, seed, episode]).generate_state(1)[0])


def episode_seed_sets(ppo_seeds: list[int], n_envs: int, validation: int, test: int, sweep_seeds: int,
                      sweep_episodes: int) -> dict[str, set[int]]:
    """The integer episode seeds of one build, by role: training (every PPO run's environments),
    validation, test and the robustness sweep."""
    return {"training": {s for p in ppo_seeds for s in training_seeds(p, n_envs)},
            "validation": set(validation_seeds(validation)),
            "test": set(test_seeds(test)),
            "sweep": {sweep_episode_seed(s, e) for s in range(sweep_seeds) for e in range(sweep_episodes)}}
