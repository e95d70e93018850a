"""Experiments, not the solving library: DTNU experiments: benchmarks B1-B3 (thesis
Figures 6.7-6.9) and where their files are found, the guided search benchmark (its
plan, run and report), the generated benchmark families and the thesis' figures
printed beside ours.

Nothing in the library imports this package (a test reads the sources): the
``maneuver bench`` and ``maneuver train`` commands reach it through the plugin's
lazy references.
"""
