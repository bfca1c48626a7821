"""Figures of a study, a module per figure kind: :mod:`.maps` (``kind = "map"``: the
outcome over two swept fields, the simulated edge, the conditions of ``[check]``),
:mod:`.outcomes` (``"outcomes"``: the share of each outcome per sweep and controller)
and :mod:`.distributions` (``"distributions"``: metrics over the runs, the controllers
side by side); :mod:`.common` holds what they share.

The ``plot_*`` functions draw on a given :class:`matplotlib.axes.Axes` and return it;
the ``figure_*`` functions build a whole figure, :func:`save_figures` writes a study's.
As nsctrl.plots: the object-oriented API only, nothing shown.
"""

from __future__ import annotations

from .common import OUTCOME_COLOURS, STABLE, grid, metric_values
from .distributions import figure_distributions, plot_distributions
from .maps import figure_map, plot_conditions, plot_edge, plot_metric_map, plot_outcome_map
from .outcomes import figure_outcomes, plot_outcome_shares

__all__ = ["OUTCOME_COLOURS", "STABLE", "grid", "metric_values", "plot_outcome_map", "plot_edge",
           "plot_conditions", "plot_metric_map", "figure_map", "plot_outcome_shares", "figure_outcomes",
           "plot_distributions", "figure_distributions", "save_figures"]

def save_figures(prepared, table, out, fmt: str = "png") -> list:
    """Write each figure of the study as ``<out>/<name>.<fmt>``; the paths."""
    from pathlib import Path

    from ...io import save_figure

    study = prepared.study
    region = None
    if study.check is not None and study.check.region == "base" and prepared.base.region is not None:
        region = len(prepared.base.region)
    paths = []
    for spec in study.figures:
        path = Path(out) / f"{spec.name}.{fmt}"
        if spec.kind == "outcomes":
            fig = figure_outcomes(study, table, spec)
        elif spec.kind == "distributions":
            fig = figure_distributions(study, table, spec)
        else:
            fig = figure_map(study, table, spec, region)
        save_figure(fig, path)
        paths.append(path)
    return paths
