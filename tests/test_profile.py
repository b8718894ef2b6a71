"""lfpid.profile: the shipped profiles load into frozen dataclasses; a malformed profile is an error naming the key."""
import dataclasses
import re
import shutil

import pytest

from lfpid.profile import (PROFILE_DIR, PROFILES, Budget, FilteringStats, Labelling, MetaTraining, Platforms,
                           PPOAdaptation, Profile, Released, Robustness, Synthesis, load_profile, profile_path)
from lfpid.errors import LfpidError

STAGES = {"platforms": Platforms, "synthesis": Synthesis, "labelling": Labelling,
          "filtering_stats": FilteringStats, "meta_training": MetaTraining,
          "ppo_adaptation": PPOAdaptation, "robustness": Robustness, "released": Released}


def _fields(cls):
    return [f.name for f in dataclasses.fields(cls)]


@pytest.mark.parametrize("name", PROFILES)
def test_a_shipped_profile_loads_into_frozen_dataclasses(name):
    p = load_profile(name)
    assert isinstance(p, Profile) and p.profile == name
    for stage, cls in STAGES.items():
        sizes = getattr(p, stage)
        assert type(sizes) is cls
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(sizes, _fields(cls)[0], None)
    assert type(p.labelling.budget) is Budget
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.labelling.budget.steps = 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.profile = "other"
    # lists become tuples (hashable, immutable); a float field holds a float even if written as an int
    assert isinstance(p.platforms.robots, tuple) and isinstance(p.ppo_adaptation.ablation_seeds, tuple)
    assert type(p.filtering_stats.threshold_deg) is float
    assert hash(p) == hash(load_profile(name)) and p == load_profile(name)


def test_paper_sizes_and_stage_lookup():
    p = load_profile("paper")
    assert p.stage("05_meta_training") == MetaTraining(epochs=500, patience=50, steps=10000, references=10)
    assert p.stage("05_meta_training") is p.meta_training and p.stage("meta_training") is p.meta_training
    assert p.stage("06_ppo_adaptation") is p.ppo_adaptation and p.stage("07_robustness") is p.robustness
    assert p.stage("01_platforms") is p.platforms and p.stage("04_filtering_stats") is p.filtering_stats
    assert p.stage("10_claims") is None and p.stage("08_ablations") is None
    assert p.stage("09_released") is p.released and (p.released.members, p.released.generations) == (8, 15)
    assert p.labelling.budget.evals == 8 * 16 + 20 == 148
    assert p.robustness.seeds == 100 and p.synthesis.count == 100


@pytest.fixture
def profile_dir(tmp_path):
    """A copy of the shipped profiles that a test may break."""
    for name in PROFILES:
        shutil.copy2(PROFILE_DIR / f"{name}.yaml", tmp_path / f"{name}.yaml")
    assert load_profile("paper", profile_dir=tmp_path) == load_profile("paper")
    return tmp_path


def _rewrite(folder, name, old, new, count=1):
    path = folder / f"{name}.yaml"
    text = path.read_text()
    assert len(re.findall(old, text, flags=re.M)) == count, old
    path.write_text(re.sub(old, new, text, flags=re.M))


@pytest.mark.parametrize("old, new, message", [
    # a typo in a key: the misspelt key is unknown
    (r"^  epochs: 500", "  epoch: 500", r"unknown key 'epoch'"),
    # a missing key
    (r"^  patience: 50\n", "", r"missing key 'patience'"),
    (r"polish_evals: 20, ", "", r"budget: missing key 'polish_evals'"),
    # an unknown key
    (r"^  ceiling_seeds: 5", "  ceiling_seeds: 5\n  verbose: 1", r"unknown key 'verbose'"),
    (r"^  members: 8 ", "  member: 8 ", r"released: unknown key 'member'"),
    (r"^  objective_steps: 720 ", "  objective_steps: 720.0 ", r"released\.objective_steps: expected int"),
    (r"^synthesis:", "extras: {}\nsynthesis:", r"unknown key 'extras'"),
    # wrong types: a string, a bool, a float where an int goes
    (r"^  count: 100 ", "  count: hundred ", r"synthesis\.count: expected int, got 'hundred'"),
    (r"^  workers: 8\nrobustness:", "  workers: true\nrobustness:", r"ppo_adaptation\.workers: expected int, got True"),
    (r"^  references: 10 ", "  references: 10.0 ", r"platforms\.references: expected int"),
    (r"population: 8", "population: '8'", r"budget\.population: expected int"),
    (r"^  threshold_deg: 30.0", "  threshold_deg: '30'", r"threshold_deg: expected float"),
    (r"^  threshold_deg: 30.0", "  threshold_deg: false", r"threshold_deg: expected float"),
    (r"^  robots: \[franka, laikago\]\n  seeds", "  robots: franka\n  seeds", r"robustness\.robots: expected a list of str"),
    (r"^  ablation_seeds: \[42, 101", "  ablation_seeds: [true, 101", r"ablation_seeds: expected a list of int"),
    (r"^  budget: \{.*\}.*$", "  budget: 5", r"labelling\.budget: expected a mapping"),
])
def test_a_malformed_profile_is_an_error_naming_the_key(profile_dir, old, new, message):
    _rewrite(profile_dir, "paper", old, new)
    with pytest.raises(LfpidError, match=message):
        load_profile("paper", profile_dir=profile_dir)
    load_profile("smoke", profile_dir=profile_dir)               # the other files are untouched


def test_a_file_for_another_profile_is_refused(profile_dir):
    shutil.copy2(profile_dir / "smoke.yaml", profile_dir / "paper.yaml")
    with pytest.raises(LfpidError, match="does not describe profile 'paper'"):
        load_profile("paper", profile_dir=profile_dir)


def test_unknown_missing_and_unparsable_profiles(profile_dir):
    with pytest.raises(LfpidError, match="unknown profile 'huge'"):
        load_profile("huge", profile_dir=profile_dir)
    with pytest.raises(LfpidError, match="unknown profile"):
        profile_path("../paper")
    (profile_dir / "default.yaml").unlink()
    with pytest.raises(LfpidError, match="is missing"):
        load_profile("default", profile_dir=profile_dir)
    (profile_dir / "smoke.yaml").write_text("profile: smoke\nplatforms: [unclosed\n")
    with pytest.raises(LfpidError, match="not valid YAML"):
        load_profile("smoke", profile_dir=profile_dir)
    (profile_dir / "smoke.yaml").write_text("- just\n- a list\n")
    with pytest.raises(LfpidError, match="does not describe profile 'smoke'"):
        load_profile("smoke", profile_dir=profile_dir)


def test_every_data_file_of_the_package_is_declared_as_package_data():
    """A wheel (a non-editable install) ships only the data files package-data lists: at commit
    1099b05 it listed paper_claims.yaml alone, and a wheel had no profiles."""
    import glob
    import tomllib
    from pathlib import Path

    root = PROFILE_DIR.parent
    pyproject = tomllib.loads((root.parent / "pyproject.toml").read_text())
    patterns = pyproject["tool"]["setuptools"]["package-data"]["lfpid"]
    shipped = {Path(p).resolve() for pat in patterns for p in glob.glob(str(root / pat))}
    data = {p.resolve() for p in root.rglob("*") if p.is_file() and p.suffix not in (".py", ".pyc")
            and "__pycache__" not in p.parts}
    assert {PROFILE_DIR / f"{name}.yaml" for name in PROFILES} <= data
    assert data - shipped == set()
