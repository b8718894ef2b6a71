"""The reproducibility layer: content keys of cached results and their atomic store / fresh load.

A cached result (a label, a PPO run, a sweep cell, a book chapter) is reused only when its key
matches. A key hashes what the result depends on: its inputs (`content_key`) and the source of
every lfpid module the computation can reach (`code_key`). The module set is derived from the
import graph of the package, function-local imports included, so a change to any module a
stage imports, directly or not, invalidates that stage's results and nothing else's.
"""
from __future__ import annotations

import ast
import functools
import hashlib
import os
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any, TypeVar

from .artifacts import read_json, write_json

T = TypeVar("T")
PACKAGE_DIR = Path(__file__).resolve().parent
#: Data files a module reads, hashed with its source.
MODULE_DATA: dict[str, tuple[str, ...]] = {"book.claims": ("paper_claims.yaml",)}


def per_file(path_of: Callable[[str], str | os.PathLike] = os.fspath, maxsize: int = 8):
    """Memoise a loader of one file per process (a worker that runs many units of one robot or
    policy loads it once), keyed by its argument and the file's size and modification time, so
    that a rewritten file is read again. `path_of` maps the argument to the file (default: it is
    the path)."""
    def wrap(load: Callable[[Any], T]) -> Callable[[Any], T]:
        @functools.lru_cache(maxsize=maxsize)
        def cached(arg, size: int, mtime_ns: int) -> T:
            return load(arg)

        @functools.wraps(load)
        def get(arg) -> T:
            st = os.stat(path_of(arg))
            return cached(os.fspath(arg) if isinstance(arg, os.PathLike) else arg, st.st_size, st.st_mtime_ns)
        get.cache_clear = cached.cache_clear
        return get
    return wrap


def module_file(module: str) -> Path | None:
    """The source of an lfpid module named relative to the package ("robots", "book.claims"; a
    subpackage by its `__init__.py`), or None when there is none."""
    base = PACKAGE_DIR.joinpath(*module.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def imported_modules(source: str, name: str = "") -> set[str]:
    """The lfpid modules a Python source (the module `name` of the package, or a notebook) imports,
    anywhere in it, other than itself, named relative to the package ("robots", "book.claims").
    Relative imports are resolved from `name`'s package. Importing a module of a subpackage also
    runs the subpackage's `__init__`, which is then an import too. Imports under
    `if TYPE_CHECKING:` are for type hints only: no computation reaches them."""
    own = module_file(name) if name else None
    package = name.split(".") if own is not None and own.name == "__init__.py" else name.split(".")[:-1] if name else []
    out: set[str] = set()
    for node in _runtime_nodes(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            if node.level:                                        # from .x import y, from ..x import y
                if node.level - 1 > len(package):
                    continue                                      # above the package: not lfpid
                parts = package[:len(package) - node.level + 1] + (node.module.split(".") if node.module else [])
            elif node.module and node.module.split(".")[0] == "lfpid":
                parts = node.module.split(".")[1:]                # from lfpid.x import y, from lfpid import x
            else:
                continue
            target = ".".join(parts)
            for alias in node.names:                              # a name may be a module itself
                sub = f"{target}.{alias.name}" if target else alias.name
                out.add(sub if module_file(sub) else target)
        elif isinstance(node, ast.Import):
            out.update(".".join(a.name.split(".")[1:]) for a in node.names if a.name.split(".")[0] == "lfpid")
    with_packages = {".".join(m.split(".")[:k]) for m in out if m for k in range(1, m.count(".") + 2)}
    return {m for m in with_packages if module_file(m) is not None and m != name}


def _runtime_nodes(tree: ast.AST):
    """Every node of `tree` except those inside an `if TYPE_CHECKING:` block."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            stack.extend(node.orelse)
            continue
        stack.extend(ast.iter_child_nodes(node))


def module_names() -> list[str]:
    """Every module of the package, subpackages included, by its name relative to the package
    (the top level's own `__init__` and `__main__` by their stems)."""
    names = []
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        parts = path.relative_to(PACKAGE_DIR).with_suffix("").parts
        if "__pycache__" in parts:
            continue
        if len(parts) > 1 and parts[-1] == "__init__":
            parts = parts[:-1]
        names.append(".".join(parts))
    return names


@cache
def import_graph() -> dict[str, frozenset[str]]:
    """Module -> the lfpid modules it imports, for every module of the package."""
    return {m: frozenset(imported_modules(module_file(m).read_text(), m)) for m in module_names()}


def closure(*modules: str) -> list[str]:
    """`modules` and every lfpid module they import, directly or not, sorted."""
    graph = import_graph()
    seen: set[str] = set()
    todo = list(modules)
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        if m not in graph:
            raise KeyError(f"lfpid has no module {m!r}")
        seen.add(m)
        todo.extend(graph[m])
    return sorted(seen)


def code_key(*modules: str) -> str:
    """Hash of the source (and data files, beside the module) of `modules` and everything they import."""
    h = hashlib.sha256()
    for m in closure(*modules):
        path = module_file(m)
        h.update(m.encode() + b"\0" + path.read_bytes())
        for data in MODULE_DATA.get(m, ()):
            h.update((path.parent / data).read_bytes())
    return h.hexdigest()


def content_key(*parts: Any) -> str:
    """Hash of `parts`: bytes as they are, anything else by its repr (dicts of plain values,
    tuples, numbers: reprs that are stable across runs)."""
    h = hashlib.sha256()
    for p in parts:
        b = p if isinstance(p, bytes) else repr(p).encode()
        h.update(hashlib.sha256(b).digest())
    return h.hexdigest()


def file_bytes(path: str | os.PathLike) -> bytes:
    """A file's bytes for a key (a URDF, a policy), or its name when it is no file."""
    return Path(path).read_bytes() if os.path.isfile(path) else str(path).encode()


def load_fresh(path: str | os.PathLike, key: str, *needs: str | os.PathLike) -> dict | None:
    """The record at `path` if it was stored with `key`, every file in `needs` exists, and every
    file the record lists (`store`'s `files`) still has the sha256 it was stored with; else None
    (missing, corrupt, stale, incomplete or damaged: then the result is recomputed)."""
    try:
        rec = read_json(path)
    except (FileNotFoundError, ValueError):
        return None
    if not isinstance(rec, dict) or rec.get("key") != key or not all(Path(p).is_file() for p in needs):
        return None
    folder = Path(path).parent
    for name, digest in (rec.get("files") or {}).items():
        if _sha256(folder / name) != digest:
            return None
    return rec


def store(path: str | os.PathLike, record: dict, key: str, files: list[str | os.PathLike] = ()) -> dict:
    """Write `record` with its `key` atomically, and the sha256 of each of `files` (the unit's
    other outputs, written before it) by their path relative to the record's folder, so that
    `load_fresh` recognises a damaged one; returns the record as stored."""
    folder = Path(path).parent.resolve()
    sums = {os.path.relpath(Path(f).resolve(), folder): _sha256(f) for f in files}
    rec = {**record, "key": key, **({"files": sums} if sums else {})}
    write_json(path, rec)
    return rec


def _sha256(path: str | os.PathLike) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None
