"""The built book in headless Chromium with the network cut off (run after the build).

Every page of the table of contents is visited; a page fails on a JavaScript error,
an image that did not load, TeX left untypeset, Markdown left unrendered in the text a
reader sees outside code blocks (pipe-table rows or rules, ``**bold**``), an equation or
a table that needs horizontal scrolling at 1280 px, or an internal link to a missing
page or anchor. Screenshots of the landing page and of a simulation page go to
``_build/screenshots/``.
"""

import re
import shutil
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
HTML = ROOT / "_build" / "html"
SCREENSHOTS = ROOT / "_build" / "screenshots"
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
LANDING = "book/intro"
SIMULATION_PAGE = "notebooks/07_bicycle"


def toc_pages():
    """Every document of ``_toc.yml``, root first."""
    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    pages = [toc["root"]]

    def walk(entries):
        for entry in entries:
            if "file" in entry:
                pages.append(entry["file"])
            walk(entry.get("sections", []))

    for part in toc.get("parts", []):
        walk(part["chapters"])
    return pages


@pytest.fixture(scope="module")
def browser():
    playwright = pytest.importorskip("playwright.sync_api")
    if not (HTML / "index.html").exists():
        pytest.fail("no built book: run `jupyter-book build .` first (make test does)")
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=CHROMIUM,
            args=["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run"],
        )
        yield browser
        browser.close()


@pytest.fixture
def page(browser):
    """A fresh offline page; ``page.errors`` collects JavaScript errors and console errors."""
    context = browser.new_context(offline=True, viewport={"width": 1280, "height": 900})
    page = context.new_page()
    errors = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.on("console", lambda message: message.type == "error" and errors.append(message.text))
    page.errors = errors
    yield page
    context.close()


def _open(page, name):
    page.goto((HTML / f"{name}.html").as_uri())
    page.wait_for_load_state("load")
    page.wait_for_function(
        "() => !document.querySelector('script[src*=mathjax]')"
        " || (window.MathJax && MathJax.startup && MathJax.startup.promise)",
        timeout=20_000,
    )
    page.evaluate("() => window.MathJax && MathJax.startup && MathJax.startup.promise")


# Markdown that a renderer left as text: a table's rule |---|, a row | a | b | (CommonMark
# runs the rows of a table together into one paragraph), **bold** (within a line; the
# API page's signatures, with their **keywords, are not searched).
RAW_MARKDOWN = re.compile(r"\|\s*:?-{3,}:?\s*\||\| [^|\n]+ \| [^|\n]+ \||\*\*[^*\s][^*\n]*\*\*")

# The displayed equations of the prose and all tables whose box, or a box around them inside
# the page's article, is wider than it shows (the reader would have to scroll sideways). An
# expression a cell prints (a sympy matrix) may be wider than any page and scroll.
SCROLLING = """() => {
  const article = document.querySelector('article') || document.body;
  const wide = [];
  const shown = [...article.querySelectorAll('mjx-container[display="true"]')]
    .filter(e => !e.closest('.cell_output'));
  for (const element of [...shown, ...article.querySelectorAll('table')]) {
    for (let box = element; box && box !== article.parentElement; box = box.parentElement) {
      if (box.scrollWidth > box.clientWidth + 1) {
        wide.push(`${element.tagName.toLowerCase()} ${box.scrollWidth}px in `
                  + `${box.clientWidth}px: ${element.textContent.slice(0, 60)}`);
        break;
      }
    }
  }
  return wide;
}"""


def _anchor_exists(target_file, fragment):
    html = target_file.read_text(encoding="utf-8")
    return re.search(rf'id="{re.escape(fragment)}"', html) is not None


@pytest.mark.parametrize("name", toc_pages())
def test_page_renders_offline(page, name):
    _open(page, name)
    assert page.errors == [], f"{name}: JavaScript errors {page.errors}"
    broken = page.evaluate(
        "() => [...document.images].filter(i => !i.complete || i.naturalWidth === 0)"
        ".map(i => i.src)")
    assert broken == [], f"{name}: images that did not load: {broken}"
    text = page.evaluate(
        "() => { const main = document.querySelector('main, article, body').cloneNode(true);"
        " main.querySelectorAll('pre, code, script, style, mjx-container, .sig')"
        ".forEach(e => e.remove()); return main.innerText; }")
    raw_tex = re.findall(r"\\\(|\\\[|\$[^$\s][^$]*\$", text)
    assert raw_tex == [], f"{name}: untypeset TeX in the rendered text: {raw_tex[:5]}"
    raw_markdown = RAW_MARKDOWN.findall(text)
    assert raw_markdown == [], f"{name}: unrendered Markdown in the text: {raw_markdown[:5]}"
    typeset = page.evaluate("() => document.querySelectorAll('mjx-container').length")
    has_math = page.evaluate("() => document.querySelectorAll('.math').length")
    assert typeset >= has_math, f"{name}: {has_math} math blocks but {typeset} typeset"
    wide = page.evaluate(SCROLLING)
    assert wide == [], f"{name}: needs horizontal scrolling at 1280 px: {wide[:5]}"
    for href in page.evaluate("() => [...document.querySelectorAll('a[href]')].map(a => a.href)"):
        url = urlparse(href)
        if url.scheme != "file":
            continue
        target = Path(unquote(url.path))
        assert target.exists(), f"{name}: link to a missing page {target.relative_to(HTML)}"
        if url.fragment and target.suffix == ".html":
            assert _anchor_exists(target, unquote(url.fragment)), (
                f"{name}: link to a missing anchor {target.name}#{url.fragment}")


@pytest.mark.parametrize("name", [LANDING, SIMULATION_PAGE])
def test_screenshot(page, name):
    _open(page, name)
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOTS / f"{name.replace('/', '_')}.png"
    page.screenshot(path=str(path), full_page=True)
    assert path.stat().st_size > 10_000
