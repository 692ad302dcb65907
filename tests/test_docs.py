"""The documentation site builds strict, and documents every public name.

The build (Sphinx, ``docs/conf.py``) runs with ``-W``: a broken reference, a
missing target or an undocumented parameter fails it. ``make docs`` runs the
same build in CI; this test runs it too, so that ``make test`` catches a
docstring that breaks the site.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import planar_pm as pp

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

pytest.importorskip("sphinx", reason="the docs extra is not installed (make install installs it)")


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("html")
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-n", "-q", "-b", "html"]
    cmd += ["-d", str(out / ".doctrees"), str(DOCS), str(out)]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, f"the site does not build strict:\n{run.stderr[-6000:]}"
    return out


def _ids(html: Path) -> set[str]:
    return set(re.findall(r'id="([^"]+)"', html.read_text()))


def test_every_public_name_is_documented(site: Path) -> None:
    ids: set[str] = set()
    for page in (site / "api").glob("*.html"):
        ids |= _ids(page)
    missing = [n for n in pp.__all__ if f"planar_pm.{n}" not in ids]
    assert not missing, f"names of planar_pm.__all__ without an API entry: {missing}"


def test_every_guide_page_is_built_and_linked(site: Path) -> None:
    index = (site / "index.html").read_text()
    for md in sorted((DOCS / "guide").glob("*.md")):
        assert (site / "guide" / f"{md.stem}.html").exists(), md.name
        assert f'href="guide/{md.stem}.html"' in index, f"{md.name} is not in the index's toctree"


def test_every_example_is_shown_in_the_guide() -> None:
    guide = "\n".join(p.read_text() for p in (DOCS / "guide").glob("*.md"))
    scripts = sorted((ROOT / "examples").glob("*.py"))
    assert scripts
    unused = [p.name for p in scripts if f"examples/{p.name}" not in guide]
    assert not unused, f"examples no guide page includes: {unused}"


def _browser() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


@pytest.mark.parametrize("page", ["guide/dynamics", "guide/controllers"])
def test_every_equation_typesets_in_a_browser_without_network(
    site: Path, page: str, tmp_path: Path
) -> None:
    """Headless Chromium, no network: MathJax (shipped with the site) typesets
    every equation of the page, and none is a TeX error."""
    browser = _browser()
    if browser is None:
        pytest.skip("no Chromium here: `make test` installs it with apt-get when run as root")
    cmd = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run"]
    cmd += ["--disable-background-networking", "--disable-component-update", "--disable-sync"]
    cmd += [f"--user-data-dir={tmp_path}", "--virtual-time-budget=10000", "--dump-dom"]
    run = subprocess.run(
        [*cmd, (site / f"{page}.html").as_uri()], capture_output=True, text=True, timeout=120
    )
    dom = run.stdout
    maths = dom.count('class="math notranslate')
    assert maths > 10 and "<mjx-container" in dom, f"{page}: {maths} equations, none typeset"
    # typeset math loses its delimiters: one left in the text was not typeset
    text = re.sub(r"<(script|style)[^>]*>.*?</\1>", "", dom, flags=re.S)
    left = text.count("\\(") + text.count("\\[")
    assert left == 0, f"{page}: {left} of {maths} equations not typeset"
    assert "<mjx-merror" not in text, f"{page}: an equation is a TeX error"


def test_the_math_renders_offline(site: Path) -> None:
    # MathJax ships with the site (sphinx-mathjax-offline): no CDN address.
    page = (site / "guide" / "dynamics.html").read_text()
    assert "cdn.jsdelivr" not in page and "_static/mathjax" in page


_N = r"([\d.]+)"
_ROW = re.compile(rf"^\| (CTC|SCTC|ASCTC) \| {_N} / {_N} / {_N} \| {_N} / {_N} \| {_N} \|$", re.M)


def _tables(text: str) -> list[dict[str, list[float]]]:
    """The controller tables of a page, in order: {controller: 6 numbers}."""
    out: list[dict[str, list[float]]] = []
    for m in _ROW.finditer(text):
        if not out or m.group(1).lower() in out[-1]:
            out.append({})
        out[-1][m.group(1).lower()] = [float(v) for v in m.groups()[1:]]
    return out


def _pinned(preset: str, controller: str) -> list[float]:
    """The pinned 20 s record's after-first-lap row, in the tables' units (mrad, mm)."""
    record = json.loads((ROOT / "tests" / "data" / "paper_metrics_20s.json").read_text())
    m = record[preset][f"{controller}/after first period"]
    return [1e3 * v for v in (*m["joint_rms"], *m["xy_rms"], *m["phi_rms"])]


@pytest.mark.parametrize(
    ("page", "presets"),
    [("README.md", ["paper"]), ("docs/guide/paper.md", ["paper", "authors", "model_error"])],
)
def test_published_tables_are_the_pinned_numbers(page: str, presets: list[str]) -> None:
    """The README's and the guide's tables of the paper's runs: the pinned 20 s record."""
    tables = _tables((ROOT / page).read_text())
    assert len(tables) >= len(presets), f"{page}: expected {len(presets)} tables"
    for preset, table in zip(presets, tables, strict=False):
        assert set(table) == {"ctc", "sctc", "asctc"}, (page, preset)
        for controller, shown in table.items():
            pinned = _pinned(preset, controller)
            bad = [(s, p) for s, p in zip(shown, pinned, strict=True) if abs(s - p) > 5.01e-4]
            assert not bad, f"{page}, preset {preset}, {controller}: shown / pinned {bad}"


def test_parameter_table_matches_the_code() -> None:
    """The conventions page's Table 1 is ``RRR3Params.paper()``."""
    text = (DOCS / "guide" / "conventions.md").read_text()
    for symbol, _, value, unit in pp.RRR3Params.paper().table():
        if symbol in ("A_i", "psi"):
            continue
        assert f"| {symbol} |" in text and f"| {value} | {unit} |" in text, symbol


def test_readme_links_resolve() -> None:
    """Every relative link of the README (into the guide, the errata) exists."""
    text = (ROOT / "README.md").read_text()
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    local = [link for link in links if "://" not in link]
    assert len(local) >= 10, local
    missing = [link for link in local if not (ROOT / link).exists()]
    assert not missing, f"README links to missing files: {missing}"


def test_no_markdown_table_left_as_text(site: Path) -> None:
    """A table row that MyST could not parse (a ``|`` inside a cell) shows as raw text."""
    bad = [
        str(page.relative_to(site))
        for page in site.rglob("*.html")
        if re.search(r"\|\s*-{3,}\s*\||^\s*\| E\d+ \|", page.read_text(), re.M)
    ]
    assert not bad, f"pages with raw Markdown table text: {bad}"
