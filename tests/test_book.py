import hashlib
import io
import json
import re
from pathlib import Path

import pytest

from lfpid.book.provenance import PACKAGES
from lfpid.book.runner import ProgressBars, run_book

NOTEBOOK = '''# %% tags=["parameters"]
profile = "smoke"
seed = 0
artifacts = "artifacts"

# %%
print("seed is", seed)
{extra}
'''

#: Every control character but TAB, LF and CR.
CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")
REPO = Path(__file__).resolve().parents[1]


def _root(tmp_path, extra=""):
    (tmp_path / "notebooks").mkdir(exist_ok=True)
    (tmp_path / "notebooks" / "01_demo.py").write_text(NOTEBOOK.format(extra=extra))
    return tmp_path


def test_runs_once_then_skips_until_something_changes(tmp_path):
    root = _root(tmp_path)
    assert run_book("smoke", 3, root=root) == ["01_demo"]
    assert (root / "book" / "executed" / "01_demo.ipynb").exists()
    assert "seed is 3" in (root / "book" / "executed" / "01_demo.ipynb").read_text()
    assert run_book("smoke", 3, root=root) == []                 # nothing changed
    assert run_book("smoke", 4, root=root) == ["01_demo"]        # another seed
    _root(tmp_path, extra="x = 1")
    assert run_book("smoke", 4, root=root) == ["01_demo"]        # the notebook changed


def test_a_renamed_chapter_leaves_no_stale_page(tmp_path):
    root = _root(tmp_path)
    run_book("smoke", 0, root=root)
    (root / "notebooks" / "01_demo.py").rename(root / "notebooks" / "02_demo.py")
    assert run_book("smoke", 0, root=root) == ["02_demo"]
    assert sorted(p.name for p in (root / "book" / "executed").glob("*.ipynb")) == ["02_demo.ipynb"]
    assert list(json.loads((root / "artifacts" / "smoke" / "seed-0" / "timings.json").read_text())) == ["02_demo"]


def test_a_failing_notebook_fails_the_build(tmp_path):
    root = _root(tmp_path, extra="raise RuntimeError('boom')")
    with pytest.raises(SystemExit, match=r"01_demo failed.*boom"):
        run_book("smoke", 0, root=root)
    assert not (root / "book" / "executed" / "01_demo.ipynb").exists()


def test_interval_text_and_styled_tables():
    import pandas as pd

    from lfpid.book.chapter import interval_text, styled
    assert interval_text([0.1234, 2.5]) == "95 % interval [0.12, 2.50]"
    assert interval_text([1, 2], digits=1, unit=" %", label="") == "[1.0 %, 2.0 %]"
    assert interval_text([float("nan"), 1.0]) == "too few values for an interval"
    html = styled(pd.DataFrame({"MAE": [0.12345], "divergence rate": [0.25], "episodes": [4.0]})).to_html()
    assert "0.123" in html and "25%" in html and ">4<" in html


def test_the_banner_states_a_stages_sizes_in_words_and_none_where_it_has_none(tmp_path, monkeypatch):
    import IPython.display

    from lfpid.book.chapter import Chapter, sizes_text
    from lfpid.profile import Budget, Labelling
    assert sizes_text(Labelling(budget=Budget(population=6, generations=2, polish_evals=8, steps=480), workers=2,
                                checks=1, perturbations=4)) == \
        "budget (population 6, generations 2, polish evals 8, steps 480); workers 2; checks 1; perturbations 4"
    shown = []
    monkeypatch.setattr(IPython.display, "display", lambda md, **k: shown.append(md.data))
    Chapter("08_ablations", "smoke", 0, str(tmp_path)).banner()
    Chapter("02_synthesis", "smoke", 0, str(tmp_path)).banner()
    assert "sizes" not in shown[0] and "None" not in shown[0]
    assert "its sizes: robots franka, kuka, laikago; count 2" in shown[1]


def test_the_executed_notebook_shows_reusable_parameters_and_no_machine_path(tmp_path):
    root = _root(tmp_path)
    run_book("smoke", 2, root=root, artifacts=tmp_path / "art")
    text = (root / "book" / "executed" / "01_demo.ipynb").read_text()
    nb = json.loads(text)
    injected = [c for c in nb["cells"] if "injected-parameters" in c["metadata"]["tags"]]
    own = [c for c in nb["cells"] if "parameters" in c["metadata"]["tags"]]
    assert "".join(injected[0]["source"]).splitlines()[1:] == ["profile = 'smoke'", "seed = 2", "artifacts = 'art'"]
    assert "remove-cell" in own[0]["metadata"]["tags"] and "remove-cell" not in injected[0]["metadata"]["tags"]
    assert str(tmp_path) not in text


def test_the_provenance_page_is_written_from_the_build(tmp_path):
    root = _root(tmp_path)
    (root / "environment.lock").write_text("numpy==2.0\n")
    run_book("smoke", 0, root=root)
    first = (root / "book" / "provenance.md").read_text()
    assert "| 01_demo | re-run |" in first and "not a git checkout" in first
    assert hashlib.sha256(b"numpy==2.0\n").hexdigest() in first and "`smoke`, `0`" in first
    assert all(f"| {name} |" in first for name in PACKAGES)
    run_book("smoke", 0, root=root)
    assert "| 01_demo | reused from the cache |" in (root / "book" / "provenance.md").read_text()


def test_only_progress_bars_reach_the_build_log():
    sink = io.StringIO()
    bars = ProgressBars("03_labelling", sink)
    bars.write("UserWarning: something noisy\n")
    bars.write("\rlabel:  40%|####      | 20/50 [00:10<00:15,  2.0it/s]")
    bars.write("\rlabel:  40%|####      | 20/50 [00:11<00:16,  1.9it/s]")       # a redraw: no new line
    assert sink.getvalue() == "[book] 03_labelling: label:  40%|####      | 20/50 [00:10<00:15,  2.0it/s]\n"


@pytest.mark.parametrize("source", sorted([*REPO.glob("book/*.md"), *REPO.glob("notebooks/*.py"), REPO / "_config.yml",
                                           REPO / "README.md"]), ids=lambda p: p.name)
def test_book_sources_hold_no_control_character(source):
    found = CONTROL.search(source.read_text())
    assert found is None, f"{source.name}: {found.group()!r} at offset {found.start()}"


@pytest.mark.parametrize("source", sorted(REPO.glob("notebooks/*.py")), ids=lambda p: p.name)
def test_no_heading_or_glued_prose_is_left_inside_a_code_cell(source):
    """A markdown cell whose `# %% [markdown]` marker is lost joins the code cell above as comments:
    its heading and prose vanish from the page without an error."""
    import jupytext
    for cell in jupytext.read(source).cells:
        if cell.cell_type == "code":
            lost = [line for line in cell.source.splitlines() if re.match(r"# (#+ |.*\{glue:|.*\{doc\})", line)]
            assert not lost, f"{source.name}: markdown inside a code cell: {lost[0]!r}"


def test_seeds_build_each_seed_and_publish_the_first_last(tmp_path):
    from lfpid.book.runner import run_seeds
    root = _root(tmp_path)
    ran = run_seeds("smoke", [5, 6], root=root, artifacts=root / "artifacts")
    assert list(ran) == [6, 5] and ran == {6: ["01_demo"], 5: ["01_demo"]}
    assert "seed is 5" in (root / "book" / "executed" / "01_demo.ipynb").read_text()
    assert "seed is 6" in (root / ".build" / "seeds" / "smoke" / "seed-6" / "01_demo.ipynb").read_text()
    for s in (5, 6):
        assert json.loads((root / "artifacts" / "smoke" / f"seed-{s}" / "build.json").read_text())["ran"] == ["01_demo"]
    assert run_seeds("smoke", [5, 6], root=root, artifacts=root / "artifacts") == {6: [], 5: []}   # resumed
    with pytest.raises(Exception, match="distinct seeds"):
        run_seeds("smoke", [5, 5], root=root)


def test_the_page_across_seeds_re_runs_when_any_seeds_ledger_changes(tmp_path):
    from lfpid.artifacts import write_json
    from lfpid.book.runner import ACROSS_SEEDS
    root = _root(tmp_path)
    (root / "notebooks" / f"{ACROSS_SEEDS}.py").write_text(NOTEBOOK.format(extra=""))
    art = root / "artifacts"
    assert run_book("smoke", 0, root=root, artifacts=art) == ["01_demo", ACROSS_SEEDS]
    assert run_book("smoke", 0, root=root, artifacts=art) == []
    write_json(art / "smoke" / "seed-7" / "claims" / "claims.json", [])          # another seed's ledger appears
    assert run_book("smoke", 0, root=root, artifacts=art) == [ACROSS_SEEDS]
