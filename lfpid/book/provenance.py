"""How the book was built: the page `book/provenance.md`, written by the book runner after the chapters.

It reads what the build left: the git commit (and whether the tree was dirty), the sha256 of
`environment.lock`, the versions of the packages that shape the results, the machine's cores and
memory, the profile and seed, and per chapter the start, end and duration papermill recorded in
the executed notebook and whether this build ran it or reused it from the cache. Nothing on the
page is typed by hand, and it holds no path of the machine that built it.
"""
from __future__ import annotations

import hashlib
import json
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path

#: The packages whose versions the page states, in that order.
PACKAGES = ("pybullet", "torch", "stable-baselines3", "gymnasium", "numpy", "scipy", "jupyter-book", "papermill")


def git_state(root: Path) -> tuple[str, bool | None]:
    """(commit, dirty) of the checkout at `root`; ("not a git checkout", None) without one."""
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                                check=True).stdout.strip()
        status = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return "not a git checkout", None
    return commit, bool(status.strip())


def memory_gib() -> float:
    """Total physical memory, GiB."""
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2 ** 30


def chapter_times(notebook: Path) -> dict:
    """Start, end (ISO 8601, UTC) and duration (s) papermill recorded in an executed notebook."""
    pm = json.loads(notebook.read_text())["metadata"].get("papermill", {})
    return {"start": pm.get("start_time"), "end": pm.get("end_time"), "seconds": pm.get("duration")}


def collect(root: Path, executed: Path, stages: list[str], ran: list[str], profile: str, seed: int) -> dict:
    """Everything the page states, as a dict (see the module docstring)."""
    commit, dirty = git_state(root)
    lock = root / "environment.lock"
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return {
        "commit": commit, "dirty": dirty,
        "lock_sha256": hashlib.sha256(lock.read_bytes()).hexdigest() if lock.exists() else "no environment.lock",
        "python": platform.python_version(), "versions": versions,
        "cores": os.cpu_count(), "memory_gib": memory_gib(), "profile": profile, "seed": seed,
        "chapters": [{"stage": s, "reran": s in ran, **chapter_times(executed / f"{s}.ipynb")} for s in stages],
    }


def _minutes(seconds: float | None) -> str:
    return "-" if seconds is None else f"{seconds / 60:.1f}"


def page(info: dict) -> str:
    """The provenance page (MyST Markdown) of `collect`'s dict."""
    dirty = {True: " (with uncommitted changes)", False: " (clean)", None: ""}[info["dirty"]]
    lines = [
        "# How this book was built", "",
        "This page is written by the book runner (`python -m lfpid.book`) at the end of every build, "
        "from the executed notebooks' papermill records and the build environment.", "",
        "| | |", "| --- | --- |",
        f"| commit | `{info['commit']}`{dirty} |",
        f"| `environment.lock` sha256 | `{info['lock_sha256']}` |",
        f"| profile, seed | `{info['profile']}`, `{info['seed']}` |",
        f"| machine | {info['cores']} cores, {info['memory_gib']:.1f} GiB memory |",
        f"| Python | {info['python']} |",
        *[f"| {name} | {v} |" for name, v in info["versions"].items()], "",
        "## Chapters", "",
        "A chapter is re-run when its key changed (its source, the code it imports, the profile, the seed, "
        "the lock, or an earlier chapter); otherwise its last execution is reused.", "",
        "| chapter | this build | started (UTC) | ended (UTC) | minutes |", "| --- | --- | --- | --- | ---: |",
    ]
    for c in info["chapters"]:
        when = "re-run" if c["reran"] else "reused from the cache"
        start, end = (c[k][:19].replace("T", " ") if c[k] else "-" for k in ("start", "end"))
        lines.append(f"| {c['stage']} | {when} | {start} | {end} | {_minutes(c['seconds'])} |")
    total = sum(c["seconds"] or 0 for c in info["chapters"])
    lines += ["", f"The chapters' executions add up to {total / 60:.1f} minutes.", ""]
    return "\n".join(lines)
