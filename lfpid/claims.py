"""The paper's side of the claims ledger: its printed values, copied from the paper (they are facts)."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import yaml

CLAIMS_FILE = Path(__file__).with_name("paper_claims.yaml")


@lru_cache(maxsize=1)
def paper_claims() -> dict[str, dict]:
    """Every claim by id: {what, paper, where}, as printed in the paper."""
    doc = yaml.safe_load(CLAIMS_FILE.read_text())
    return {cid: claim for section in doc.values() if isinstance(section, dict) for cid, claim in section.items()}


def paper(cid: str):
    """The paper's value of claim `cid`."""
    return paper_claims()[cid]["paper"]


def rounded(value, digits: int = 3):
    """`value` (nested dicts / lists of numbers) with floats rounded, for the claims tables."""
    if isinstance(value, float):
        return round(value, digits)
    if isinstance(value, dict):
        return {k: rounded(v, digits) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [rounded(v, digits) for v in value]
    return value
