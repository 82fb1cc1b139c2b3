"""Figures of sweep results: heat maps of an E_A ratio over two axes, and E_A
distributions over random draws."""

from __future__ import annotations

import numpy as np
import pandas as pd

from apfc.controllers.registry import label  # the controllers' labels, one registry
from apfc.sweep.results import FINISHED  # finished runs, lost tracking or not


def ratio_table(frame: pd.DataFrame, x: str, y: str, numerator: str, denominator: str,
                plant: str | None = None) -> pd.DataFrame:
    """E_A(numerator) / E_A(denominator) at each (y, x) point (rows y, columns x); NaN where
    either run did not finish. Other axes, if any, are summarised by their median."""
    rows = frame if plant is None else frame[frame["plant"] == plant]
    values = rows.assign(E=rows["E_A"].where(rows["status"].isin(FINISHED)))
    axes = [c for c in (x, y)]
    point = [c for c in values.columns if c in _point_columns(frame)]
    pivot = values.set_index(point + ["controller"])["E"].unstack("controller")
    ratio = (pivot[numerator] / pivot[denominator]).rename("ratio").reset_index()
    return ratio.groupby(axes[::-1])["ratio"].median().unstack(x)


def _point_columns(frame: pd.DataFrame) -> list[str]:
    from apfc.sweep.results import FLOAT_COLUMNS, LIST_COLUMNS

    fixed = {"run_id", "controller", "plant", "status", "message", "worker", *FLOAT_COLUMNS, *LIST_COLUMNS}
    return [c for c in frame.columns if c not in fixed] + ["plant"]


def heatmap(ax, table: pd.DataFrame, title: str, x_label: str, y_label: str,
            x_ticks=None, y_ticks=None, limit: float = 30.0):
    """One ratio map on `ax`: log colour scale centred on 1 (blue: the numerator wins),
    each cell annotated; grey with 'div' where a run diverged."""
    from matplotlib.colors import LogNorm

    data = table.to_numpy(dtype=float)
    masked = np.ma.masked_invalid(data)
    cmap = _cmap()
    image = ax.imshow(masked, origin="lower", aspect="auto", cmap=cmap,
                      norm=LogNorm(vmin=1 / limit, vmax=limit))
    for (i, j), value in np.ndenumerate(data):
        text = "div" if not np.isfinite(value) else f"{value:.2f}"
        ax.text(j, i, text, ha="center", va="center", fontsize=7,
                color="black" if not np.isfinite(value) or 0.2 < value < 5 else "white")
    ax.set_xticks(range(data.shape[1]))
    ax.set_xticklabels(x_ticks if x_ticks is not None else [f"{v:.3g}" for v in table.columns],
                       rotation=45, fontsize=7)
    ax.set_yticks(range(data.shape[0]))
    ax.set_yticklabels(y_ticks if y_ticks is not None else [f"{v:.3g}" for v in table.index],
                       fontsize=7)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.set_title(title, fontsize=9)
    return image


def _cmap():
    import matplotlib

    return matplotlib.colormaps["RdBu_r"].with_extremes(bad="0.75")


def ratio_maps(frame: pd.DataFrame, x: str, y: str, pairs, x_label: str, y_label: str,
               x_ticks=None, y_ticks=None, suptitle: str = "", marks=None):
    """A row of heat maps, one per (numerator, denominator) pair. `marks`: optional
    (row, column) cells outlined on each map (e.g. those inside the paper's conditions)."""
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, len(pairs), figsize=(4.6 * len(pairs), 4.2),
                                constrained_layout=True)
    axes = np.atleast_1d(axes)
    for ax, (numerator, denominator) in zip(axes, pairs):
        table = ratio_table(frame, x, y, numerator, denominator)
        image = heatmap(ax, table, f"E_A {label(numerator)} / {label(denominator)}",
                        x_label, y_label, x_ticks, y_ticks)
        for row, column in marks or ():
            ax.add_patch(plt.Rectangle((column - 0.5, row - 0.5), 1, 1, fill=False, lw=1.4,
                                       ls="--", color="black"))
    colorbar(figure, image, axes, "ratio (< 1: the first wins)")
    if suptitle:
        figure.suptitle(suptitle, fontsize=10)
    return figure


def colorbar(figure, image, axes, label: str):
    """The colour bar of `heatmap`'s log ratio scale beside `axes` (one axes or an array of
    them), labelled `label`, ticked at 1/30, 0.1, 0.3, 1, 3, 10 and 30 (3 significant digits,
    no minor ticks). `image` is what heatmap returned. Returns the Colorbar."""
    from matplotlib.ticker import FixedLocator, FuncFormatter

    bar = figure.colorbar(image, ax=axes, shrink=0.9, label=label)
    bar.ax.yaxis.set_major_locator(FixedLocator([1 / 30, 0.1, 0.3, 1, 3, 10, 30]))
    bar.ax.yaxis.set_minor_locator(FixedLocator([]))
    bar.ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))
    return bar


def distributions(frames: dict[str, pd.DataFrame], controllers, suptitle: str = ""):
    """Per robot (one panel each): violin + box plots of log10 E_A of the finished runs per
    controller, with the share of runs that diverged under each label."""
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, len(frames), figsize=(5.2 * len(frames), 4.2),
                                constrained_layout=True, squeeze=False)
    for ax, (robot, frame) in zip(axes[0], frames.items()):
        data, labels = [], []
        for controller in controllers:
            rows = frame[frame["controller"] == controller]
            ok = rows.loc[rows["status"].isin(FINISHED), "E_A"].to_numpy()
            diverged = 100 * (rows["status"] == "diverged").mean() if len(rows) else np.nan
            errors = 100 * (rows["status"] == "error").mean() if len(rows) else np.nan
            data.append(np.log10(ok) if len(ok) else np.array([np.nan]))
            labels.append(f"{label(controller)}\n{len(rows)} runs\n{diverged:.1f} % diverged"
                          + (f"\n{errors:.1f} % error" if errors else ""))
        positions = np.arange(1, len(data) + 1)
        finite = [d[np.isfinite(d)] for d in data]
        plotted = [i for i, d in enumerate(finite) if d.size > 1]
        if plotted:
            ax.violinplot([finite[i] for i in plotted], positions=positions[plotted],
                          showextrema=False)
            ax.boxplot([finite[i] for i in plotted], positions=positions[plotted], widths=0.15,
                       showfliers=True, flierprops={"markersize": 2})
        ax.set_xticks(positions)
        ax.set_xticklabels(labels, fontsize=8)
        ax.set_ylabel("log10 E_A (finished runs)")
        ax.set_title(robot, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    if suptitle:
        figure.suptitle(suptitle, fontsize=10)
    return figure


def save(figure, path) -> str:
    import matplotlib.pyplot as plt
    from pathlib import Path

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return str(path)
