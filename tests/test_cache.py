"""lfpid.cache: the import graph behind the code keys, the keys themselves, and the atomic store."""
import json
import shutil
import textwrap

import pytest

import lfpid.cache as cache
from lfpid.cache import closure, code_key, content_key, import_graph, imported_modules, load_fresh, store

#: The most lines a module of the package may have (one module per responsibility).
MAX_LINES = 400


def test_imported_modules_finds_relative_absolute_and_function_local_imports():
    source = textwrap.dedent('''
        """A module of the package."""
        import os
        import numpy as np
        from . import seeds, bullet
        from .controller import Theta
        from lfpid.robots import load_robot
        from lfpid import metrics as m
        import lfpid.simulation
        import lfpid.scenarios as sc
        from ..elsewhere import thing          # not a module of lfpid
        from lfpid.no_such_module import x     # no such file in the package
        from numpy.random import default_rng


        def later():
            from .ppo import train_ppo
            import lfpid.baselines
            return train_ppo


        class Holder:
            def method(self):
                from lfpid.labelling import label_dataset
                return label_dataset
        ''')
    assert imported_modules(source) == {"seeds", "bullet", "controller", "robots", "metrics", "simulation",
                                        "scenarios", "ppo", "baselines", "labelling"}
    # a module's own name is not one of its imports
    assert imported_modules(source, "controller") == {"seeds", "bullet", "robots", "metrics", "simulation",
                                                      "scenarios", "ppo", "baselines", "labelling"}
    assert imported_modules("import lfpid\nimport numpy\n") == set()


def test_imports_for_type_hints_only_are_not_dependencies():
    source = ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .robots import Robot\n"
              "else:\n    from .seeds import zoo\nfrom .errors import LfpidError\n")
    assert imported_modules(source) == {"seeds", "errors"}


def test_closure_of_labelling_reaches_the_simulation_but_not_ppo():
    lab = closure("labelling")
    assert {"labelling", "bullet", "simulation", "controller"} <= set(lab)
    assert "ppo" not in lab
    assert lab == sorted(lab)
    with pytest.raises(KeyError, match="no module"):
        closure("no_such_module")


def test_closure_of_ppo_reaches_the_environment_and_the_simulation():
    assert {"ppo", "adapt_env", "simulation", "bullet"} <= set(closure("ppo"))


def _cycle(graph: dict[str, frozenset[str]]) -> list[str] | None:
    """A cycle of `graph` as a list of modules (first == last), or None: depth-first search with
    the three colours (unseen, on the current path, finished)."""
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        path.append(m)
        for nxt in sorted(graph.get(m, ())):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt):], nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (found := visit(m)):
            return found
    return None


def test_the_cycle_check_finds_a_cycle_when_there_is_one():
    assert _cycle({"a": frozenset({"b"}), "b": frozenset({"c"}), "c": frozenset({"a"})}) == ["a", "b", "c", "a"]
    assert _cycle({"a": frozenset({"b", "c"}), "b": frozenset({"c"}), "c": frozenset()}) is None
    assert _cycle({"a": frozenset({"a"})}) == ["a", "a"]


def test_the_import_graph_of_lfpid_has_no_cycle():
    graph = import_graph()
    assert {"cache", "controller", "labelling", "ppo", "robustness"} <= set(graph)
    assert all(deps <= set(graph) for deps in graph.values())     # edges only between package modules
    assert _cycle(graph) is None


def test_no_module_of_lfpid_has_more_than_400_lines():
    lines = {m: len(cache.module_file(m).read_text().splitlines()) for m in cache.module_names()}
    assert len(lines) > 20
    assert {name: n for name, n in lines.items() if n > MAX_LINES} == {}


@pytest.fixture
def package_copy(tmp_path, monkeypatch):
    """The package's sources and data files copied to tmp_path, and lfpid.cache pointed there."""
    src = cache.PACKAGE_DIR
    dst = tmp_path / "lfpid"
    dst.mkdir()
    dst.rmdir()
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "data", "profiles"))
    cache.import_graph.cache_clear()
    monkeypatch.setattr(cache, "PACKAGE_DIR", dst)
    yield dst
    cache.import_graph.cache_clear()       # the next import_graph() reads the real package again


def _edit(path):
    path.write_text(path.read_text() + "\n# an edit\n")


def test_code_key_follows_the_source_of_the_modules_a_stage_reaches(package_copy):
    stages = ("labelling", "ppo", "robustness", "profile", "book.claims")
    before = {s: code_key(s) for s in stages}
    assert before == {s: code_key(s) for s in stages}                 # a key is a function of the files

    _edit(package_copy / "ppo.py")                                    # ppo is not in labelling's closure
    after_ppo = {s: code_key(s) for s in stages}
    assert after_ppo["labelling"] == before["labelling"]
    assert after_ppo["robustness"] == before["robustness"]            # the sweep loads SB3, not lfpid.ppo
    assert after_ppo["profile"] == before["profile"]
    assert after_ppo["ppo"] != before["ppo"]

    _edit(package_copy / "bullet.py")                                 # every simulating stage reaches bullet
    after_bullet = {s: code_key(s) for s in stages}
    for s in ("labelling", "ppo", "robustness"):
        assert after_bullet[s] != after_ppo[s], s
    assert after_bullet["profile"] == after_ppo["profile"]             # a profile reaches no simulation

    _edit(package_copy / "book" / "paper_claims.yaml")
    after_data = {s: code_key(s) for s in stages}
    assert after_data["book.claims"] != after_bullet["book.claims"]             # a module's data file is hashed with it
    assert all(after_data[s] == after_bullet[s] for s in ("labelling", "ppo", "robustness", "profile"))


def test_a_new_import_extends_the_closure(package_copy):
    cache.import_graph.cache_clear()
    assert "simulation" not in closure("seeds")
    path = package_copy / "seeds.py"
    before = code_key("seeds")
    path.write_text(path.read_text() + "\n\ndef _later():\n    from . import simulation\n    return simulation\n")
    cache.import_graph.cache_clear()
    assert {"simulation", "controller", "bullet"} <= set(closure("seeds"))
    assert code_key("seeds") != before


def test_content_key_distinguishes_parts_and_their_boundaries():
    assert content_key(1, "a", b"x") == content_key(1, "a", b"x")
    assert content_key(1, "a") != content_key("a", 1)
    assert content_key(b"ab", b"c") != content_key(b"a", b"bc")       # each part hashed on its own
    assert content_key((1, 2)) != content_key([1, 2])


def test_load_fresh_returns_the_record_only_when_key_and_needed_files_match(tmp_path):
    path = tmp_path / "sub" / "rec.json"
    assert load_fresh(path, "k") is None                               # missing
    rec = store(path, {"value": 1.5, "items": [1, 2]}, "k")
    assert rec == {"value": 1.5, "items": [1, 2], "key": "k"}
    assert load_fresh(path, "k") == rec
    assert load_fresh(path, "other") is None                           # stale: another key
    needed = tmp_path / "model.zip"
    assert load_fresh(path, "k", needed) is None                       # a needed file is missing
    needed.write_bytes(b"zip")
    assert load_fresh(path, "k", needed) == rec
    assert load_fresh(path, "k", needed, tmp_path / "absent") is None

    for corrupt in ("", "{", '{"key": "k"', "\xff\xfe".encode("latin-1")):
        (path.write_bytes if isinstance(corrupt, bytes) else path.write_text)(corrupt)
        assert load_fresh(path, "k") is None, corrupt
    path.write_text(json.dumps(["k"]))                                 # valid JSON, but no record
    assert load_fresh(path, "k") is None
    path.write_text(json.dumps({"value": 1}))                          # a record without a key
    assert load_fresh(path, "k") is None


def test_store_is_atomic_and_leaves_no_temporary_files(tmp_path):
    path = tmp_path / "rec.json"
    record = {"a": 1, "nan": float("nan")}
    out = store(path, record, "k1")
    assert record == {"a": 1, "nan": record["nan"]}                    # the caller's dict is not changed
    assert out["key"] == "k1" and json.loads(path.read_text()) == {"a": 1, "nan": None, "key": "k1"}
    store(path, {"a": 2}, "k2")                                        # overwriting in place
    assert load_fresh(path, "k2") == {"a": 2, "key": "k2"}
    with pytest.raises(TypeError):                                     # cannot be serialised half-way...
        store(path, {"a": 3, "bad": object()}, "k3")
    assert load_fresh(path, "k2") == {"a": 2, "key": "k2"}             # ...so the old record stands
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec.json"]  # and no temporary file is left


def test_per_file_loads_once_until_the_file_changes(tmp_path):
    import os
    calls = []

    @cache.per_file()
    def load(path):
        calls.append(path)
        return open(path).read()
    f = tmp_path / "a.txt"
    f.write_text("one")
    assert load(f) == load(str(f)) == "one" and len(calls) == 1     # a Path and its string: one file
    f.write_text("three")                                            # another size: read again
    assert load(f) == "three" and len(calls) == 2
    st = f.stat()
    f.write_text("four!")                                            # same size, new mtime: read again
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    assert load(f) == "four!" and len(calls) == 3
    with pytest.raises(FileNotFoundError):
        load(tmp_path / "missing.txt")


def test_imports_inside_a_subpackage_resolve_from_its_package():
    source = textwrap.dedent('''
        from . import rules
        from .measured import x
        from ..robots import load_robot
        from .. import seeds
        from ...outside import y              # above lfpid: not a module of it
        import lfpid.book.costs
        ''')
    assert imported_modules(source, "book.claims") == {"book", "book.rules", "book.measured", "robots", "seeds",
                                                       "book.costs"}
    notebook = "from lfpid.book import plots\nfrom lfpid.book.chapter import Chapter\nfrom lfpid import robots\n"
    assert imported_modules(notebook) == {"book", "book.plots", "book.chapter", "robots"}
    assert imported_modules("from .rules import A\n", "book") == {"book.rules"}   # the package's own __init__


def test_an_edit_in_a_subpackage_module_changes_the_key_of_every_chapter_that_reaches_it(package_copy):
    ledger = "from lfpid.book.ledger import ledger\n"         # chapter 10's import: ledger reaches rules
    figure = "from lfpid.book import plots\n"
    before = {n: code_key(*imported_modules(src)) for n, src in (("ledger", ledger), ("figure", figure))}
    assert "book.rules" in closure(*imported_modules(ledger))
    _edit(package_copy / "book" / "rules.py")
    cache.import_graph.cache_clear()
    after = {n: code_key(*imported_modules(src)) for n, src in (("ledger", ledger), ("figure", figure))}
    assert after["ledger"] != before["ledger"] and after["figure"] == before["figure"]
    _edit(package_copy / "controller.py")                             # the method module plots draws from
    cache.import_graph.cache_clear()
    assert code_key(*imported_modules(figure)) != after["figure"]


def test_the_two_wings_import_one_way_only_from_the_book_into_the_method():
    graph = import_graph()
    wing = {m for m in graph if m == "book" or m.startswith("book.")}
    assert {"book.claims", "book.rules", "book.runner", "book.plots"} <= wing
    assert {m: sorted(graph[m] & wing) for m in graph if m not in wing and graph[m] & wing} == {}
    assert any(graph[m] - wing for m in wing)                          # the book does read the method
