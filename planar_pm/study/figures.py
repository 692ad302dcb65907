"""A study's figures: box plots per controller, paired ratios, heatmaps, sweeps.

:func:`plots` draws, from a study folder's rows, what a person would rather
look at than read (PNG, written into the folder beside the report of
:func:`planar_pm.study.summary.report`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from planar_pm.errors import ConfigError
from planar_pm.study.storage import read_definition, read_rows
from planar_pm.study.summary import metric_unit, paired_ratios


def plots(out: str | Path, metric: str = "late_joint_rms") -> list[Path]:
    """The report's figures, PNG, in ``out``: what a person would rather look at than read.

    * ``box_<metric>.png``: the metric per controller (box plot, all runs);
    * ``heatmap_<metric>.png``: for a grid of two keys, the ratio of the
      last controller's median metric to the first's over them (e.g. ASCTC /
      SCTC); with a third key, one panel per value of it;
    * ``vs_<key>_<metric>.png``: for one swept key, the metric against it per
      controller, the spread of its samples and replicates as a band.

    Args:
        out: The study folder; the figures are written into it.
        metric: The metric column to plot (as :func:`planar_pm.study.summary.report`).

    Returns:
        The files written.

    Raises:
        ConfigError: No finished run has ``metric``.
    """
    from planar_pm.viz.figures import COLORS, LABELS, _plt, save

    plt = _plt()
    out = Path(out)
    rows = [r for r in read_rows(out) if r.value(metric) is not None]
    if not rows:
        raise ConfigError("metric", str(out), f"no finished run has the metric {metric!r}")
    controllers = list(dict.fromkeys(r.controller for r in rows))
    definition = read_definition(out)
    unit = metric_unit(metric, None if definition is None else definition.get("base"))
    label = f"{metric} [{unit}]" if unit else metric
    written = []
    ratios = paired_ratios(rows, metric)
    fig, axes = plt.subplots(1, 2 if ratios else 1, figsize=(10.0 if ratios else 6.0, 4.0))
    axes = np.atleast_1d(axes)
    ax = axes[0]
    data = [[r.value(metric) for r in rows if r.controller == c] for c in controllers]
    box = ax.boxplot(data, patch_artist=True)
    ax.set_xticks(range(1, len(controllers) + 1), [LABELS.get(c, c) for c in controllers])
    for patch, c in zip(box["boxes"], controllers):
        patch.set_facecolor(COLORS.get(c, "tab:gray"))
        patch.set_alpha(0.5)
    ax.set_ylabel(label)
    ax.set_title(f"{metric} per controller, {len(rows)} runs", fontsize=10)
    ax.grid(alpha=0.3)
    if ratios:
        ax = axes[1]
        box = ax.boxplot(list(ratios.values()), patch_artist=True)
        ax.set_xticks(range(1, len(ratios) + 1), [LABELS.get(c, c) for c in ratios])
        for patch, c in zip(box["boxes"], ratios):
            patch.set_facecolor(COLORS.get(c, "tab:gray"))
            patch.set_alpha(0.5)
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        first = controllers[0]
        ax.set_ylabel(f"{metric} / {LABELS.get(first, first)}'s, same sample")
        ax.set_title(
            f"paired: each controller / {LABELS.get(first, first)} (< 1: better)", fontsize=10
        )
        ax.grid(alpha=0.3)
    fig.tight_layout()
    written.append(save(fig, out / f"box_{metric}.png"))
    keys = list(rows[0].varied)
    if definition is not None:  # the grid's keys: random draws are not axes of a heatmap
        grid = definition.get("grid", {})
        keys = [k for k in keys if k in grid]
    swept = [k for k in keys if 1 < len({json.dumps(r.varied.get(k)) for r in rows}) <= 50]
    if len(swept) in (2, 3) and len(controllers) >= 2:
        kx, ky = swept[:2]
        kf = swept[2] if len(swept) == 3 else None  # a third key: one panel per value
        xs = sorted({r.varied[kx] for r in rows})
        ys = sorted({r.varied[ky] for r in rows})
        fs = sorted({r.varied[kf] for r in rows}) if kf else [None]

        def grid_of(c: str, f: Any) -> np.ndarray:
            g = np.full((len(ys), len(xs)), np.nan)
            for i, y in enumerate(ys):
                for j, x in enumerate(xs):
                    v = [
                        r.value(metric)
                        for r in rows
                        if r.controller == c
                        and r.varied[kx] == x
                        and r.varied[ky] == y
                        and (kf is None or r.varied[kf] == f)
                    ]
                    if v:
                        g[i, j] = float(np.median(v))
            return g

        first, last = controllers[0], controllers[-1]
        fig, axes = plt.subplots(
            1,
            len(fs),
            figsize=(1.5 + 6.0 * len(fs), 5.0),
            sharey=True,
            squeeze=False,
            layout="constrained",
        )
        for ax, f in zip(axes[0], fs):
            ratio = grid_of(last, f) / grid_of(first, f)
            im = ax.imshow(ratio, origin="lower", cmap="RdBu_r", vmin=0.0, vmax=2.0, aspect="auto")
            ax.set_xticks(range(len(xs)), [_label(x) for x in xs], rotation=45)
            ax.set_yticks(range(len(ys)), [_label(y) for y in ys])
            for i in range(len(ys)):
                for j in range(len(xs)):
                    if np.isfinite(ratio[i, j]):
                        ax.text(j, i, f"{ratio[i, j]:.2f}", ha="center", va="center", fontsize=7)
            ax.set_xlabel(kx)
            if kf is not None:
                ax.set_title(f"{kf} = {_label(f)}", fontsize=10)
        axes[0][0].set_ylabel(ky)
        fig.colorbar(im, ax=list(axes[0]), label=f"{last.upper()} / {first.upper()}")
        fig.suptitle(f"{metric}: {last.upper()} / {first.upper()} (< 1: {last.upper()} better)")
        written.append(save(fig, out / f"heatmap_{metric}.png"))
    elif len(swept) == 1:
        k = swept[0]
        xs = sorted({r.varied[k] for r in rows})
        fig, ax = plt.subplots(figsize=(6.5, 4.0))
        for c in controllers:
            vals = [
                [r.value(metric) for r in rows if r.controller == c and r.varied[k] == x]
                for x in xs
            ]
            med = [np.median(v) if v else np.nan for v in vals]
            lo = [np.min(v) if v else np.nan for v in vals]
            hi = [np.max(v) if v else np.nan for v in vals]
            color = COLORS.get(c, None)
            ax.plot(xs, med, "o-", color=color, label=LABELS.get(c, c))
            ax.fill_between(xs, lo, hi, color=color, alpha=0.2)
        ax.set_xlabel(k)
        ax.set_ylabel(label)
        ax.legend()
        ax.grid(alpha=0.3)
        fig.tight_layout()
        written.append(save(fig, out / f"vs_{k}_{metric}.png"))
    return written


def _label(v: Any) -> str:
    return f"{v:.3g}" if isinstance(v, (int, float)) else str(v)
