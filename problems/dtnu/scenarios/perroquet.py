"""The perroquet convoy maneuver as a DTNU (thesis §1.1.3, Eq. 1.1-1.3; §6.3).

An AUGV and its manned partner vehicle (PV) move one at a time, each movement
taking ``delta``.  The AUGV's movements ``a_1 .. a_n`` are controllable, the PV's
``u_1 .. u_n`` uncontrollable.  A gap in a grove exposes the convoy between
``t + Delta_1`` and ``t + Delta_2``, and the AUGV must stand still throughout, so each
of its movements ``[a_i, a_i + delta]`` lies before ``t + Delta_1`` or starts at
``t + Delta_2`` or later:

* Eq. 1.1: ``a_1 in [t, t + Delta_1 - delta]`` (``a_1`` only before the exposure, so
  that the vehicles may not trivially wait for it to pass) and, for ``i >= 2``,
  ``a_i in [t, t + Delta_1 - delta]  or  a_i in [t + Delta_2, +inf]``;
* Eq. 1.2: ``a_{i+1} - u_i in [delta, H_max]`` (the AUGV moves at least ``delta``
  after the PV started, so the PV has stopped, and at most ``H_max`` after);
* Eq. 1.3: the contingency links ``(a_i, [delta, D_max], u_i)``: the PV starts
  once the AUGV has stopped and at most ``D_max`` after the AUGV started.

§6.3 solves ``n = 3`` with ``delta = 10``, ``Delta_1 = 25``, ``Delta_2 = 65``,
``D_max = H_max = 40`` and ``t = 0`` (:data:`THESIS_PARAMETERS`); Listing 6.1 shows
an R-TDC strategy that executes ``a_1`` at ``t = 15``.
"""

from __future__ import annotations

from maneuver.plugins.backends.temporal.time_values import INF, Time, is_finite, to_time
from maneuver.problems.dtnu.instance_checks import build_dtnu
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink

MAX_PAIRS = 1000
"""The most movement pairs :func:`perroquet` builds (the thesis solves up to 30; the
numbers obey the DTNU limits of docs/file-formats.md)."""

THESIS_PARAMETERS: dict[str, int] = {
    "pairs": 3, "delta": 10, "delta1": 25, "delta2": 65, "dmax": 40, "hmax": 40,
}
"""The values of thesis §6.3 for the scenario of Figure 1.6 (with ``t = 0``)."""


def _finite(value: object, name: str) -> Time:
    try:
        time = to_time(value)
    except ValueError as exc:
        raise ValueError(f"perroquet: {name}: {exc}") from None
    if not is_finite(time):
        raise ValueError(f"perroquet: {name} must be finite, got {value!r}")
    return time


def perroquet(pairs: int, delta: object, delta1: object, delta2: object, dmax: object,
              hmax: object, *, start: object = 0, name: str | None = None) -> DTNU:
    """The DTNU of Eq. 1.1-1.3 for ``pairs`` AUGV/PV movement pairs.

    ``delta`` is the duration of one movement, ``[start + delta1, start + delta2]``
    the exposure window, ``dmax`` and ``hmax`` the latest start of the PV after the
    AUGV's movement and of the AUGV after the PV's.  Timepoints are ``a1 .. an``
    (controllable) and ``u1 .. un`` (uncontrollable).  Numbers may be ints, strings
    or fractions (converted exactly).  Raises ``ValueError`` on parameters that
    make no maneuver: ``pairs`` not in ``1..MAX_PAIRS``, a value beyond the number
    limits of :func:`~maneuver.plugins.backends.temporal.time_values.to_time`,
    ``delta < 0``, ``delta1 < delta`` (no time to
    move before the exposure), ``delta2 < delta1``, ``dmax < delta``, ``hmax < delta``.
    """
    if not isinstance(pairs, int) or isinstance(pairs, bool) or not 1 <= pairs <= MAX_PAIRS:
        raise ValueError(f"perroquet: pairs must be an integer in 1..{MAX_PAIRS}, "
                         f"got {pairs!r}")
    d = _finite(delta, "delta")
    first, second = _finite(delta1, "delta1"), _finite(delta2, "delta2")
    d_max, h_max, t = _finite(dmax, "dmax"), _finite(hmax, "hmax"), _finite(start, "start")
    if d < 0:
        raise ValueError(f"perroquet: delta must be >= 0, got {delta!r}")
    if first < d:
        raise ValueError(f"perroquet: delta1 ({delta1!r}) leaves no time for a movement of "
                         f"delta ({delta!r}) before the exposure")
    if second < first:
        raise ValueError(f"perroquet: the exposure window ends (delta2={delta2!r}) before "
                         f"it starts (delta1={delta1!r})")
    if d_max < d or h_max < d:
        raise ValueError(f"perroquet: dmax ({dmax!r}) and hmax ({hmax!r}) must be >= "
                         f"delta ({delta!r})")
    augv = [f"a{i}" for i in range(1, pairs + 1)]
    partner = [f"u{i}" for i in range(1, pairs + 1)]
    before = (t, t + first - d)
    after = (t + second, INF)
    constraints: list[Constraint] = [
        Constraint((Conjunct("a1", None, *before),), label="a1 ends before the exposure")]
    constraints += [
        Constraint((Conjunct(a, None, *before), Conjunct(a, None, *after)),
                   label=f"{a} avoids the exposure")
        for a in augv[1:]]
    constraints += [
        Constraint((Conjunct(augv[i + 1], partner[i], d, h_max),),
                   label=f"{augv[i + 1]} follows {partner[i]}")
        for i in range(pairs - 1)]
    links = [ContingencyLink(a, ((d, d_max),), u, label=f"{u} follows {a}")
             for a, u in zip(augv, partner, strict=True)]
    if name is None:
        name = (f"perroquet-{pairs}"
                f"(delta={delta}, delta1={delta1}, delta2={delta2}, dmax={dmax}, hmax={hmax})")
    return build_dtnu(augv, partner, constraints, links, name=name)
