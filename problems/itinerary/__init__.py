"""Itinerary with mandatory nodes (thesis ch. 3-4).

The shortest walk from a start to a destination through every mandatory node of a
weighted graph: the model and its files, the per-graph shortest paths, the exact
solvers and their stack components.

"thesis §..." in this package refers to
K. Osanlou, *Learning off-road maneuver plans for autonomous vehicles*,
PhD thesis, Université PSL (Paris-Dauphine), 2021 (chapters 3-4; Appendix B for 2-opt).
"""
