"""The R-TDC tree search of thesis §6.2.2-§6.2.3 (Algorithm 4) and what it builds on.

"Thesis" in this package means K. Osanlou, *Learning off-road maneuver plans for
autonomous vehicles*, PhD thesis, Université PSL (Paris-Dauphine), 2021.

- :mod:`.rtdc`: the entry, :func:`~.rtdc.solve_rtdc` (strong check, search, unit-wait
  search, widening);
- :mod:`.tree_search`: the AND/OR tree (Figure 6.3) on the generic engine
  :mod:`maneuver.search.and_or`;
- :mod:`.state`: the DTNU node state in integer time units (§6.2.2.1);
- :mod:`.propagation`: constraint propagation with tight bounds (§6.2.3.5);
- :mod:`.coverage`: the coverage test, a dead-node check beyond §6.2.3.6 (a
  constraint no strategy satisfies for every occurrence of its uncontrollables);
- :mod:`.waits`: the wait action, its outcomes and reactive strategies (§6.2.3.1-3);
- :mod:`.leaf`: the DTN leaves, exact or through a temporal backend (§6.2.2.1);
- :mod:`.ordering`: pluggable orders of the d-OR children (§6.2.4);
- :mod:`.strong`: the exact strong-controllability check (§2.6), and
  :mod:`.fixed_schedule`: its schedule written as a strategy;
- :mod:`.extract`: the strategy read off a solved search tree (Definition 4).
"""
