"""The built book read as a reader would: every chapter page in headless Chromium.

Run after `make html` (`make reader`): each page of the table of contents is opened in Debian's
Chromium; after the load event a script records, for every image, whether it decoded
(naturalWidth > 0), and Chromium dumps the resulting DOM. Then: the page exists, every image is
displayed, no output cell holds an error, and every internal link leads to an existing page and
anchor.
"""
from __future__ import annotations

import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
HTML = ROOT / "_build" / "html"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
PROBE = ("<script>window.addEventListener('load', () => document.querySelectorAll('img').forEach("
         "i => i.setAttribute('data-decoded', i.complete && i.naturalWidth > 0 ? 'yes' : 'no')));</script>")


def pages() -> list[str]:
    toc = yaml.safe_load((ROOT / "book" / "_toc.yml").read_text())
    return [toc["root"]] + [c["file"] for c in toc["chapters"]]


class Page(HTMLParser):
    """Images, ids, links and error outputs of one HTML document."""

    def __init__(self):
        super().__init__()
        self.images, self.ids, self.links, self.errors = [], set(), [], 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "img":
            self.images.append(a)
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
        out = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", f"--user-data-dir={tmp}",
                              "--allow-file-access-from-files", "--virtual-time-budget=10000", "--dump-dom",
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
    if doc.startswith("book/executed/"):
        assert re.search(r"Built with profile", page.read_text()), f"{doc} has no profile/seed banner"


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
