"""Profiles (params/<name>.yaml): every size of the pipeline in one place, per profile."""
from __future__ import annotations

from pathlib import Path

import yaml

from .errors import LfpidError

PROFILES = ("smoke", "default", "paper")
PARAMS_DIR = Path(__file__).resolve().parent.parent / "params"


def profile_path(name: str, params_dir: str | Path = PARAMS_DIR) -> Path:
    if name not in PROFILES:
        raise LfpidError(f"unknown profile '{name}': expected one of {', '.join(PROFILES)}")
    return Path(params_dir) / f"{name}.yaml"


def load_profile(name: str, params_dir: str | Path = PARAMS_DIR) -> dict:
    """The profile as a dict; `profile[stage]` holds that stage's sizes."""
    path = profile_path(name, params_dir)
    try:
        doc = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise LfpidError(f"profile file {path} is missing") from None
    if not isinstance(doc, dict) or doc.get("profile") != name:
        raise LfpidError(f"profile file {path} does not describe profile '{name}'")
    return doc
