"""The book pipeline: jupytext sources -> papermill -> book/executed/, re-running only what changed.

    python -m lfpid.book --profile default --seed 0      (runs this module: lfpid/book/__main__.py)
    python -m lfpid.book --profile default --seeds 0 1 2

Each chapter notebooks/NN_stage.py is converted to .ipynb and executed by papermill with the
parameters `profile`, `seed` and `artifacts`. Its key (`lfpid.cache`) hashes the notebook, the
profile file, the seed, the code of the lfpid modules the notebook imports (and everything they
import), the lock file, pyproject.toml and the key of the chapter before it (a stage reads the
artifacts of earlier stages), so a chapter re-runs exactly when something it depends on changed.
A failed notebook stops the build with a non-zero exit; the failed copy is kept in .build/ for
inspection. Each chapter's wall time goes to artifacts/<profile>/seed-<seed>/timings.json.
Inside a notebook, `lfpid.book.chapter.Chapter` gives the stage folder, the sizes, banner and glue.

With --seeds, the whole pipeline runs once per seed, each into its own artifacts/<profile>/seed-<s>/
and each resumable like a single build: the seeds after the first into .build/seeds/ (executed,
not published), then the first seed into book/executed/. The book then holds the chapters of the
first seed, and its page `ACROSS_SEEDS` the ledger of every seed: that chapter's key holds every
seed's ledger (`replication.ledger_bytes`), so it re-runs when any of them changed.

While a chapter runs, the progress bars of its long stages (labelling, PPO runs, sweep cells) are
forwarded to the build's stderr, with the chapter's duration at its last build as the estimate.
The executed notebook keeps no path of the build machine: papermill's injected-parameters cell
shows the profile, the seed and the artifacts folder relative to the checkout, and stands in for
the source's own parameters cell. At the end `lfpid.book.provenance` writes book/provenance.md.
"""
from __future__ import annotations

import argparse
import os
import re
import sys
import time
from pathlib import Path

import nbformat
from jupyter_client.manager import AsyncKernelManager

from ..artifacts import read_json, write_json
from ..cache import code_key, content_key, imported_modules
from ..profile import profile_path
from ..errors import LfpidError
from .provenance import collect, git_state, page

ROOT = Path(__file__).resolve().parents[2]
KERNEL = "lfpid"
#: The chapter built from every seed's claims ledger.
ACROSS_SEEDS = "12_across_seeds"


def _environment_bytes(root: Path) -> bytes:
    files = [root / "environment.lock", root / "pyproject.toml"]
    return b"".join(f.name.encode() + f.read_bytes() for f in files if f.exists())


def chapter_key(previous: str, source: bytes) -> str:
    """The key of a chapter: the key before it, its source, and the code of the lfpid modules it imports."""
    return content_key(previous, source, code_key(*imported_modules(source.decode())))


class IPCKernelManager(AsyncKernelManager):
    """The chapter kernels talk over local sockets: no TCP port, no unencrypted-TCP warning per chapter."""

    transport = "ipc"


class ProgressBars:
    """A kernel's stderr as papermill streams it, of which only progress bars (tqdm's "k/n" updates)
    reach `sink`: warnings and other noise stay in the notebook, where the book removes stderr."""

    BAR = re.compile(r"^(.*?)\d+%\|.*\| *(\d+/\d+)")

    def __init__(self, stage: str, sink=sys.stderr):
        self.stage, self.sink, self.last = stage, sink, None

    def write(self, text: str) -> None:
        for part in re.split(r"[\r\n]+", text):
            bar = self.BAR.search(part)
            if bar and bar.groups() != self.last:       # one line per step of a bar, not per redraw
                self.last = bar.groups()
                self.sink.write(f"[book] {self.stage}: {part.strip()}\n")

    def flush(self) -> None:
        self.sink.flush()


def reader_parameters(nb, profile: str, seed: int, artifacts: Path, root: Path) -> None:
    """Make an executed notebook show what a reader can reuse: the injected-parameters cell with the
    artifacts folder relative to `root`, the source's parameters cell hidden behind it, and no
    absolute path in papermill's metadata."""
    rel = os.path.relpath(artifacts, root)
    for cell in nb.cells:
        tags = cell.metadata.setdefault("tags", [])
        if "injected-parameters" in tags:
            cell.source = f"# Parameters of this build\nprofile = {profile!r}\nseed = {seed}\nartifacts = {rel!r}\n"
        elif "parameters" in tags and "remove-cell" not in tags:
            tags.append("remove-cell")
    pm = nb.metadata.get("papermill", {})
    pm.update(input_path=f"notebooks/{Path(pm.get('input_path', '')).stem}.py", output_path=None)
    pm.get("parameters", {})["artifacts"] = rel


def chapters(root: Path = ROOT) -> list[Path]:
    return sorted((root / "notebooks").glob("[0-9][0-9]_*.py"))


def run_book(profile: str, seed: int, root: Path = ROOT, artifacts: Path | None = None,
             kernel: str = KERNEL, force: bool = False, executed: Path | None = None) -> list[str]:
    """Execute every chapter whose key changed into `executed` (default book/executed/, the
    published book, whose provenance page it then writes). Returns the stages that ran."""
    import jupytext  # jupytext: only executing the chapters needs it
    import papermill  # papermill: heavy; only executing the chapters needs it

    from .replication import ledger_bytes  # matplotlib: only the ledger across seeds needs it

    artifacts = Path(artifacts or root / "artifacts").resolve()
    published = executed is None
    executed, build = Path(executed or root / "book" / "executed"), root / ".build"
    executed.mkdir(parents=True, exist_ok=True)
    build.mkdir(exist_ok=True)
    keys_file = executed / ".keys.json"
    keys = read_json(keys_file) if keys_file.exists() else {}
    key = content_key(profile_path(profile).read_bytes(), seed, _environment_bytes(root))
    # wall seconds of each chapter's last execution, for the budget of the claims chapter
    timings_file = artifacts / profile / f"seed-{seed}" / "timings.json"
    timings = read_json(timings_file) if timings_file.exists() else {}
    commit, dirty = git_state(root)
    # what this build runs at, for the page across seeds (before that page runs); "ran" at the end
    stamp = timings_file.parent / "build.json"
    write_json(stamp, {"commit": commit, "dirty": dirty, "ran": None})
    ran = []
    sources = chapters(root)
    # a renamed or removed chapter's time must not count in the budget
    timings = {stage: t for stage, t in timings.items() if stage in {src.stem for src in sources}}
    write_json(timings_file, timings)
    for stale in set(executed.glob("*.ipynb")) - {executed / f"{src.stem}.ipynb" for src in sources}:
        stale.unlink()          # a renamed or removed chapter: its old page must not be published
        keys.pop(stale.stem, None)
    for src in sources:
        stage = src.stem
        key = chapter_key(key, src.read_bytes())
        if stage == ACROSS_SEEDS:
            key = content_key(key, ledger_bytes(artifacts, profile))
        out = executed / f"{stage}.ipynb"
        if not force and keys.get(stage) == key and out.exists():
            print(f"[book] {stage}: up to date", flush=True)
            continue
        last = f"; {timings[stage] / 60:.1f} min at its last build" if stage in timings else ""
        print(f"[book] {stage}: running (profile={profile}, seed={seed}{last})", flush=True)
        keys.pop(stage, None)
        write_json(keys_file, keys)
        converted, partial = build / f"{stage}.ipynb", build / f"{stage}.executed.ipynb"
        nb = jupytext.read(src)
        nb.metadata["kernelspec"] = {"name": kernel, "language": "python", "display_name": f"{kernel} (.venv)"}
        nb.metadata["language_info"] = {"name": "python"}
        jupytext.write(nb, converted)
        t0 = time.perf_counter()
        try:
            done = papermill.execute_notebook(
                str(converted), str(partial), kernel_name=kernel, cwd=str(root), progress_bar=False,
                parameters={"profile": profile, "seed": seed, "artifacts": str(artifacts)},
                stderr_file=ProgressBars(stage), kernel_manager_class=IPCKernelManager)
        except papermill.PapermillExecutionError as exc:
            raise SystemExit(f"[book] {stage} failed ({exc.ename}: {exc.evalue}); see {partial}") from None
        reader_parameters(done, profile, seed, artifacts, root)
        nbformat.write(done, partial)
        os.replace(partial, out)
        timings[stage] = time.perf_counter() - t0
        print(f"[book] {stage}: done in {timings[stage] / 60:.1f} min", flush=True)
        write_json(timings_file, timings)
        keys[stage] = key
        write_json(keys_file, keys)
        ran.append(stage)
    write_json(stamp, {"commit": commit, "dirty": dirty, "ran": ran})
    if published:
        info = collect(root, executed, [src.stem for src in sources], ran, profile, seed)
        (root / "book" / "provenance.md").write_text(page(info))
    return ran


def run_seeds(profile: str, seeds: list[int], root: Path = ROOT, artifacts: Path | None = None,
              kernel: str = KERNEL, force: bool = False) -> dict[int, list[str]]:
    """The whole pipeline once per seed, one after another (each build keeps both cores busy):
    the seeds after the first into .build/seeds/<profile>/seed-<s>/, the first last, into the
    published book/executed/, so that its `ACROSS_SEEDS` page reads every seed's ledger. Returns
    the stages each seed ran."""
    if not seeds or len(set(seeds)) != len(seeds):
        raise LfpidError(f"--seeds needs distinct seeds, not {seeds}")
    ran = {}
    for s in [*seeds[1:], seeds[0]]:
        print(f"[book] seed {s} of {seeds} (profile={profile})", flush=True)
        executed = None if s == seeds[0] else root / ".build" / "seeds" / profile / f"seed-{s}"
        ran[s] = run_book(profile, s, root, artifacts, kernel, force, executed)
    return ran


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m lfpid.book", description=__doc__.split("\n")[0])
    p.add_argument("--profile", default="default")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--seeds", type=int, nargs="+", default=None,
                   help="build every seed (the first is published, with the ledgers of all)")
    p.add_argument("--artifacts", default=None)
    p.add_argument("--force", action="store_true", help="re-run every chapter")
    a = p.parse_args(argv)
    try:
        if a.seeds:
            run_seeds(a.profile, a.seeds, artifacts=a.artifacts, force=a.force)
        else:
            run_book(a.profile, a.seed, artifacts=a.artifacts, force=a.force)
    except LfpidError as exc:
        print(f"lfpid.book: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
