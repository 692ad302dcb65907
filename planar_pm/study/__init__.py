"""Studies: many runs over a design of the run configuration, one row each, resumable.

A study (:class:`~planar_pm.study.design.Study`, read from a TOML file) is
a base run configuration (the keys of ``planar-pm simulate``) and a design
over named keys of it: a grid, random draws, replicates and several
controllers on the same samples. Its runs
(:func:`~planar_pm.study.design.configs`) are identified by the hash of
their full configuration; each reduces to one row
(:func:`~planar_pm.study.run.run_one`): the varied keys, the status and
message, the metrics over the whole run and after the transient, the wall
time. Rows are written one Parquet file per finished run (atomically), so
an interrupted study loses only the runs in flight and a second
:func:`~planar_pm.study.backends.run_study` in the same folder runs only
what is missing; :func:`~planar_pm.study.storage.load_rows` merges them,
:func:`~planar_pm.study.summary.report` and
:func:`~planar_pm.study.figures.plots` report them.

The modules, from the top (each imports only those below it):

* :mod:`planar_pm.study.backends` (where the runs execute: serially, local
  processes, Dask) and :mod:`planar_pm.study.figures` (the report's plots);
* :mod:`planar_pm.study.summary`: ``results.parquet``, ``summary.md``, the
  metrics' units, paired ratios;
* :mod:`planar_pm.study.run` (one run, simulated and reduced to its row)
  and :mod:`planar_pm.study.storage` (the study folder: ``study.json``, a
  Parquet file per row, resuming);
* :mod:`planar_pm.study.design`: the :class:`~planar_pm.study.design.Study`,
  its files and its runs;
* :mod:`planar_pm.study.records`: the typed records of a run and of a row,
  and a row's columns.

Every name of ``__all__`` is importable from here
(``from planar_pm import study as st; st.run_study(...)``).
"""

from __future__ import annotations

from planar_pm.study.backends import run_study
from planar_pm.study.design import DISTRIBUTIONS, FORMAT, INERTIA_KEY, Study, configs
from planar_pm.study.figures import plots
from planar_pm.study.run import run_batch, run_one
from planar_pm.study.storage import done_hashes, load_rows
from planar_pm.study.summary import metric_unit, report, study_rows_equal

__all__ = [
    "DISTRIBUTIONS",
    "FORMAT",
    "INERTIA_KEY",
    "Study",
    "configs",
    "done_hashes",
    "load_rows",
    "metric_unit",
    "plots",
    "report",
    "run_batch",
    "run_one",
    "run_study",
    "study_rows_equal",
]
