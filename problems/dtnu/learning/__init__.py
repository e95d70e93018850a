"""Learned guidance of the R-TDC tree search (thesis §6.2.4-§6.2.6).

- :mod:`.graph_encoding`: a DTNU at a d-OR node as graph arrays (§6.2.4, Figure 6.5),
  numpy only;
- :mod:`.networks`: the ``"mpnn-dtnu"`` network (the MPNN of
  :mod:`maneuver.plugins.learning.mpnn`), its checkpoints and batched inference;
- :mod:`.mpnn_order`: the child order of MPNN-TS-X (§6.2.6) that visits d-OR children
  by decreasing predicted probability of being R-TDC;
- :mod:`.specs`: the component specs, lazy references only (no numpy, no torch).

torch is the optional ``learn`` extra: only :mod:`.networks` and :mod:`.mpnn_order`'s
solve-time code import it.
"""
