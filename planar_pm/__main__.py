"""``python -m planar_pm``: the command line, as ``planar-pm`` (:mod:`planar_pm.app.cli`)."""

import sys

from planar_pm.app.cli import main

sys.exit(main())
