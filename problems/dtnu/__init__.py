"""Disjunctive temporal networks with uncertainty: R-TDC strategies (thesis ch. 6)."""
