"""Profiles: every size of the pipeline in one place, loaded into frozen per-stage dataclasses.

A profile is a YAML file shipped with the package (`lfpid/profiles/<name>.yaml`; the
repository's `params/` points there). Loading validates it: a missing key, an unknown key (a
typo) or a value of the wrong type is an error naming the key, never a silent default.
"""
from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass
from pathlib import Path

import yaml

from .errors import LfpidError

PROFILES = ("smoke", "default", "paper")
PROFILE_DIR = Path(__file__).resolve().parent / "profiles"


@dataclass(frozen=True)
class Budget:
    """Labelling budget per variant: DE population and generations, Nelder-Mead evaluations, steps T."""

    population: int
    generations: int
    polish_evals: int
    steps: int

    @property
    def evals(self) -> int:
        """Objective evaluations at most: the initial population, each generation, the polish."""
        return self.population * (self.generations + 1) + self.polish_evals


@dataclass(frozen=True)
class Platforms:
    """Chapter 01: the base robots and the tracking runs (control periods, references per robot)."""

    robots: tuple[str, ...]
    steps: int
    references: int


@dataclass(frozen=True)
class Synthesis:
    """Chapter 02: the base robots and the variants drawn per robot (the base robot is added)."""

    robots: tuple[str, ...]
    count: int


@dataclass(frozen=True)
class Labelling:
    """Chapter 03: the budget, local workers, audited variants per robot and perturbations per audit."""

    budget: Budget
    workers: int
    checks: int
    perturbations: int


@dataclass(frozen=True)
class FilteringStats:
    """Chapter 04: the controllability threshold (deg) and the minimum kept per robot."""

    threshold_deg: float
    min_per_robot: int


@dataclass(frozen=True)
class MetaTraining:
    """Chapter 05: epochs at most, early-stopping patience, and the test runs (periods, references)."""

    epochs: int
    patience: int
    steps: int
    references: int


@dataclass(frozen=True)
class PPOAdaptation:
    """Chapter 06: platforms, PPO steps and rollout length, episodes, the Table D.1 ablation,
    PPO from scratch, the spot check at the paper's budget, and local workers."""

    robots: tuple[str, ...]
    total_steps: int
    n_steps: int
    episode_steps: int
    validation_episodes: int
    test_episodes: int
    ablation_seeds: tuple[int, ...]
    ablation_steps: int
    scratch_steps: int
    spot_steps: int          #: one run per platform at this budget, the paper's where the main runs are below it; 0: none
    workers: int


@dataclass(frozen=True)
class Robustness:
    """Chapter 07: platforms, evaluation seeds, episodes per seed and scenario, their length, the
    ceiling analysis (variants per platform, seeds), and local workers."""

    robots: tuple[str, ...]
    seeds: int
    episodes: int
    steps: int
    ceiling_variants: int
    ceiling_seeds: int
    workers: int


@dataclass(frozen=True)
class Released:
    """Chapter 09_released: platforms, the shared-gain DE (members, generations after the initial
    population), the L-BFGS-B polish's evaluations, and the control periods of the labelling
    objective and of the measured runs."""

    robots: tuple[str, ...]
    members: int
    generations: int
    polish_evals: int
    objective_steps: int
    steps: int


@dataclass(frozen=True)
class Beyond:
    """Chapter 11_beyond: the test-zoo robots, fresh references per robot, their length (control
    periods), the widened training set (wide variants per platform, training-zoo robots), the
    validation-zoo robots the shipped model is chosen on, the test robots whose search curves are
    drawn, and local workers; DE and the new labels use the labelling budget."""

    robots: int
    references: int
    steps: int
    wide_variants: int
    train_robots: int
    validation_robots: int
    curve_robots: int
    workers: int


@dataclass(frozen=True)
class Profile:
    """A whole profile: its name and the sizes of every stage."""

    profile: str
    platforms: Platforms
    synthesis: Synthesis
    labelling: Labelling
    filtering_stats: FilteringStats
    meta_training: MetaTraining
    ppo_adaptation: PPOAdaptation
    robustness: Robustness
    released: Released
    beyond: Beyond

    def stage(self, name: str):
        """The sizes of stage `name` ("05_meta_training" or "meta_training"), None if it has none."""
        return getattr(self, name.split("_", 1)[1] if name[:2].isdigit() else name, None)


_SCALARS = {"int": int, "float": (int, float), "str": str}


def _build(cls, doc, where: str):
    """An instance of the frozen dataclass `cls` from the mapping `doc`, every key checked."""
    if not isinstance(doc, dict):
        raise LfpidError(f"{where}: expected a mapping, got {type(doc).__name__}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown, missing = sorted(set(doc) - set(names)), [n for n in names if n not in doc]
    if unknown:
        raise LfpidError(f"{where}: unknown key {unknown[0]!r} (expected {', '.join(names)})")
    if missing:
        raise LfpidError(f"{where}: missing key {missing[0]!r}")
    values = {}
    for name in names:
        hint, value, at = hints[name], doc[name], f"{where}.{name}"
        if dataclasses.is_dataclass(hint):
            values[name] = _build(hint, value, at)
        elif typing.get_origin(hint) is tuple:
            item = typing.get_args(hint)[0]
            if not isinstance(value, list) or not all(isinstance(v, item) and not isinstance(v, bool) for v in value):
                raise LfpidError(f"{at}: expected a list of {item.__name__}, got {value!r}")
            values[name] = tuple(value)
        else:
            kind = _SCALARS[hint.__name__]
            if isinstance(value, bool) or not isinstance(value, kind):
                raise LfpidError(f"{at}: expected {hint.__name__}, got {value!r}")
            values[name] = hint(value)
    return cls(**values)


def profile_path(name: str, profile_dir: str | Path = PROFILE_DIR) -> Path:
    """The YAML file of profile `name`."""
    if name not in PROFILES:
        raise LfpidError(f"unknown profile '{name}': expected one of {', '.join(PROFILES)}")
    return Path(profile_dir) / f"{name}.yaml"


def load_profile(name: str, profile_dir: str | Path = PROFILE_DIR) -> Profile:
    """Profile `name`, validated.

    Raises
    ------
    LfpidError
        An unknown profile, a missing or malformed file, or a missing, unknown or mistyped key.

    Examples
    --------
    >>> p = load_profile("paper")
    >>> p.synthesis.count, p.labelling.budget.evals, p.stage("07_robustness").seeds
    (100, 148, 100)
    """
    path = profile_path(name, profile_dir)
    try:
        doc = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise LfpidError(f"profile file {path} is missing") from None
    except yaml.YAMLError as exc:
        raise LfpidError(f"profile file {path} is not valid YAML: {exc}") from None
    if not isinstance(doc, dict) or doc.get("profile") != name:
        raise LfpidError(f"profile file {path} does not describe profile '{name}'")
    return _build(Profile, doc, path.name)
