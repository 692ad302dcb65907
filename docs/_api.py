"""The API reference pages: one per public module, generated from the package.

A module is public when it defines a name of ``planar_pm.__all__``, or is
listed in :data:`EXTRA`. ``tests/test_docs.py`` checks that every name of
``planar_pm.__all__`` is on a page.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import planar_pm

#: Public modules that define no top-level name but are part of the API.
EXTRA = [
    "planar_pm.core",
    "planar_pm.core.closure",
    "planar_pm.core.compiled",
    "planar_pm.core.hooks",
    "planar_pm.core.mechanism",
    "planar_pm.core.mjcf",
    "planar_pm.core.motion",
    "planar_pm.core.numerics",
    "planar_pm.core.planar",
    "planar_pm.core.regressor",
    "planar_pm.core.solvers",
    "planar_pm.ident",
    "planar_pm.ident.excitation",
    "planar_pm.ident.identify",
    "planar_pm.ident.logs",
    "planar_pm.ident.plant",
    "planar_pm.ident.report",
    "planar_pm.ocp",
    "planar_pm.robots.five_bar",
    "planar_pm.robots.rpr3",
    "planar_pm.robots.rrr3.kinematics",
    "planar_pm.robots.rrr3.urdf",
    "planar_pm.app.experiments",
    "planar_pm.control.iosys",
    "planar_pm.control.lqr",
    "planar_pm.control.rbf",
    "planar_pm.envs",
    "planar_pm.envs.task",
    "planar_pm.envs.tracking",
    "planar_pm.envs.vector",
    "planar_pm.study",
    "planar_pm.study.backends",
    "planar_pm.study.design",
    "planar_pm.study.figures",
    "planar_pm.study.records",
    "planar_pm.study.run",
    "planar_pm.study.storage",
    "planar_pm.study.summary",
    "planar_pm.viz.figures",
    "planar_pm.viz.maps",
    "planar_pm.viz.sketch",
    "planar_pm.viz.visualization",
]

#: The index's sections: a module goes to the first whose prefix it has.
SECTIONS = [
    ("The package", "planar_pm"),
    ("Generic core: any planar parallel robot", "planar_pm.core"),
    ("Robot kinds", "planar_pm.robots"),
    ("Controllers", "planar_pm.control"),
    ("Plant, trajectories, simulation", "planar_pm.sim"),
    ("Studies", "planar_pm.study"),
    ("Gymnasium environments", "planar_pm.envs"),
    ("Figures, maps, replay", "planar_pm.viz"),
    ("The paper's experiment", "planar_pm.app"),
    ("Errors", "planar_pm.errors"),
]


def summary(obj: object) -> str:
    """The first line of an object's docstring (its summary)."""
    doc = (getattr(obj, "__doc__", None) or "").strip()
    return doc.splitlines()[0].strip() if doc else ""


def section(module: str) -> str:
    """The index section a module belongs to."""
    for title, prefix in reversed(SECTIONS):
        if module == prefix or module.startswith(prefix + "."):
            return title
    return SECTIONS[0][0]


def modules() -> dict[str, list[str]]:
    """Public modules and the names of ``planar_pm.__all__`` each defines."""
    out: dict[str, list[str]] = {m: [] for m in EXTRA}
    for name in planar_pm.__all__:
        obj = getattr(planar_pm, name)
        mod = getattr(obj, "__module__", None) if not isinstance(obj, str) else None
        if mod is None or not mod.startswith("planar_pm"):
            mod = "planar_pm"
        out.setdefault(mod, []).append(name)
    return dict(sorted(out.items()))


def page(module: str, names: list[str]) -> str:
    """The reST of one module's page.

    The names of ``planar_pm.__all__`` it defines are documented under their
    public path (``planar_pm.Plant``, as the docstrings cite them); the rest
    of the module's public members under the module.
    """
    title = f"``{module}``"
    lines = [title, "=" * len(title), ""]
    if module == "planar_pm":
        # The package page: its docstring and a table of every public name,
        # each linked to the page of the module that defines it.
        lines += [".. automodule:: planar_pm", "   :no-members:", ""]
        lines += [".. list-table:: Every name of ``planar_pm.__all__``", "   :header-rows: 1", ""]
        lines += ["   * - Name", "     - What it is"]
        for n in planar_pm.__all__:
            obj = getattr(planar_pm, n)
            if n == "__version__":
                continue
            lines += [f"   * - :py:obj:`~planar_pm.{n}`", f"     - {summary(obj)}"]
        lines += ["", ".. py:data:: __version__", "   :type: str", ""]
        lines += ["   The package's version (PEP 440).", ""]
        return "\n".join(lines)
    importlib.import_module(module)
    # Members where they are defined: a package's ``__all__`` re-exports are
    # documented on their own module's page (no duplicate targets).
    lines += [f".. automodule:: {module}", "   :ignore-module-all:"]
    if names:
        lines += [f"   :exclude-members: {', '.join(names)}"]
    # The public names, under the path the docstrings cite them by.
    lines += ["", ".. currentmodule:: planar_pm", ""]
    for n in names:
        obj = getattr(planar_pm, n)
        if isinstance(obj, type):
            lines += [f".. autoclass:: planar_pm.{n}", ""]
        elif callable(obj):
            lines += [f".. autofunction:: planar_pm.{n}", ""]
        else:
            lines += [f".. autodata:: planar_pm.{n}", ""]
    return "\n".join(lines)


def _write(path: Path, text: str) -> None:
    """Write ``text`` unless the file holds it already (no rebuild, no race)."""
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def write_pages(folder: Path) -> list[str]:
    """Write one page per public module and the index; returns the modules."""
    folder.mkdir(parents=True, exist_ok=True)
    mods = modules()
    for mod, names in mods.items():
        _write(folder / f"{mod}.rst", page(mod, names))
    index = ["API reference", "=============", ""]
    index += ["Generated from the docstrings. Every public name is importable from ``planar_pm``"]
    index += ["(``import planar_pm as pp; pp.Plant``) and documented under that path; the rest"]
    index += ["of a module is documented under the module.", ""]
    for title, _ in SECTIONS:
        members = [m for m in mods if section(m) == title]
        if not members:
            continue
        index += [title, "-" * len(title), "", ".. list-table::", "   :widths: 35 65", ""]
        for m in members:
            index += [f"   * - :doc:`{m}`", f"     - {summary(importlib.import_module(m))}"]
        index += ["", ".. toctree::", "   :hidden:", ""] + [f"   {m}" for m in members] + [""]
    _write(folder / "index.rst", "\n".join(index) + "\n")
    return list(mods)
