"""Experiments, not the solving library: multi-criteria experiments: PCO against MLP +
PCMCO per weather class (thesis Tables 5.1-5.2) and its report.

Nothing in the library imports this package (a test reads the sources): the
``maneuver bench`` and ``maneuver train`` commands reach it through the plugin's
lazy references.
"""
