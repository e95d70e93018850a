"""Itinerary with mandatory nodes (thesis ch. 3-4).

The shortest walk from a start to a destination through every mandatory node of a
weighted graph: the model and its files, the per-graph shortest paths, the exact
solvers and their stack components.

"thesis §..." in this package refers to
K. Osanlou, *Learning off-road maneuver plans for autonomous vehicles*,
PhD thesis, Université PSL (Paris-Dauphine), 2021 (chapters 3-4; Appendix B for 2-opt).
"""

from maneuver.module_aliases import install_module_aliases

#: Module names of the previous release, kept for one release (docs/architecture.md,
#: "Deprecated module names").
MOVED_MODULES = {
    f"{__name__}.learning.models": f"{__name__}.learning.networks",
    **{f"{__name__}.{name}": f"{__name__}.paths.{name}"
       for name in ("shortest_paths", "terminal_paths", "path_table", "mission_paths",
                    "terminals", "reduction", "prepared")},
    **{f"{__name__}.{name}": f"{__name__}.formats.{name}"
       for name in ("io", "json_files")},
    f"{__name__}.graph_formats": (f"{__name__}.formats.graph_formats",
                                  f"{__name__}.maps.loading"),
    f"{__name__}.map_missions": f"{__name__}.maps.missions",
}
install_module_aliases(MOVED_MODULES, release="maneuver 0.3")
