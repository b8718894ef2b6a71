import pytest

from lfpid.book import run_book

NOTEBOOK = '''# %% tags=["parameters"]
profile = "smoke"
seed = 0
artifacts = "artifacts"

# %%
print("seed is", seed)
{extra}
'''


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


def test_a_failing_notebook_fails_the_build(tmp_path):
    root = _root(tmp_path, extra="raise RuntimeError('boom')")
    with pytest.raises(SystemExit, match=r"01_demo failed.*boom"):
        run_book("smoke", 0, root=root)
    assert not (root / "book" / "executed" / "01_demo.ipynb").exists()


def test_interval_text_and_styled_tables():
    import pandas as pd

    from lfpid.chapter import interval_text, styled
    assert interval_text([0.1234, 2.5]) == "95 % interval [0.12, 2.50]"
    assert interval_text([1, 2], digits=1, unit=" %", label="") == "[1.0 %, 2.0 %]"
    assert interval_text([float("nan"), 1.0]) == "too few values for an interval"
    html = styled(pd.DataFrame({"MAE": [0.12345], "divergence rate": [0.25], "episodes": [4.0]})).to_html()
    assert "0.123" in html and "25%" in html and ">4<" in html
