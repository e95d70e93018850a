"""Shortest paths of a mission (thesis §3.3.4).

:func:`~.mission_paths.mission_paths` is the one entry point: it says which table a
solve gets (the cached all-pairs matrices of :mod:`.shortest_paths` on a small graph,
the terminals' single-source rows of :mod:`.terminal_paths` on a large one), both read
through :class:`~.path_table.PathTable`; on a dense graph the rows run on the arcs
that lie on some shortest path (:mod:`.pruning`).  :mod:`.terminals` and :mod:`.reduction` turn
the table into the terminal cost matrix every order-based solver works on;
:mod:`.prepared` is the per-mission preparation shared by every solver.
"""
