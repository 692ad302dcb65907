"""Shared helpers of the benchmark scripts: timing, machine info, output."""

from __future__ import annotations

import json
import os
import platform
import statistics
import tempfile
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

#: Where results go; ``PLANAR_PM_BENCH_RESULTS`` overrides (the smoke test).
RESULTS = Path(
    os.environ.get("PLANAR_PM_BENCH_RESULTS", Path(__file__).resolve().parent / "results")
)


def median_us(fn: Callable[[], object], repeat: int = 7, number: int | None = None) -> float:
    """Median over ``repeat`` rounds of the mean time of one call [us]."""
    if number is None:  # aim at about 20 ms a round
        t0 = time.perf_counter()
        fn()
        one = max(time.perf_counter() - t0, 1e-7)
        number = max(1, min(20000, int(0.02 / one)))
    rounds = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        rounds.append((time.perf_counter() - t0) / number)
    return 1e6 * statistics.median(rounds)


def machine() -> dict[str, str]:
    """CPU, Python and library versions, for the record."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    info = {"cpu": cpu, "cores": str(os.cpu_count()), "python": platform.python_version()}
    for pkg in ("pin", "numpy", "scipy", "yourdfpy"):
        try:
            info[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            info[pkg] = "absent"
    from planar_pm.core import compiled

    info["hot_path"] = compiled.describe()
    return info


def print_hot_path() -> None:
    """Say which path runs the closed-chain hot path (compiled or Python), first."""
    from planar_pm.core import compiled

    print(f"planar_pm hot path: {compiled.describe()}\n")


def write_json(name: str, payload: dict) -> Path:
    """Write ``results/<name>.json`` atomically."""
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / f"{name}.json"
    fd, tmp = tempfile.mkstemp(dir=RESULTS, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(payload, f, indent=2)
    os.replace(tmp, path)
    return path


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A GitHub markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)
