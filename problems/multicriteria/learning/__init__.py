"""Learned autonomous feasibility (thesis §5.2.2): the data set of simulated missions
(:mod:`.dataset`), the MLP and its logistic-regression baseline (:mod:`.networks`), their
training (:mod:`.training`) and ``maneuver train feasibility`` (:mod:`.trainer_cli`).

Importing this package imports nothing heavy: torch is needed by :mod:`.networks` and
:mod:`.training` only (the ``learn`` extra).
"""
