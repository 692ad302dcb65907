"""Run the tests marked ``generated_numbers`` as on another CPU: ``make test-dispatch``.

numpy picks its float64 kernels (``sin``, ``arccos``, ``exp``, ...) by CPU:
the dispatch targets this CPU supports above numpy's baseline (``X86_V3``
for AVX2, ``X86_V4`` and ``AVX512_*`` for AVX-512, ...). Those kernels
differ in the last bits, so a checked-in file or a pinned number that
depends on them passes on one machine and fails on another. This script
disables every such target (``NPY_DISABLE_CPU_FEATURES``), checks in a
child process that numpy then really dispatches differently, and runs the
tests again there; on a CPU with no target above the baseline it says so
and exits 0 ("skipped: this CPU has no such paths").

OpenBLAS chooses its kernels by CPU too (``OPENBLAS_CORETYPE``); the tests
of BLAS results compare to a tolerance for that reason, and this script
leaves OpenBLAS alone.

Usage: ``python tests/run_other_dispatch.py [pytest arguments]``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

_ACTIVE = (
    "import json\n"
    "try:\n"
    "    from numpy._core import _multiarray_umath as m\n"
    "except ImportError:  # numpy 1.x\n"
    "    from numpy.core import _multiarray_umath as m\n"
    "print(json.dumps([t for t in m.__cpu_dispatch__ if m.__cpu_features__.get(t)]))\n"
)


def active_targets(env: dict[str, str] | None = None) -> list[str]:
    """numpy's dispatch targets in use, as a child process with ``env`` sees them."""
    out = subprocess.run(
        [sys.executable, "-c", _ACTIVE], env=env, capture_output=True, text=True, check=True
    )
    return list(json.loads(out.stdout))


def main(argv: list[str]) -> int:
    """Disable the targets, check that they are off, run pytest; its exit status."""
    env = {k: v for k, v in os.environ.items() if k != "NPY_DISABLE_CPU_FEATURES"}
    targets = active_targets(env)
    if not targets:
        print("test-dispatch: skipped: this CPU has no such paths (numpy runs its baseline)")
        return 0
    env["NPY_DISABLE_CPU_FEATURES"] = " ".join(targets)
    left = active_targets(env)
    if left:
        print(f"test-dispatch: NPY_DISABLE_CPU_FEATURES did not disable {left}", file=sys.stderr)
        return 1
    print(
        f"test-dispatch: numpy's {', '.join(targets)} kernels disabled "
        f"(NPY_DISABLE_CPU_FEATURES={env['NPY_DISABLE_CPU_FEATURES']!r}): the tests that "
        "read or write generated numbers, on numpy's baseline kernels"
    )
    sys.stdout.flush()
    cmd = [sys.executable, "-m", "pytest", "-m", "generated_numbers", *argv]
    return subprocess.call(cmd, env=env)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
