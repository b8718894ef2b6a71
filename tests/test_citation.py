"""CITATION.cff and LICENSE: what makes the book "available" (a licence, a citation, a version).

cffconvert itself cannot join the lock (it pins jsonschema < 4, jupyter-book needs 4), so the
CFF 1.2.0 rules the citation relies on are checked here: the required keys and their types, and
that its version and licence are the package's."""
from pathlib import Path

import yaml

import lfpid

ROOT = Path(__file__).resolve().parents[1]


def test_the_citation_is_cff_1_2_0_with_the_package_version_and_licence():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0"
    assert all(isinstance(cff[k], str) and cff[k] for k in ("message", "title"))
    assert cff["authors"] and all("name" in a or "family-names" in a for a in cff["authors"])
    assert str(cff["version"]) == lfpid.__version__
    assert (ROOT / "LICENSE").read_text().startswith(f"{cff['license']} License")


def test_the_citation_cites_the_reproduced_paper():
    refs = yaml.safe_load((ROOT / "CITATION.cff").read_text())["references"]
    paper = [r for r in refs if r["type"] == "article"]
    assert paper and "Learnable Fuzzy Gain-Scheduled" in paper[0]["title"]
    assert all("family-names" in a for a in paper[0]["authors"])
