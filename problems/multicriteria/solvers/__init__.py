"""The multi-criteria algorithm cores, plain functions with no registry (thesis
§5.2.3): the priced planning MILPs (:mod:`.planning`), the enumeration of Pareto
points (:mod:`.enumeration`) and the feasibility probe of a walk (:mod:`.probe`)."""
