"""The multi-criteria stack adapters: the PCO, PCMCO and Pareto solvers as stack
components over the cores of :mod:`maneuver.problems.multicriteria.solvers`, and the
feasibility model component (thesis §5.2.2-§5.2.3)."""
