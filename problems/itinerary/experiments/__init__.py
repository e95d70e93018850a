"""Experiments, not the solving library: itinerary's experiments: benchmarks (thesis
Tables 3.5 and 4.2, the large-|M| scaling, guided stacks, the HTTP service under
load), their reports and the thesis' figures printed beside ours.

Nothing in the library imports this package (a test reads the sources): the
``maneuver bench`` and ``maneuver train`` commands reach it through the plugin's
lazy references.
"""
