"""Alias of :mod:`planar_pm.app.cli`; ``python -m planar_pm.cli`` runs the command line."""

import importlib
import sys

if __name__ == "__main__":  # pragma: no cover - exercised by the CLI tests
    from planar_pm.app.cli import main

    sys.exit(main())
sys.modules[__name__] = importlib.import_module("planar_pm.app.cli")
