"""Learning for the itinerary problem (thesis §3.2-3.3, §4.2): instance encodings,
training-example generators, the GCN model component and its training.

The modules are imported by name, never from here: ``encoding`` and the example
generators need numpy only; ``models`` and the training loop need torch (the
``learn`` extra) and are only imported when a learned component or command is used.
"""
