"""The reader test says when its browser checks did not run, and how to make them run."""
from test_reader import CHROMIUM, HTML


def pytest_terminal_summary(terminalreporter):
    skipped = len(terminalreporter.stats.get("skipped", []))
    if not skipped:
        return
    if CHROMIUM is None:
        why = "Chromium is not installed; install it with `apt-get install chromium` (as .ci/run does)"
    elif not HTML.exists():
        why = "the book is not built; build it with `make html`"
    else:
        why = "see the skip reasons above"
    terminalreporter.write_line(f"reader: {skipped} checks of the built book did NOT run: {why}.", yellow=True, bold=True)
