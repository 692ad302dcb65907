"""Sphinx configuration of planar_pm's documentation (``make docs``).

Sphinx, not mkdocs: the docstrings are Google style (napoleon) with reST
cross-reference roles (``:class:``, ``:meth:``, ``:func:``), which autodoc
renders and resolves as they are; the guide pages are Markdown (MyST).
The API pages are generated from the package at every build
(:mod:`docs._api`): one page per public module.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import _api  # noqa: E402

import planar_pm  # noqa: E402

_api.write_pages(HERE / "api")

project = "planar_pm"
author = "planar_pm developers"
copyright = "2026, planar_pm developers"
release = planar_pm.__version__
extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax shipped with the site: the pages render offline
    "myst_parser",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "README.md"]
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3
napoleon_google_docstring = True
napoleon_numpy_docstring = False
autodoc_member_order = "bysource"
autodoc_typehints = "description"
# Types go into the entries of documented parameters only: a dataclass keeps
# its Attributes section, without a second, bare list of its fields.
autodoc_typehints_description_target = "documented_params"
autodoc_default_options = {"members": True}
html_theme = "furo"
html_title = f"planar_pm {release}"
nitpicky = True
# No network here (no intersphinx): names of other projects are not linked.
nitpick_ignore_regex = [
    ("py:.*", r"(numpy|np|pin|pinocchio|pathlib|collections|typing|types)\..*"),
    ("py:.*", r"(dask|distributed|pyarrow|yourdfpy|meshcat)\..*"),
    ("py:.*", r"(matplotlib|mpl_toolkits)\..*"),
    ("py:.*", r"(Path|Any|Callable|Sequence|Iterable|Mapping|ndarray|Unit|Figure|Axes)"),
    ("py:.*", r"_\w+"),  # private helpers named in signatures (not documented)
]


# Strict mode also means documented parameters: every parameter of a public
# function or method (``self``, ``cls``, ``*args``, ``**kwargs`` and private
# ``_names`` aside) is named in its docstring, in ``Args:`` or in the prose.
# A missing one is a warning (``make docs`` runs with ``-W``: an error).
# Autodoc reads the docstrings of members it then skips, so the misses are
# kept per name and reported for the objects the pages document.
_MISSING: dict[str, list[str]] = {}


def _check_parameters(app, what, name, obj, options, lines):  # type: ignore[no-untyped-def]
    import inspect
    import re

    if what not in ("function", "method", "class") or not callable(obj):
        return
    target = obj.__init__ if what == "class" else obj
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):
        return
    text = "\n".join(lines)
    if what == "class":  # a dataclass's fields documented with ``#:`` comments
        from sphinx.pycode import ModuleAnalyzer

        try:
            docs = ModuleAnalyzer.for_module(obj.__module__).find_attr_docs()
        except Exception:  # noqa: BLE001 (no source: nothing more to read)
            docs = {}
        text += "\n" + " ".join(attr for (cls, attr) in docs if cls == obj.__qualname__)
    missing = [
        p.name
        for p in sig.parameters.values()
        if p.name not in ("self", "cls")
        and not p.name.startswith("_")
        and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
        and not re.search(rf"(?<![\w.]){re.escape(p.name)}(?!\w)", text)
    ]
    if missing:
        try:
            where = f"{inspect.getsourcefile(inspect.unwrap(target))}:docstring of {name}"
        except TypeError:
            where = name
        _MISSING[name] = [where, *missing]


def _report_parameters(app, env):  # type: ignore[no-untyped-def]
    from sphinx.util import logging

    log = logging.getLogger(__name__)
    documented = env.domains["py"].objects
    for name, (where, *missing) in sorted(_MISSING.items()):
        if name in documented and not documented[name].aliased:
            log.warning(
                "parameter(s) of %s not documented: %s",
                name,
                ", ".join(missing),
                location=where,
                type="planar_pm",
                subtype="params",
            )


def setup(app):  # type: ignore[no-untyped-def]
    """Connect the parameter check (Sphinx's extension hook of conf.py)."""
    app.connect("autodoc-process-docstring", _check_parameters)
    app.connect("env-check-consistency", _report_parameters)
