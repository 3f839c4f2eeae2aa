"""The docs site as a reader sees it: build it (``mkdocs build``), serve it on 127.0.0.1, open
its pages in headless Chromium (Debian's ``chromium``, driven by Playwright) at 1280 px, and
list what a reader would find wrong on each:

- a formula that did not render as math (no ``.katex`` element of non-zero size), or that
  KaTeX could not parse (``.katex-error``);
- a display formula wider than the page, or whose equation number overlaps it;
- a page that should hold math and holds none;
- a table wider than the content area that does not scroll (cut), or a settings table that
  does not fit the content area without scrolling;
- a key in a table's first column broken across lines.

The docs' browser test (``tests/test_docs_site.py``) uses this harness; by hand:

    python scripts/docs_site.py            # builds the site, checks every page, exit 1 on a fault
"""

from __future__ import annotations

import argparse
import functools
import http.server
import os
import subprocess
import sys
import tempfile
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VIEWPORT = {"width": 1280, "height": 900}
# The pages that quote the papers' equations: each must render at least one formula.
MATH_PAGES = (
    "robots/cable/",
    "robots/brachiation/",
    "controllers/iol-lmpc/",
    "controllers/iol-pd/",
    "controllers/ctc-tdqp/",
    "controllers/nmpc/",
    "controllers/swing-rti/",
    "reference/",
)

FAULTS_JS = """
(needsMath) => {
  const faults = [];
  const short = (text) => text.replace(/\\s+/g, " ").trim().slice(0, 70);
  for (const error of document.querySelectorAll(".katex-error")) {
    faults.push("formula KaTeX cannot parse: " + short(error.textContent));
  }
  const formulas = document.querySelectorAll(".arithmatex");
  for (const formula of formulas) {
    const rendered = formula.querySelector(".katex");
    const box = rendered ? rendered.getBoundingClientRect() : null;
    if (!box || box.width <= 0 || box.height <= 0) {
      faults.push("formula not rendered as math: " + short(formula.textContent));
    }
  }
  for (const display of document.querySelectorAll("div.arithmatex")) {
    if (display.scrollWidth > display.clientWidth + 1) {
      faults.push("display formula wider than the page: " + short(display.textContent));
    }
    const tag = display.querySelector(".tag");
    const bases = [...display.querySelectorAll(".katex-html > .base")];
    const end = Math.max(...bases.map((b) => b.getBoundingClientRect().right));
    if (tag && tag.getBoundingClientRect().left < end - 1) {
      faults.push("equation number over its formula: " + short(tag.textContent));
    }
  }
  if (needsMath && formulas.length === 0) faults.push("no formula on a page that quotes equations");
  const content = document.querySelector(".md-content");
  if (!content) return faults;
  const area = content.getBoundingClientRect();
  for (const table of content.querySelectorAll("table")) {
    const head = short(table.rows[0] ? table.rows[0].textContent : "");
    // what of the table is shown: its box clipped by every ancestor (itself included) that clips
    let right = area.right;
    let scrolls = false;
    for (let a = table; a && a !== content; a = a.parentElement) {
      const overflow = getComputedStyle(a).overflowX;
      if (overflow === "visible") continue;
      right = Math.min(right, a.getBoundingClientRect().right);
      scrolls = scrolls || overflow === "auto" || overflow === "scroll";
    }
    const whole = table.getBoundingClientRect().left + table.scrollWidth;  // shown or not
    const settings = table.rows[0] && table.rows[0].cells[0].textContent.trim().startsWith("key");
    if (whole > right + 1 && !scrolls) faults.push("table cut at the page's edge: " + head);
    else if (whole > right + 1 && settings) faults.push("settings table wider than the page: " + head);
    for (const row of table.rows) {
      const cell = row.cells[0];
      for (const code of cell ? cell.querySelectorAll("code") : []) {
        if (code.getClientRects().length > 1) {
          faults.push("key broken across lines: " + short(code.textContent));
        }
      }
    }
  }
  return faults;
}
"""


def chromium() -> str | None:
    sys.path.insert(0, str(ROOT / "scripts"))
    import web_viewer

    return web_viewer.chromium()


def build_site(dest: Path) -> Path:
    """``mkdocs build --strict`` into ``dest``; raises on a warning."""
    subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(dest)],
        cwd=ROOT, check=True, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )  # fmt: skip
    return dest


@contextmanager
def served(site: Path) -> Iterator[str]:
    """The folder served over HTTP on 127.0.0.1 (a free port); yields its address."""
    handler = functools.partial(_QuietHandler, directory=str(site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format, *args):  # noqa: A002 - the base class's name
        pass


def pages_of(site: Path) -> list[str]:
    """Every page of the built site, as its address relative to the root."""
    pages = []
    for index in sorted(site.rglob("index.html")):
        relative = index.parent.relative_to(site).as_posix()
        if relative.startswith(("assets", "search")) or relative == "404":
            continue
        pages.append("" if relative == "." else f"{relative}/")
    return pages


def page_faults(
    base_url: str, pages: Sequence[str], math_pages: Sequence[str] = MATH_PAGES
) -> dict[str, list[str]]:
    """``{page: [fault, ...]}`` for every page with a fault, each opened in Chromium."""
    from playwright.sync_api import sync_playwright

    found: dict[str, list[str]] = {}
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium())
        try:
            page = browser.new_page(viewport=VIEWPORT)
            errors: list[str] = []
            page.on("pageerror", lambda exc: errors.append(f"script error: {exc}"))
            for address in pages:
                errors.clear()
                page.goto(base_url + address, wait_until="load")
                page.evaluate("document.fonts.ready")
                faults = page.evaluate(FAULTS_JS, address in math_pages) + list(errors)
                if faults:
                    found[address] = faults
        finally:
            browser.close()
    return found


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--site", type=Path, help="a site already built (default: build one)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        site = args.site or build_site(Path(tmp) / "site")
        pages = pages_of(site)
        with served(site) as url:
            found = page_faults(url, pages)
    for address, faults in found.items():
        for fault in faults:
            print(f"{address or '/'}: {fault}")
    print(f"{len(pages)} pages, {sum(map(len, found.values()))} faults")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
