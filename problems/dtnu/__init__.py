"""Disjunctive temporal networks with uncertainty: R-TDC strategies (thesis ch. 6).

"Thesis" in this package means K. Osanlou, *Learning off-road maneuver plans for
autonomous vehicles*, PhD thesis, Université PSL (Paris-Dauphine), 2021.
Its sections, definitions, algorithms, figures and listings are what every "§",
"Definition", "Algorithm", "Figure" and "Listing" of this package refers to.

The folder by role:

- :mod:`.model` (the DTNU of Definition 1), :mod:`.instance_checks` (is a DTNU well
  formed), :mod:`.status` (the statuses of a DTNU result), :mod:`.generators` (the
  random DTNUs of §6.2.5);
- :mod:`.formats`: reading and writing DTNU files;
- :mod:`.solvers`: the algorithm cores, the R-TDC tree search and the
  strong-controllability check;
- :mod:`.strategies`: the strategy of Definition 4 and its text form (Listing 6.1);
- :mod:`.execution`: the independent controller that executes a strategy, and the
  strategy validator built on it;
- :mod:`.scenarios`: the perroquet maneuver (§1.1.3, §6.3);
- :mod:`.components`: the search as a stack component and its child orders;
  :mod:`.plugin`, :mod:`.cli`: the framework side;
- :mod:`.experiments`: the benchmarks of §6.2.6 and §6.3 (``maneuver bench dtnu``,
  with ``--guided`` the MPNN-TS comparison) and the thesis' figures printed beside
  them.
"""

from maneuver.module_aliases import install_module_aliases

#: Module names of the previous release, kept for one release (docs/architecture.md,
#: "Deprecated module names").
MOVED_MODULES = {
    f"{__name__}.learning.models": f"{__name__}.learning.networks",
    f"{__name__}.search": f"{__name__}.solvers",
    **{f"{__name__}.search.{name}": f"{__name__}.solvers.{name}"
       for name in ("extract", "fixed_schedule", "leaf", "ordering", "propagation", "rtdc",
                    "state", "strong", "tree_search", "waits")},
    f"{__name__}.solver": f"{__name__}.components.solver",
    f"{__name__}.generator": f"{__name__}.generators",
}
install_module_aliases(MOVED_MODULES, release="maneuver 0.3")
