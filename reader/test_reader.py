"""The built book read as a reader would: every chapter page in headless Chromium.

Run after `make html` (`make reader`): each page of the table of contents is opened in Debian's
Chromium with the network cut off, as a reader on a train would; after the load event a script
records, for every image, whether it decoded (naturalWidth > 0), and Chromium dumps the resulting
DOM. Then: the page exists, every image is displayed and has alt text, no code cell and no shown
output (a table) scrolls sideways in a laptop's window, no output cell holds an error, every page
with math shows it typeset by the MathJax served with the book (no raw TeX left in the prose),
no page holds a control character or a path of the machine that built it, every chapter links
to the provenance page, and every internal link leads to an existing page and anchor.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
HTML = ROOT / "_build" / "html"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
#: Any host name fails to resolve: nothing can come from the network, only from the book's files.
OFFLINE = "--host-resolver-rules=MAP * ~NOTFOUND"
CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")
PROBE = ("<script>window.addEventListener('load', () => {document.querySelectorAll('img').forEach("
         "i => i.setAttribute('data-decoded', i.complete && i.naturalWidth > 0 ? 'yes' : 'no'));"
         "document.querySelectorAll('div.cell pre').forEach("
         "p => p.setAttribute('data-scrolls', p.scrollWidth > p.clientWidth + 1 ? 'yes' : 'no'));"
         "document.querySelectorAll('div.cell_output div.output').forEach(d => d.setAttribute('data-scrolls', "
         "d.checkVisibility() && d.scrollWidth > d.clientWidth + 1 ? 'yes' : 'no'));});</script>")
#: A laptop's window: the width at which no code cell and no shown output may scroll sideways.
WINDOW = "--window-size=1280,2000"


def pages() -> list[str]:
    toc = yaml.safe_load((ROOT / "book" / "_toc.yml").read_text())
    return [toc["root"]] + [c["file"] for c in toc["chapters"]]


class Page(HTMLParser):
    """Images, ids, links, error outputs, typeset formulas and text of one HTML document; `prose` is
    the text outside code, scripts and styles."""

    CODE = frozenset({"pre", "code", "script", "style"})

    def __init__(self):
        super().__init__()
        self.images, self.ids, self.links, self.errors, self.typeset = [], set(), [], 0, 0
        self.math, self.text, self.prose, self.depth, self.scrolling, self.wide = 0, [], [], 0, 0, 0

    def handle_endtag(self, tag):
        if tag in self.CODE:
            self.depth = max(0, self.depth - 1)

    def handle_data(self, data):
        self.text.append(data)
        if not self.depth:
            self.prose.append(data)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag in self.CODE:
            self.depth += 1
        if tag == "mjx-container":
            self.typeset += 1
        if "math" in (a.get("class") or "").split():
            self.math += 1
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "img":
            self.images.append(a)
        if tag == "pre" and a.get("data-scrolls") == "yes":
            self.scrolling += 1
        if tag == "div" and a.get("data-scrolls") == "yes":
            self.wide += 1
        if tag == "a" and a.get("href"):
            self.links.append(a["href"])
        cls = a.get("class") or ""
        if "traceback" in cls.split() or ("error" in cls.split() and "output" in cls.split()):
            self.errors += 1


def parse(text: str) -> Page:
    p = Page()
    p.feed(text)
    return p


def rendered(page: Path, tmp: Path) -> str:
    """The page's DOM after loading in headless Chromium, images marked decoded or not."""
    probe = page.with_name(f".reader-{page.name}")
    probe.write_text(page.read_text().replace("</body>", PROBE + "</body>"))
    try:
        out = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", f"--user-data-dir={tmp}", OFFLINE,
                              WINDOW, "--allow-file-access-from-files", "--virtual-time-budget=10000", "--dump-dom",
                              probe.as_uri()], capture_output=True, text=True, timeout=120)
    finally:
        probe.unlink()
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (.ci/run installs it)")
@pytest.mark.skipif(not HTML.exists(), reason="the book is not built (make html)")
@pytest.mark.parametrize("doc", pages())
def test_page_loads_with_every_figure_and_no_error_output(doc, tmp_path):
    page = HTML / f"{doc}.html"
    assert page.is_file(), f"{doc} is in the table of contents but was not built"
    dom = parse(rendered(page, tmp_path))
    assert dom.errors == 0, f"{doc}: {dom.errors} error output cells"
    broken = [i.get("src") for i in dom.images if i.get("data-decoded") != "yes"]
    assert not broken, f"{doc}: images not displayed: {broken}"
    blind = [i.get("src") for i in dom.images if not i.get("alt") or i.get("alt") == i.get("src")]
    assert not blind, f"{doc}: figures without alt text: {blind}"
    assert dom.scrolling == 0, f"{doc}: {dom.scrolling} code cells scroll sideways"
    assert dom.wide == 0, f"{doc}: {dom.wide} shown outputs (tables) scroll sideways"
    if doc.startswith("book/executed/"):
        assert re.search(r"Built with profile", page.read_text()), f"{doc} has no profile/seed banner"
        assert "../provenance.html" in dom.links, f"{doc}: its banner does not link the provenance page"
    source = parse(page.read_text())
    if source.math:
        assert dom.typeset >= source.math, f"{doc}: {source.math} formulas, {dom.typeset} typeset offline"
    prose = "".join(dom.prose)
    for raw in ("\\(", "\\[", "$$"):
        assert raw not in prose, f"{doc}: raw TeX {raw!r} in the text: ...{prose[max(0, prose.find(raw) - 60):][:120]}..."


@pytest.mark.skipif(not HTML.exists(), reason="the book is not built (make html)")
@pytest.mark.parametrize("doc", pages())
def test_no_control_character_or_machine_path(doc):
    html = (HTML / f"{doc}.html").read_text()
    text = "".join(parse(html).text)
    found = CONTROL.search(text)
    assert found is None, f"{doc}: control character {found.group()!r} in ...{text[max(0, found.start() - 40):][:80]!r}"
    for path in {str(ROOT), str(Path.home()), sys.prefix}:
        assert path not in html, f"{doc}: the build machine's path {path} in ...{html[max(0, html.find(path) - 60):][:160]}"


@pytest.mark.skipif(not HTML.exists(), reason="the book is not built (make html)")
@pytest.mark.parametrize("doc", pages())
def test_internal_links_resolve(doc):
    page = HTML / f"{doc}.html"
    links = parse(page.read_text()).links
    cache: dict[Path, set[str]] = {}
    for href in links:
        parts = urlsplit(href)
        if parts.scheme or parts.netloc or href.startswith("mailto:"):
            continue
        target = page if not parts.path else (page.parent / unquote(parts.path)).resolve()
        if target.is_dir():
            target = target / "index.html"
        assert target.exists(), f"{doc}: link {href} leads nowhere"
        if parts.fragment and target.suffix == ".html":
            ids = cache.setdefault(target, parse(target.read_text()).ids)
            assert unquote(parts.fragment) in ids, f"{doc}: link {href} has no anchor {parts.fragment}"


@pytest.mark.skipif(not HTML.exists(), reason="the book is not built (make html)")
def test_the_page_across_seeds_shows_every_seeds_ledger():
    """Every seed with a ledger of the published profile has its ledger on the page (a caption
    "Seed N" per seed), and the page counts them."""
    import json
    nb = json.loads((ROOT / "book" / "executed" / "12_across_seeds.ipynb").read_text())
    params = nb["metadata"]["papermill"]["parameters"]
    seeds = sorted(int(p.parent.parent.name[5:]) for p in
                   (ROOT / params["artifacts"] / params["profile"]).glob("seed-*/claims/claims.json"))
    text = "".join(parse((HTML / "book" / "executed" / "12_across_seeds.html").read_text()).text)
    assert seeds, "no seed's ledger was built"
    for s in seeds:
        assert f"Seed {s}" in text, f"the ledger of seed {s} is not on the page"
    assert f"The ledgers of {len(seeds)} pipeline seeds" in text
