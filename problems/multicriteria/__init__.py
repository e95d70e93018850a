"""The multi-criteria itinerary with learned autonomous feasibility (thesis ch. 5).

Built on the itinerary problem (its graph model, generators and shortest paths, through
the modules it lists as public).  Implemented so far: the terrain and weather simulator
(§5.2.1: :mod:`.weather`, :mod:`.terrain`, :mod:`.simulator`), the learned
feasibility (§5.2.2: :mod:`.learning`, ``maneuver train feasibility``) and the
planning of §5.2.3 (:mod:`.mission`, :mod:`.planning`, :mod:`.solvers`: PCO, PCMCO,
the Pareto front).  Not yet: the extra constraint types of §7.2 and the benchmark of
§5.2.4 (docs/problems/multicriteria.md).

"thesis" means K. Osanlou, *Learning off-road maneuver plans for autonomous vehicles*,
PhD thesis, Université PSL (Paris-Dauphine), 2021.
"""
