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
