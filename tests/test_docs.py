"""The Examples sections of the public API run as written (numpydoc, as python-control does)."""
import doctest

import pytest

from lfpid import api, controller, gains, profile, response, robots, seeds, settings


@pytest.mark.parametrize("module", [api, controller, gains, profile, response, robots, seeds, settings],
                         ids=lambda m: m.__name__)
def test_docstring_examples_run(module):
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def test_the_readme_layout_names_every_module_of_both_wings():
    import re
    from pathlib import Path

    from lfpid.cache import module_names
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    method, wing = readme.split("`lfpid/` holds two wings", 1)[1].split("`lfpid/book/`, the book's wing", 1)
    named = lambda text: set(re.findall(r"^\| (`[\w.`, ]+`) \|", text, flags=re.M))  # noqa: E731
    flat = lambda cells: {n.strip(" `") for c in cells for n in c.split(",")}        # noqa: E731
    modules = {m for m in module_names() if not m.startswith("__") and m not in ("book", "book.__main__")}
    assert flat(named(method)) == {m for m in modules if "." not in m}
    assert {f"book.{n}" for n in flat(named(wing))} == {m for m in modules if m.startswith("book.")}
    import ast

    from lfpid.cache import module_file
    undocumented = [m for m in modules if not ast.get_docstring(ast.parse(module_file(m).read_text()))]
    assert undocumented == []                       # the table's line and the module's docstring say its job


def test_notebooks_only_narrate_no_function_is_defined_in_a_chapter_and_plumbing_is_folded():
    """A chapter calls tested library functions: it defines none; its imports sit in a cell whose
    source the book folds away (`hide-input`)."""
    import ast
    import re
    from pathlib import Path
    for path in sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.py")):
        cells = re.split(r"^(# %%.*)$", path.read_text(), flags=re.M)[1:]
        for head, body in zip(cells[::2], cells[1::2]):
            if "[markdown]" in head:
                continue
            tree = ast.parse(body)
            defined = [n.name for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))]
            assert not defined, f"{path.name} defines {defined}"
            if any(isinstance(n, (ast.Import, ast.ImportFrom)) for n in tree.body):
                assert "hide-input" in head, f"{path.name}: an import cell is not folded"
