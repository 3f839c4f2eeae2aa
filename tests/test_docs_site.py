"""The built docs site in headless Chromium at 1280 px (``scripts/docs_site.py``): every
formula renders as math, every page that quotes the papers' equations holds math, no table is
cut and no settings table needs scrolling; and the same checks fail on a page with a formula
KaTeX cannot parse, on one whose math is gone, on a table its box clips and on an equation
number over its formula."""

import re
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import docs_site  # noqa: E402
from browser_helpers import need_a_browser  # noqa: E402
from docs_helpers import need_katex  # noqa: E402

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    need_a_browser()
    pytest.importorskip("mkdocs", reason="the docs extra is not installed (pip install '.[docs]')")
    need_katex()
    return docs_site.build_site(tmp_path_factory.mktemp("docs") / "site")


def test_every_page_renders_its_math_and_fits_its_tables(site):
    pages = docs_site.pages_of(site)
    assert set(docs_site.MATH_PAGES) <= set(pages)
    with docs_site.served(site) as url:
        assert docs_site.page_faults(url, pages) == {}


def test_the_checks_fail_on_broken_math_and_a_cut_table(site, tmp_path):
    """The negative controls, made from the built cable robot page: a formula KaTeX cannot
    parse, the same page with its math removed, a wide table in a box that clips it, and a
    display formula too wide for its equation number."""
    copy = shutil.copytree(site, tmp_path / "site")
    page = (copy / "robots" / "cable" / "index.html").read_text()
    assert 'class="arithmatex"' in page
    broken = re.sub(r'(<span class="arithmatex">)\\\(.*?\\\)', r"\1\\(\\frac{1}{\\)", page, count=1)
    no_math = re.sub(r'<(span|div) class="arithmatex">.*?</\1>', "", page, flags=re.S)
    cells = "".join(f"<td>{'wide' * 40}</td>" for _ in range(4))
    clipped = page.replace(
        '<article class="md-content__inner md-typeset">',
        '<article class="md-content__inner md-typeset">'
        '<div style="overflow: hidden; width: 300px">'
        f'<table class="cut"><tr>{cells}</tr></table></div>',  # a class: the theme leaves it unwrapped
    )
    wide = " + ".join(f"x_{{{i}}}" for i in range(30))
    crowded = re.sub(
        r'(<div class="arithmatex">)\\\[.*?\\\]', lambda m: m.group(1) + rf"\[{wide} \tag{{9}}\]",
        page, count=1, flags=re.S,
    )  # fmt: skip
    pages = {"broken": broken, "no-math": no_math, "clipped": clipped, "crowded": crowded}
    for name, html in pages.items():
        (copy / "robots" / name).mkdir()
        (copy / "robots" / name / "index.html").write_text(html)
    addresses = [f"robots/{name}/" for name in pages]
    with docs_site.served(copy) as url:
        found = docs_site.page_faults(url, addresses, math_pages=addresses)
    assert any(f.startswith("formula KaTeX cannot parse") for f in found["robots/broken/"])
    assert found["robots/no-math/"] == ["no formula on a page that quotes equations"]
    assert any(f.startswith("table cut at the page's edge") for f in found["robots/clipped/"])
    assert any(f.startswith("equation number over its formula") for f in found["robots/crowded/"])
