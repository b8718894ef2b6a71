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


def claims_table(measured: dict, ledger_rows: list[dict] | None = None):
    """The claims table a chapter shows: per claim id, what the paper claims, its value, and the
    measured value (floats rounded); with `ledger_rows` (from `ledger`), also the verdict, its
    note and the chapter. A pandas DataFrame indexed by id."""
    import pandas as pd
    claims = paper_claims()
    if ledger_rows is None:
        rows = [{"id": cid, "what": claims[cid]["what"], "paper": str(claims[cid]["paper"]),
                 "measured": str(rounded(value))} for cid, value in measured.items()]
    else:
        rows = [{"id": r["id"], "what": r["what"], "paper": str(r["paper"]), "measured": str(rounded(r["measured"])),
                 "verdict": r["verdict"], "note": r["note"], "chapter": r["where"]["book"]} for r in ledger_rows]
    return pd.DataFrame(rows).set_index("id")


# ---- the claims ledger ------------------------------------------------------------------------
VERDICTS = ("reproduced", "not reproduced", "not measurable here", "inconsistent in the paper")
#: Tolerances: a number is reproduced when |measured - paper| <= max(rel * |paper|, abs), with `rel`
#: REL and `abs` 0 unless a claim's rule says otherwise; an interval [lo, hi] when measured lies in it widened by REL; a cost
#: ("at_most") when measured <= paper * (1 + REL); a boolean when equal.
REL = 0.25

#: How each claim is judged: kind compare | range | at_most | boolean | size |
#: inconsistent | not_measurable, with the keys compared and the reason where the kind needs one.
RULES: dict[str, dict] = {
    "C01": {"kind": "size", "reason": "the profile sets the number of variants"},
    "C02": {"kind": "size", "reason": "the kept count scales with the profile's variant count; the share is C03"},
    "C03": {"kind": "compare", "keys": ["percent"], "abs": 5.0},
    "C04": {"kind": "inconsistent", "reason": "Sec 4.2.2 says 150 Franka and 150 KUKA variants, Table A.3 100 per robot"},
    "C05": {"kind": "compare"},
    "C06": {"kind": "compare"},
    "C07": {"kind": "compare", "abs": 0.05},
    "C08": {"kind": "compare", "abs": 0.05},
    "C09": {"kind": "compare", "abs": 0.05},
    "C10": {"kind": "compare", "rel": 0.0, "abs": 2.0},
    "C11": {"kind": "compare", "keys": ["mean", "std"]},
    "C12": {"kind": "inconsistent", "reason": "the paper's own perturbation ranges bound the ratio to about "
                                              "0.91-1.11, so its 0.8-1.3 cannot come from them"},
    "C13": {"kind": "range", "key": "seconds", "measured_key": "seconds_at_128_evals"},
    "C14": {"kind": "boolean"},
    "C15": {"kind": "inconsistent", "reason": "the base-only NMAE is 31.2 % in Table 5 and 47.07 % in Sec 6.2.2"},
    "C16": {"kind": "compare", "abs": 1.0},
    "C17": {"kind": "compare", "abs": 1.0},
    "C18": {"kind": "inconsistent", "reason": "104,789 parameters in Fig 1, about 450,000 in App E.1"},
    "C19": {"kind": "at_most", "key": "ms"},
    "C20": {"kind": "at_most", "key": "minutes"},
    "C21": {"kind": "compare"},
    "C22": {"kind": "compare", "abs": 2.0},
    "C23": {"kind": "compare", "abs": 2.0},
    "C24": {"kind": "compare", "abs": 2.0},
    "C25": {"kind": "compare"},
    "C26": {"kind": "compare", "abs": 1.0},
    "C27": {"kind": "compare", "abs": 2.0},
    "C28": {"kind": "inconsistent", "reason": "about 10 minutes in Sec 3.2.2 and Table A.2, 2.5 hours in Table A.5"},
    "C29": {"kind": "compare", "abs": 2.0},
    "C30": {"kind": "boolean", "key": "converges"},
    "C31": {"kind": "at_most", "key": "ms", "index": 0},
    "C32": {"kind": "compare", "abs": 2.0},
    "C33": {"kind": "compare", "abs": 2.0},
    "C34": {"kind": "not_measurable", "reason": "the paper's seed 51 cannot be checked without the paper's per-seed "
                                                "results; here the representative seed is the median by rule"},
    "C35": {"kind": "boolean", "key": "every_scenario"},
    "C36": {"kind": "boolean", "key": "holds"},
    "C37": {"kind": "boolean", "key": "holds"},
    "C38": {"kind": "at_most", "key": "meta_rl_minutes", "measured_key": "meta_rl_minutes_at_1M_steps"},
    "C39": {"kind": "at_most", "key": "hours", "measured_key": "paper_profile_projected_hours_8_cores"},
    "C40": {"kind": "range", "key": "range", "measured_key": "franka"},
}


def _leaves(x, path=()):
    """(path, value) for every number or boolean in nested dicts / lists."""
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _leaves(v, (*path, str(k)))
    elif isinstance(x, (list, tuple)):
        for i, v in enumerate(x):
            yield from _leaves(v, (*path, i))
    elif isinstance(x, (bool, int, float)) and x is not None:
        yield path, x


def _close(m: float, p: float, abs_tol: float, rel: float = REL) -> bool:
    return abs(m - p) <= max(rel * abs(p), abs_tol)


def judge(cid: str, paper, measured) -> tuple[str, str]:
    """(verdict, note) of one claim by its rule in RULES."""
    rule = RULES[cid]
    kind = rule["kind"]
    if kind in ("size", "not_measurable"):
        return "not measurable here", rule["reason"]
    if kind == "inconsistent":
        return "inconsistent in the paper", rule["reason"]
    if measured is None or measured == {} or measured == []:
        return "not measurable here", "no measurement at this profile"
    if kind == "boolean":
        m = measured.get(rule["key"]) if isinstance(measured, dict) and "key" in rule else measured
        if not isinstance(m, bool):
            return "not measurable here", f"no {rule.get('key', 'value')} measured"
        return ("reproduced" if m == paper else "not reproduced"), f"paper {paper}, measured {m}"
    if kind in ("range", "at_most"):
        p = paper[rule["key"]] if isinstance(paper, dict) else paper
        m = measured.get(rule.get("measured_key", rule["key"])) if isinstance(measured, dict) else measured
        if isinstance(m, (list, tuple)):
            m = m[rule.get("index", 0)]
        if not isinstance(m, (int, float)) or isinstance(m, bool) or m != m:
            return "not measurable here", "no value measured"
        lo, hi = (min(p), max(p)) if isinstance(p, (list, tuple)) else (p, p)
        ok = lo * (1 - REL) <= m <= hi * (1 + REL) if kind == "range" else m <= hi * (1 + REL)
        bound = f"in [{lo:g}, {hi:g}]" if kind == "range" else f"at most {hi:g}"
        return ("reproduced" if ok else "not reproduced"), f"measured {m:.4g}, paper {bound} (+-{REL:.0%})"
    keys = rule.get("keys")
    p_leaves = dict(_leaves({k: paper[k] for k in keys} if keys else paper))
    m_leaves = dict(_leaves(measured))
    common = [k for k in p_leaves if k in m_leaves]
    if not common:
        return "not measurable here", "nothing measured that the paper's value can be set beside"
    bad = [k for k in common if not (p_leaves[k] == m_leaves[k] if isinstance(p_leaves[k], bool)
                                     else _close(float(m_leaves[k]), float(p_leaves[k]), rule.get("abs", 0.0),
                                                 rule.get("rel", REL)))]
    note = f"{len(common) - len(bad)} of {len(common)} values within tolerance"
    if bad:
        k = bad[0]
        note += f"; e.g. {'/'.join(map(str, k))}: paper {p_leaves[k]}, measured {m_leaves[k]:.4g}"
    return ("reproduced" if not bad else "not reproduced"), note


def ledger(measured: dict[str, tuple[object, str]], chapter: str | None = None) -> list[dict]:
    """The claims ledger: one {id, what, paper, measured, verdict, note, where} per claim of the paper.
    `measured` maps an id to (value, chapter that measured it); a claim nothing measured is placed
    in `chapter`. Raises if a claim has no rule."""
    from .errors import LfpidError
    claims = paper_claims()
    missing = sorted(set(claims) - set(RULES))
    if missing:
        raise LfpidError(f"claims without a verdict rule: {', '.join(missing)}")
    rows = []
    for cid, c in claims.items():
        value, where = measured.get(cid, (None, chapter))
        verdict, note = judge(cid, c["paper"], value)
        rows.append({"id": cid, "what": c["what"], "paper": c["paper"], "measured": value, "verdict": verdict,
                     "note": note, "where": {"paper": c["where"], "book": where}})
    return rows
