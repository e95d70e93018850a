"""The statuses a DTNU result may carry (thesis §6.2, Definitions 3-4).

They are the DTNU problem's, not the framework's: the plugin declares them on its
:class:`~maneuver.specs.ProblemSpec` (``statuses``), and what each one proves is
stated in ``stats.proof`` of every result (docs/problems/dtnu.md, "What each
verdict proves").
"""

from __future__ import annotations

from enum import StrEnum


class DtnuStatus(StrEnum):
    """What a DTNU result proves: a validated R-TDC strategy (``controllable``), no
    strategy of the class the search explores (``not_controllable``), or nothing
    (``unknown``: budget spent, undecided leaf, or a strategy the validator rejected).
    """

    CONTROLLABLE = "controllable"
    NOT_CONTROLLABLE = "not_controllable"
    UNKNOWN = "unknown"


#: Every DTNU status, for ``ProblemSpec.statuses``.
STATUSES: tuple[str, ...] = tuple(DtnuStatus)

#: The statuses that decide a DTNU (a benchmark counts these as solved).
DECIDED: tuple[str, ...] = (DtnuStatus.CONTROLLABLE.value, DtnuStatus.NOT_CONTROLLABLE.value)
