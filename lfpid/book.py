"""The book pipeline: jupytext sources -> papermill -> book/executed/, re-running only what changed.

    python -m lfpid.book --profile default --seed 0

Each chapter notebooks/NN_stage.py is converted to .ipynb and executed by papermill with the
parameters `profile`, `seed` and `artifacts`. Its cache key hashes the notebook, the profile
file, the seed, the lfpid sources, the lock file and the key of the chapter before it (a stage
reads the artifacts of earlier stages), so a chapter re-runs exactly when something it depends on
changed. A failed notebook stops the build with a non-zero exit; the failed copy is kept in
.build/ for inspection. Each chapter's wall time goes to artifacts/<profile>/seed-<seed>/timings.json. Inside a notebook, `Chapter` gives the stage folder, the profile sizes,
the banner and glue.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .artifacts import read_json, stage_dir, write_json
from .profiles import load_profile, profile_path

ROOT = Path(__file__).resolve().parent.parent
KERNEL = "lfpid"


def _digest(*parts: bytes) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(hashlib.sha256(p).digest())
    return h.hexdigest()


def _package_bytes(root: Path) -> bytes:
    files = sorted((root / "lfpid").glob("**/*.py")) + [root / "environment.lock", root / "pyproject.toml"]
    return b"".join(f.relative_to(root).as_posix().encode() + f.read_bytes() for f in files if f.exists())


def chapters(root: Path = ROOT) -> list[Path]:
    return sorted((root / "notebooks").glob("[0-9][0-9]_*.py"))


def run_book(profile: str, seed: int, root: Path = ROOT, artifacts: Path | None = None,
             kernel: str = KERNEL, force: bool = False) -> list[str]:
    """Execute every chapter whose key changed into book/executed/. Returns the stages that ran."""
    import jupytext
    import papermill

    artifacts = Path(artifacts or root / "artifacts").resolve()
    executed, build = root / "book" / "executed", root / ".build"
    executed.mkdir(parents=True, exist_ok=True)
    build.mkdir(exist_ok=True)
    keys_file = executed / ".keys.json"
    keys = read_json(keys_file) if keys_file.exists() else {}
    key = _digest(profile_path(profile).read_bytes(), str(seed).encode(), _package_bytes(root))
    # wall seconds of each chapter's last execution, for the budget of the claims chapter
    timings_file = artifacts / profile / f"seed-{seed}" / "timings.json"
    timings = read_json(timings_file) if timings_file.exists() else {}
    ran = []
    for src in chapters(root):
        stage = src.stem
        key = _digest(key.encode(), src.read_bytes())
        out = executed / f"{stage}.ipynb"
        if not force and keys.get(stage) == key and out.exists():
            print(f"[book] {stage}: up to date", flush=True)
            continue
        print(f"[book] {stage}: running (profile={profile}, seed={seed})", flush=True)
        keys.pop(stage, None)
        write_json(keys_file, keys)
        converted, partial = build / f"{stage}.ipynb", build / f"{stage}.executed.ipynb"
        nb = jupytext.read(src)
        nb.metadata["kernelspec"] = {"name": kernel, "language": "python", "display_name": f"{kernel} (.venv)"}
        nb.metadata["language_info"] = {"name": "python"}
        jupytext.write(nb, converted)
        t0 = time.perf_counter()
        try:
            papermill.execute_notebook(
                str(converted), str(partial), kernel_name=kernel, cwd=str(root), progress_bar=False,
                parameters={"profile": profile, "seed": seed, "artifacts": str(artifacts)})
        except papermill.PapermillExecutionError as exc:
            raise SystemExit(f"[book] {stage} failed ({exc.ename}: {exc.evalue}); see {partial}") from None
        os.replace(partial, out)
        timings[stage] = time.perf_counter() - t0
        write_json(timings_file, timings)
        keys[stage] = key
        write_json(keys_file, keys)
        ran.append(stage)
    return ran


@dataclass
class Chapter:
    """What a notebook needs: its stage folder, the profile's sizes for it, banner and glue."""

    stage: str
    profile: str
    seed: int
    artifacts: str
    sizes: dict = field(init=False)
    dir: Path = field(init=False)

    def __post_init__(self):
        self.sizes = load_profile(self.profile).get(self.stage.split("_", 1)[1], {})
        self.dir = stage_dir(self.artifacts, self.profile, self.seed, self.stage)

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
        """Show the line every chapter opens with: which profile and seed built it (displayed, so
        that it shows wherever the call stands in its cell)."""
        from IPython.display import Markdown, display
        import lfpid
        display(Markdown(f"> **Built with profile `{self.profile}`, seed `{self.seed}`** "
                        f"(lfpid {lfpid.__version__}); sizes: `{self.sizes}`. "
                        f"Re-run: `make book PROFILE={self.profile} SEED={self.seed}`."))

    def summary(self, figures: dict) -> Path:
        """Write this stage's key figures to summary.json (atomically)."""
        return write_json(self.dir / "summary.json", {"stage": self.stage, "profile": self.profile,
                                                        "seed": self.seed, **figures})

    @staticmethod
    def glue(name: str, value) -> None:
        """Glue a number (use {glue:text}`name:.2f` in prose) or a figure; not displayed in place."""
        from myst_nb import glue
        glue(name, value, display=False)
        if hasattr(value, "savefig"):
            import matplotlib.pyplot as plt
            plt.close(value)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m lfpid.book", description=__doc__.split("\n")[0])
    p.add_argument("--profile", default="default")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--artifacts", default=None)
    p.add_argument("--force", action="store_true", help="re-run every chapter")
    a = p.parse_args(argv)
    from .errors import LfpidError
    try:
        run_book(a.profile, a.seed, artifacts=a.artifacts, force=a.force)
    except LfpidError as exc:
        print(f"lfpid.book: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
