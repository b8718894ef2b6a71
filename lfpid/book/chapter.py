"""What a chapter notebook needs: its stage folder, its sizes, the banner, glue and table styles."""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import lfpid

from ..artifacts import stage_dir, write_json
from ..profile import Profile, load_profile


@dataclass
class Chapter:
    """One chapter's stage: `sizes` are its profile's sizes (a frozen dataclass of `lfpid.profile`,
    None for a stage without any), `dir` its artifact folder."""

    stage: str
    profile: str
    seed: int
    artifacts: str
    config: Profile = field(init=False)
    dir: Path = field(init=False)

    def __post_init__(self):
        self.config = load_profile(self.profile)
        self.dir = stage_dir(self.artifacts, self.profile, self.seed, self.stage)

    @property
    def sizes(self):
        return self.config.stage(self.stage)

    @property
    def scheduler(self) -> str | None:
        """The Dask scheduler the long stages run on, from LFPID_SCHEDULER (unset: local processes)."""
        return os.environ.get("LFPID_SCHEDULER") or None

    def upstream(self, stage: str) -> Path:
        """The folder of an earlier stage's artifacts (same profile and seed)."""
        return stage_dir(self.artifacts, self.profile, self.seed, stage)

    def synthesised_robots(self) -> list[str]:
        """The base robots whose variants chapter 02 wrote, in name order."""
        syn = self.upstream("02_synthesis")
        return [p.name for p in sorted(syn.iterdir()) if (p / "variants.json").exists()]

    def banner(self) -> None:
        """Show the line every chapter opens with: which profile and seed built it, how to re-run it,
        and a link to the page saying how the book was built (displayed, so that it shows wherever
        the call stands in its cell)."""
        from IPython.display import Markdown, display  # IPython: only in a notebook's kernel
        sizes = f"; its sizes: {sizes_text(self.sizes)}" if self.sizes is not None else ""
        display(Markdown(f"> **Built with profile `{self.profile}`, seed `{self.seed}`** "
                         f"(lfpid {lfpid.__version__}){sizes}. "
                         f"Re-run: `make book PROFILE={self.profile} SEED={self.seed}`. "
                         "[How this book was built](../provenance.html)."))

    def summary(self, figures: dict) -> Path:
        """Write this stage's key figures to summary.json (atomically)."""
        return write_json(self.dir / "summary.json", {"stage": self.stage, "profile": self.profile,
                                                        "seed": self.seed, **figures})

    @staticmethod
    def glue(name: str, value) -> None:
        """Glue a number (use {glue:text}`name:.2f` in prose) or a figure; not displayed in place."""
        from myst_nb import glue  # myst_nb: only in a notebook's kernel
        if isinstance(value, np.generic):       # numpy 2 scalars repr as np.float64(...), which glue cannot format
            value = value.item()
        glue(name, value, display=False)
        if hasattr(value, "savefig"):
            import matplotlib.pyplot as plt  # matplotlib: only a figure value needs it
            plt.close(value)

    def glue_all(self, values: dict) -> None:
        """Glue every name -> value of `values`."""
        for name, value in values.items():
            self.glue(name, value)

    def glue_record(self, record) -> None:
        """Glue every field of a findings record (`lfpid.book.findings`) under its `glue_names`."""
        self.glue_all(glue_names(record))


def glue_names(record) -> dict[str, object]:
    """A findings record as glue names: a field `a_b` is "a-b"; a dict field is one name per key,
    "a-b-<key>" (per platform, say), and a dict of records one per key and field, "<key>-<name>"
    (a platform's own findings: "franka-mae")."""
    out = {}
    for f in dataclasses.fields(record):
        name, value = f.name.replace("_", "-"), getattr(record, f.name)
        if isinstance(value, dict) and value and all(dataclasses.is_dataclass(v) for v in value.values()):
            out.update({f"{k}-{n}": v for k, rec in value.items() for n, v in glue_names(rec).items()})
        elif isinstance(value, dict):
            out.update({f"{name}-{k}": v for k, v in value.items()})
        else:
            out[name] = value
    return out


def sizes_text(sizes) -> str:
    """A stage's sizes as a reader reads them: "robots franka, kuka; count 2; budget (population 6,
    generations 2, ...)", nested sizes in brackets."""
    def value(v):
        if dataclasses.is_dataclass(v):
            return f"({sizes_text(v).replace('; ', ', ')})"
        return ", ".join(map(str, v)) if isinstance(v, tuple) else str(v)
    return "; ".join(f"{f.name.replace('_', ' ')} {value(getattr(sizes, f.name))}" for f in dataclasses.fields(sizes))


#: How the tables' counts and rates print: integers, and rates in percent.
COUNT_FORMATS = {**{k: "{:.0f}" for k in ("diverged", "episodes", "paired episodes", "failed seeds", "unstable episodes",
                                          "pairs", "diverged_before", "diverged_after", "runs", "failed runs")},
                 "divergence rate": "{:.0%}", "Meta-LF-PID divergence rate": "{:.0%}",
                 "Meta-LF-PID+RL divergence rate": "{:.0%}"}


def interval_text(ci, digits: int = 2, unit: str = "", label: str = "95 % interval") -> str:
    """A confidence interval [lo, hi] as "`label` [lo, hi]" (with `unit`), or the reason there is none."""
    lo, hi = ci
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return "too few values for an interval"
    return f"{label} [{lo:.{digits}f}{unit}, {hi:.{digits}f}{unit}]".strip()


def interval_cell(ci) -> str:
    """A confidence interval as a table cell shows it: "[lo, hi]", or the reason there is none."""
    return interval_text(ci, label="")


def styled(df, formats: dict | None = None):
    """`df` as a chapter shows it: 3 decimals, "-" for NaN, the `COUNT_FORMATS` columns it has as
    integers or percentages, and `formats` (column -> format string or callable) beside."""
    fmt = {**{k: v for k, v in COUNT_FORMATS.items() if k in df}, **(formats or {})}
    return df.style.format(precision=3, na_rep="-").format(fmt, subset=list(fmt), na_rep="-")
