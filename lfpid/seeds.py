"""Every random stream of the pipeline, in one place, by what it draws.

A stream is a `numpy.random.Generator` made from explicit entropy (never global state). Two rules
make the streams independent by construction:

- **Array streams** take the entropy (seed, NAMESPACE, *indices): the pipeline seed first, then a
  namespace of the stream's own (every one of them distinct and at least 1000), then what it
  indexes. Two streams share their entropy only if seed, stream and indices all agree.
- **Episode seeds** (the integers gymnasium seeds an episode with, `reset(seed=...)`, and the
  PPO seed of SB3) lie in the block [seed * BLOCK, (seed + 1) * BLOCK) of their pipeline seed,
  each role in a range of its own: training from PPO_SEED0, test from TEST_SEED0, validation from
  VALIDATION_SEED0, the robustness sweep from SWEEP_SEED0. An integer seeds the one-word entropy
  [x], which no array stream (its second word a namespace) can equal.

numpy pads entropy to four words with zeros, so [s] and [s, 0] are the same stream: hence no
namespace is 0 and every array stream has at least two words. A test draws every stream of
several pipeline seeds and shows that no two coincide, within a seed or across seeds.

| stream                | entropy                                 | draws                               |
| --------------------- | --------------------------------------- | ----------------------------------- |
| `variant`             | (seed, VARIANT, m)                      | the factors of variant m            |
| `wide_variant`        | (seed, WIDE, m)                         | the factors of wide variant m       |
| `validity`            | (seed, VALIDITY)                        | poses of the validity checks        |
| `effort_fallback`     | (FIXED, EFFORT)                         | poses of the effort-limit fallback  |
| `label_reference`     | (seed, LABEL, crc32(id), 0)             | a variant's labelling reference     |
| `label_search`        | (seed, LABEL, crc32(id), 1)             | DE's initial population and updates |
| `label_audit`         | (seed, LABEL, crc32(id), 2)             | the audit's perturbations           |
| `zn_check`            | (seed, ZN)                              | Z-N's check references              |
| `released_search`     | (seed, RELEASED, crc32(robot))          | DE of the released shared gains     |
| `zoo`                 | (zoo seed, ZOO, k)                      | zoo robot k (`lfpid.zoo`)           |
| `zoo_check`           | (zoo seed, ZOO_CHECK, k)                | the validity checks of zoo robot k  |
| `transfer_reference`  | (seed, TRANSFER, crc32(robot))          | chapter 11's fresh references       |
| `stability_check`     | (FIXED, STABILITY)                      | `checked_prediction`'s references   |
| `stability_kicks`     | (FIXED, KICKS)                          | the check's kicked starts           |
| `tune_search`         | (seed, TUNE)                            | `lfpid tune --budget`'s search      |
| `leak_probe`          | (FIXED, LEAK, crc32(robot))             | the leak study's probe controllers  |
| `meta_split`          | (seed, SPLIT)                           | the meta train/validation split     |
| `platform_test`       | (seed, PLATFORM_TEST, k)                | chapter 05's test references        |
| `evaluation`          | (seed, EVALUATION)                      | `lfpid evaluate`, chapter 01        |
| `test_zoo_seed`       | 1000 + seed                             | chapter 11's test zoo               |
| `train_zoo_seed`      | 2000 + seed                             | chapter 11's training zoo           |
| `validation_zoo_seed` | 3000 + seed                             | chapter 11's validation zoo         |
| `ppo_seed`            | block + 42 (+ offset of an ablation)    | PPO: weights, and training episodes |
| PPO training episodes | PPO seed + env index (SB3's seeding)    | training references                 |
| `validation_seeds`    | block + 20000 + k                       | PPO model selection                 |
| `test_seeds`          | block + 10000 + k                       | the reported PPO test episodes      |
| `sweep_episode_seeds` | block + 30000 + s * episodes + e        | robustness episodes                 |

The effort fallback and the stability check are the same for every pipeline seed on purpose: a
robot's actuator model and the check a prediction must pass are not part of the experiment. FIXED
is no pipeline seed.
"""
from __future__ import annotations

import zlib

import numpy as np

from .errors import LfpidError

#: Episode seeds of pipeline seed s lie in [s * BLOCK, (s + 1) * BLOCK).
BLOCK = 1 << 21
#: Offsets of the episode seeds inside a block: PPO (the paper's seed 42 at pipeline seed 0, its
#: environments at +i), test (reported numbers), validation (model selection), robustness sweep.
PPO_SEED0, TEST_SEED0, VALIDATION_SEED0, SWEEP_SEED0 = 42, 10_000, 20_000, 30_000
#: The reserved range of the test and validation seeds inside a block (PPO's training seeds stay below it).
RESERVED = (TEST_SEED0, SWEEP_SEED0)
#: The pipeline seeds: 0 to SEEDS - 1 (the blocks fit in 31 bits; the zoo seeds 1000 + s, 2000 + s stay apart).
SEEDS = 1000
#: The entropy word of the streams that no pipeline seed owns.
FIXED = 1 << 31
#: Namespaces of the array streams: distinct, none below 1000 (so none is a count or an index).
VARIANT, WIDE, VALIDITY, EFFORT, LABEL, ZN, RELEASED = 50_021, 90_001, 50_033, 50_047, 50_053, 104_729, 60_013
ZOO, TRANSFER, STABILITY, SPLIT, PLATFORM_TEST, EVALUATION = 70_001, 80_021, 50_069, 50_077, 7919, 50_087
ZOO_CHECK, KICKS, TUNE, LEAK = 50_093, 50_101, 50_111, 50_119
NAMESPACES = (VARIANT, WIDE, VALIDITY, EFFORT, LABEL, ZN, RELEASED, ZOO, TRANSFER, STABILITY, SPLIT, PLATFORM_TEST,
              EVALUATION, ZOO_CHECK, KICKS, TUNE, LEAK)
#: The first zoo seeds of chapter 11's test and training zoos (`test_zoo_seed`, `train_zoo_seed`).
TEST_ZOO0, TRAIN_ZOO0, VALIDATION_ZOO0 = 1000, 2000, 3000


def _check(seed: int) -> int:
    if not 0 <= seed < SEEDS:
        raise LfpidError(f"pipeline seed {seed} is outside 0..{SEEDS - 1}")
    return seed


def _crc(name: str) -> int:
    return zlib.crc32(name.encode())


def _rng(seed: int, namespace: int, *indices: int) -> np.random.Generator:
    return np.random.default_rng([_check(seed), namespace, *indices])


def variant(seed: int, m: int) -> np.random.Generator:
    """The perturbation factors of variant m of a base robot (independent of the count drawn)."""
    return _rng(seed, VARIANT, m)


def wide_variant(seed: int, m: int) -> np.random.Generator:
    """The factors of wide variant m of a base robot (`synthesis.WIDE_RANGES`), apart from `variant`'s."""
    return _rng(seed, WIDE, m)


def validity(seed: int) -> np.random.Generator:
    """The random poses and references of a variant's validity checks."""
    return _rng(seed, VALIDITY)


def effort_fallback() -> np.random.Generator:
    """The poses of the effort-limit fallback of a joint without one (the same for every seed: a
    robot is a robot)."""
    return np.random.default_rng([FIXED, EFFORT])


def label_reference(seed: int, variant_id: str) -> np.random.Generator:
    """The reference a variant is labelled on (independent of the order of labelling)."""
    return _rng(seed, LABEL, _crc(variant_id), 0)


def label_search(seed: int, variant_id: str) -> np.random.Generator:
    """DE's Latin-hypercube population and updates for one variant."""
    return _rng(seed, LABEL, _crc(variant_id), 1)


def label_audit(seed: int, variant_id: str) -> np.random.Generator:
    """The random full-theta perturbations of a label's audit."""
    return _rng(seed, LABEL, _crc(variant_id), 2)


def zn_check(seed: int) -> np.random.Generator:
    """The references Z-N's gains are checked on: a stream of their own, so that no chapter
    evaluates Z-N on the references it was checked on."""
    return _rng(seed, ZN)


def released_search(seed: int, robot: str) -> np.random.Generator:
    """DE's population and updates over the shared (Kp, Kd) of the released setting on base robot
    `robot`: a stream of its own, apart from every variant's LF-PID label search."""
    return _rng(seed, RELEASED, _crc(robot))


def zoo(seed: int, k: int) -> np.random.Generator:
    """Robot k of the zoo of zoo seed `seed` (`lfpid.zoo.draw`): one stream per robot, so that a
    zoo's first robots do not depend on its size."""
    return np.random.default_rng([seed, ZOO, k])


def zoo_check(seed: int, k: int) -> np.random.Generator:
    """The poses and references of the validity checks of robot k of the zoo of zoo seed `seed`."""
    return np.random.default_rng([seed, ZOO_CHECK, k])


def test_zoo_seed(seed: int) -> int:
    """The zoo seed of the test zoo of pipeline seed `seed` (chapter 11_beyond): no training draws it."""
    return TEST_ZOO0 + _check(seed)


def train_zoo_seed(seed: int) -> int:
    """The zoo seed of the training zoo of pipeline seed `seed` (chapter 11_beyond), apart from every test zoo."""
    return TRAIN_ZOO0 + _check(seed)


def validation_zoo_seed(seed: int) -> int:
    """The zoo seed of the validation zoo of pipeline seed `seed` (chapter 11_beyond), on which the
    model `lfpid tune` ships is chosen: apart from every test and training zoo."""
    return VALIDATION_ZOO0 + _check(seed)


def transfer_reference(seed: int, robot: str) -> np.random.Generator:
    """The fresh references of `robot` in the transfer study (`lfpid.transfer`): apart from the
    stability check's, the labelling's and every test stream."""
    return _rng(seed, TRANSFER, _crc(robot))


def stability_check() -> np.random.Generator:
    """The references of the stability check of a zero-shot prediction (the same for every seed)."""
    return np.random.default_rng([FIXED, STABILITY])


def stability_kicks() -> np.random.Generator:
    """The signs of the stability check's kicked starts (the same for every seed, as its references)."""
    return np.random.default_rng([FIXED, KICKS])


def tune_search(seed: int) -> np.random.Generator:
    """The population and updates of `lfpid tune --budget`'s search (`lfpid.tuning`) for `--seed`."""
    return _rng(seed, TUNE)


def leak_probe(robot: str) -> np.random.Generator:
    """The random probe controllers the leak study (`lfpid.leaks`) checks on `robot` (the same for every seed)."""
    return np.random.default_rng([FIXED, LEAK, _crc(robot)])


def meta_split(seed: int) -> np.random.Generator:
    """The random train/validation split of the meta-network of pipeline seed `seed`."""
    return _rng(seed, SPLIT)


def platform_test(seed: int, k: int) -> np.random.Generator:
    """The held-out test references of platform k in chapter 05 (no labelling or training run uses them)."""
    return _rng(seed, PLATFORM_TEST, k)


def evaluation(seed: int) -> np.random.Generator:
    """The references of `lfpid evaluate --seed` and of chapter 01's comparison."""
    return _rng(seed, EVALUATION)


def block(seed: int) -> int:
    """The first episode seed of pipeline seed `seed`."""
    return _check(seed) * BLOCK


def ppo_seed(seed: int, run: int = PPO_SEED0) -> int:
    """The PPO seed of run `run` (the main run's 42, or an ablation seed of the profile: the
    paper's seeds) at pipeline seed `seed`: block + run. Its training episodes use the seeds
    ppo_seed + i of the n_envs environments (SB3 seeds environment i with seed + i)."""
    check_training(block(seed) + run, 1)
    return block(seed) + run


def check_training(ppo: int, n_envs: int) -> None:
    """Raise unless the training episodes of PPO seed `ppo` stay below the test and validation
    seeds of its block."""
    if ppo < 0 or ppo % BLOCK + n_envs > RESERVED[0]:
        raise LfpidError(f"PPO seed {ppo}: its {n_envs} training environments would use episode seeds reserved for "
                         f"validation and test ({RESERVED[0]}-{RESERVED[1] - 1} of each block of {BLOCK})")


def pipeline_of(episode_seed: int) -> int:
    """The pipeline seed whose block holds an episode (or PPO) seed."""
    return episode_seed // BLOCK


def training_seeds(ppo: int, n_envs: int) -> list[int]:
    """The episode seeds of PPO training: environment i of the vector env is seeded ppo + i."""
    return [ppo + i for i in range(n_envs)]


def _episodes(seed: int, first: int, n: int, room: int) -> list[int]:
    if n > room:
        raise LfpidError(f"{n} episodes do not fit the {room} episode seeds of their range")
    return [block(seed) + first + k for k in range(n)]


def validation_seeds(seed: int, episodes: int) -> list[int]:
    """Reference seeds of PPO model selection of pipeline seed `seed`."""
    return _episodes(seed, VALIDATION_SEED0, episodes, SWEEP_SEED0 - VALIDATION_SEED0)


def test_seeds(seed: int, episodes: int) -> list[int]:
    """Reference seeds of the reported test episodes of pipeline seed `seed` (never used in
    training or model selection)."""
    return _episodes(seed, TEST_SEED0, episodes, VALIDATION_SEED0 - TEST_SEED0)


def sweep_episode_seeds(seed: int, evaluation_seed: int, episodes: int) -> list[int]:
    """The seeds of the `episodes` episodes of evaluation seed `evaluation_seed` in the robustness
    sweep of pipeline seed `seed`. Each draws its episode's reference, then its disturbance: the
    same reference in every scenario and for every controller, so that both comparisons are paired.

    Examples
    --------
    >>> sweep_episode_seeds(0, 1, 2)
    [30002, 30003]
    >>> sweep_episode_seeds(1, 1, 2) == [BLOCK + 30002, BLOCK + 30003]
    True
    """
    if evaluation_seed < 0 or (evaluation_seed + 1) * episodes > BLOCK - SWEEP_SEED0:
        raise LfpidError(f"evaluation seed {evaluation_seed} with {episodes} episodes is outside the sweep's episode seeds")
    first = block(seed) + SWEEP_SEED0 + evaluation_seed * episodes
    return [first + e for e in range(episodes)]


def episode_seed_sets(seed: int, ppo_seeds: list[int], n_envs: int, validation: int, test: int, sweep_seeds: int,
                      sweep_episodes: int) -> dict[str, set[int]]:
    """The integer episode seeds of one build of pipeline seed `seed`, by role: training (every
    PPO run's environments), validation, test and the robustness sweep."""
    return {"training": {s for p in ppo_seeds for s in training_seeds(p, n_envs)},
            "validation": set(validation_seeds(seed, validation)),
            "test": set(test_seeds(seed, test)),
            "sweep": {s for e in range(sweep_seeds) for s in sweep_episode_seeds(seed, e, sweep_episodes)}}
