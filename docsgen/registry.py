"""Every generated block: its name (as in the markers) and the function writing it."""

from __future__ import annotations

from . import maps, motion, robustness
from .tables import SCENARIO_TABLES

#: name -> the function writing the block: the shipped scenarios' (fresh runs) and the
#: shipped studies' (their committed tables, docsgen.studies).
TABLES = {
    **SCENARIO_TABLES,
    "panda-selfmotion": motion.selfmotion,
    "panda-saturation": motion.saturation,
    "panda-slow-mode": motion.slow_mode,
    "tracking": motion.tracking_table,
    "tracking-without-null": motion.tracking_without_null,
    "limits": motion.limits_table,
    "study-map-counts": maps.map_counts,
    "study-gains-counts": maps.gains_counts,
    "study-observer-counts": maps.observer_counts,
    "study-gains-edge": maps.gains_edge,
    "study-gains-agreement": maps.gains_agreement,
    "study-gains-conditions": maps.gains_conditions,
    "study-gains-gap": maps.gains_gap,
    "study-observer-bound": maps.observer_bound,
    "study-observer-edge": maps.observer_edge,
    "study-observer-agreement": maps.observer_agreement,
    "study-robustness-paper": robustness.paper_table,
    "study-robustness-panda": robustness.panda_table,
    "study-robustness-summary": robustness.summary,
    "study-robustness-ratios": robustness.ratios,
    "study-robustness-plant": robustness.plant_effect,
}
