"""Executing and validating R-TDC strategies, independently of the search (thesis §6.2.1).

"Thesis" in this package means K. Osanlou, *Learning off-road maneuver plans for
autonomous vehicles*, PhD thesis, Université PSL (Paris-Dauphine), 2021.

- :mod:`.controller`: the controller agent of §6.2.1.0.1, which executes a
  strategy against one realization of the uncontrollables and checks every
  constraint exactly;
- :mod:`.strategy_validator`: replays a strategy on many adversarial realizations
  (Definition 2: valid for *every* occurrence of the uncontrollables), on the
  realizations :mod:`.critical_durations` lists (the extreme and critical durations
  of each uncontrollable, on one common time scale);
- :mod:`.replay`: the same agent as a forkable state machine on integer times, so
  that the validator shares the replay of a common prefix between realizations (its
  failures, and spot checks of its passes, are replayed again by the controller).

Neither shares code with :mod:`maneuver.problems.dtnu.solvers`: a verdict of the
search is checked by code that could not share its bugs.
"""
