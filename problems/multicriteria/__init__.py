"""The multi-criteria itinerary with learned autonomous feasibility (thesis ch. 5).

Built on the itinerary problem (its graph model, generators and shortest paths, through
the modules it lists as public).  The folder by role:

- :mod:`.model`: the mission of §5.2.3 (a graph, its terrain and weather, the
  criteria's weights) and its file; :mod:`.criteria`: distance and feasibility;
- :mod:`.weather`, :mod:`.terrain`, :mod:`.simulator`: the terrain and weather
  simulator of §5.2.1 that labels the training data;
- :mod:`.learning`: the feasibility MLP of §5.2.2 (``maneuver train feasibility``);
- :mod:`.solvers`: the cores of §5.2.3 (PCO, PCMCO, the Pareto front);
  :mod:`.components`: the same as stack components, and the model component;
- :mod:`.experiments`: the benchmark of §5.2.4 (thesis Tables 5.1-5.2);
- :mod:`.plugin`, :mod:`.cli`: the framework side (loading, printing, the
  generator and the demo on the command line).

"thesis" means K. Osanlou, *Learning off-road maneuver plans for autonomous vehicles*,
PhD thesis, Université PSL (Paris-Dauphine), 2021.
"""

from maneuver.module_aliases import install_module_aliases

#: Module names of the previous release, kept for one release (docs/architecture.md,
#: "Deprecated module names").
MOVED_MODULES = {
    f"{__name__}.learning.models": f"{__name__}.learning.networks",
    f"{__name__}.mission": f"{__name__}.model",
    f"{__name__}.generate_cli": f"{__name__}.cli",
    f"{__name__}.results": f"{__name__}.cli",
    f"{__name__}.model_loading": f"{__name__}.components.feasibility_model",
    **{f"{__name__}.{name}": f"{__name__}.solvers.{name}"
       for name in ("planning", "enumeration", "probe")},
}
install_module_aliases(MOVED_MODULES, release="maneuver 0.3")
