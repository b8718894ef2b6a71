"""The paper's claims: their printed values (copied from the paper; they are facts), and the
tables a chapter shows of them. Each claim's rule is `lfpid.book.claimrules`'; the ledger,
`lfpid.book.ledger`."""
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


def claims_table(measured: dict, ledger_rows: list | None = None):
    """The claims table a chapter shows, a pandas DataFrame indexed by id. From `measured` alone:
    what each claim says, the paper's value and the measured one (floats rounded). With
    `ledger_rows` (`lfpid.book.ledger.LedgerRow`), the ledger as a reader scans it: what, verdict (and the released
    setting's, where one was judged), the note that says how the rule decided (it quotes the values
    compared), the tolerance, and the number of the chapter that measured it; `values_table` gives
    the values in full."""
    import pandas as pd  # pandas: only the tables need it
    claims = paper_claims()
    if ledger_rows is None:
        rows = [{"id": cid, "what": claims[cid]["what"], "paper": str(claims[cid]["paper"]),
                 "measured": str(rounded(value))} for cid, value in measured.items()]
    else:
        released = any(r.released for r in ledger_rows)
        rows = [{"id": r.id, "what": r.what, "verdict": r.verdict,
                 **({"released setting": r.released.verdict if r.released else ""} if released else {}),
                 "note": r.note, "tolerance": r.tolerance, "chapter": str(r.where["book"]).split("_")[0]}
                for r in ledger_rows]
    return pd.DataFrame(rows).set_index("id")


def values_table(ledger_rows: list):
    """Per claim of the ledger, the paper's value and the measured value in full (floats rounded),
    with where each comes from, and the released setting's value where it was judged."""
    import pandas as pd  # pandas: only the tables need it
    table = pd.DataFrame([{"id": r.id, "paper": str(r.paper), "measured": str(rounded(r.measured)),
                           "in the paper": r.where["paper"], "in the book": r.where["book"]}
                          for r in ledger_rows]).set_index("id")
    if any(r.released for r in ledger_rows):
        table["released setting"] = [str(rounded(r.released.measured)) if r.released else "" for r in ledger_rows]
    return table
