"""Screenshots of built pages in headless Chromium: look at the site as a reader.

``make docs-shots`` (after ``make docs``) writes ``docs/_build/shots/*.png``
of the pages named on the command line (default: a few of each kind).
Chromium runs with no network: the site needs none (MathJax ships with it).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HTML = Path(__file__).resolve().parent / "_build" / "html"
SHOTS = HTML.parent / "shots"
PAGES = [
    "index",
    "guide/robots",
    "guide/dynamics",
    "guide/controllers",
    "guide/studies",
    "api/index",
    "api/planar_pm",
    "api/planar_pm.core.robot",
]
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--hide-scrollbars",
    "--virtual-time-budget=5000",  # MathJax typesets before the shot
]


def shoot(page: str, width: int = 1280, height: int = 1600) -> Path:
    """One page's screenshot; returns the PNG's path."""
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        raise SystemExit("chromium not found (Debian: apt-get install chromium)")
    src = HTML / f"{page}.html"
    if not src.exists():
        raise SystemExit(f"{src} does not exist: run `make docs` first")
    SHOTS.mkdir(parents=True, exist_ok=True)
    out = SHOTS / f"{page.replace('/', '_')}.png"
    with tempfile.TemporaryDirectory() as profile:
        cmd = [browser, *FLAGS, f"--user-data-dir={profile}", f"--window-size={width},{height}"]
        cmd += [f"--screenshot={out}", src.as_uri()]
        subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    return out


if __name__ == "__main__":
    for page in sys.argv[1:] or PAGES:
        print(shoot(page))
