"""R-TDC strategies (thesis Definition 4) and their text form (thesis Listing 6.1).

"Thesis" in this package means K. Osanlou, *Learning off-road maneuver plans for
autonomous vehicles*, PhD thesis, Université PSL (Paris-Dauphine), 2021.

- :mod:`.tree`: :class:`~.tree.StrategyNode`, the strategy as a shared DAG, and its
  plain-data (JSON) form;
- :mod:`.text`: a strategy printed as Listing 6.1 of §6.3.
"""
