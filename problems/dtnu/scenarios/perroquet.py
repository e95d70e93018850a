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
an R-TDC strategy that executes ``a_1`` at ``t = 15``.  With these values the
maneuver is *strongly* controllable: ``a_{i+1} = a_i + 50`` is ``delta`` after the
latest partner start and ``H_max`` after the earliest, so one fixed schedule
(``a_1 = 15``, ``a_2 = 65``, ...) works whatever the partner does, and the exact
strong check of §2.6 settles it before any tree search.

The reactive variant (:func:`reactive_perroquet`, ``maneuver perroquet --reactive``)
---------------------------------------------------------------------------------

Same vehicles, same window and the same ``delta = 10``, ``Delta_1 = 25``,
``Delta_2 = 65``, ``H_max = 40`` (§6.3), but the partner's crew may halt before it
moves (to look through the gap, say): its start after the AUGV's is either prompt or
held up, the contingency link is ``(a_i, [10, 20] v [40, 50], u_i)``
(:data:`REACTIVE_PARTNER_DURATIONS`, a multi-interval link of Definition 1).  The
constraints are Eq. 1.1 and Eq. 1.2 unchanged.

*No fixed schedule works* (for two pairs or more): Eq. 1.2 asks ``a_{i+1} - u_i in
[10, 40]`` both for ``u_i = a_i + 10`` and for ``u_i = a_i + 50``, i.e.
``a_{i+1} - a_i <= 50`` and ``a_{i+1} - a_i >= 60``.  Two extreme realizations
suffice, so the strong check's first round (every combination of interval ends)
proves it exactly.

*A reactive strategy exists* (an R-TDC one, Definition 3, §6.2.1): the AUGV must
react to when the partner actually starts.

- ``a_1 = 15`` and no other time: ``a_1 <= 15`` by Eq. 1.1, and for ``a_1 < 15`` a
  prompt partner may start at ``u_1 = a_1 + 10 < 25``; the AUGV would then have to
  move in ``[u_1 + 10, u_1 + 40]``, inside ``(15, 65)``: exposed.
- Then ``u_1 in [25, 35] v [55, 65]``.  A prompt partner: the AUGV holds still
  until the exposure ends and moves at ``a_2 = 65 <= u_1 + 40``.  A held-up
  partner: it moves 10 after it, at ``a_2 >= 65``.
- Every later pair: wait until the partner is seen, in waits no longer than 20 (the
  link's interval ends, 10, 20, 40 and 50 after the AUGV's start, are at most 20
  apart), and move 10 after the end of the wait that saw it; ``a_{i+1} - u_i`` is
  then in ``(10, 30]``.  No AUGV move falls in
  the window, since ``a_2 >= 65``.

The search of ``dtnu/ts`` finds such a strategy with the wait rules of §6.2.3.2
(no widening needed) and the independent validator replays it; the strong check
reports ``not_strong``.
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


REACTIVE_PARTNER_DURATIONS: tuple[tuple[int, int], ...] = ((10, 20), (40, 50))
"""The partner's start after the AUGV's in :func:`reactive_perroquet`: prompt
(10-20) or held up (40-50)."""

REACTIVE_PARAMETERS: dict[str, int] = {
    "delta": 10, "delta1": 25, "delta2": 65, "hmax": 40,
}
"""The values of §6.3 that :func:`reactive_perroquet` keeps (``D_max`` gives way to
:data:`REACTIVE_PARTNER_DURATIONS`)."""


def _finite(value: object, name: str) -> Time:
    try:
        time = to_time(value)
    except ValueError as exc:
        raise ValueError(f"perroquet: {name}: {exc}") from None
    if not is_finite(time):
        raise ValueError(f"perroquet: {name} must be finite, got {value!r}")
    return time


def perroquet(pairs: int, delta: object, delta1: object, delta2: object, dmax: object,
              hmax: object, *, start: object = 0, name: str | None = None,
              partner_durations: tuple[tuple[object, object], ...] | None = None) -> DTNU:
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

    ``partner_durations`` replaces the link's ``[delta, dmax]`` by these intervals
    (ordered, within ``[delta, dmax]``): the reactive variant's partner.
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
    durations = _durations(partner_durations, d, d_max)
    links = [ContingencyLink(a, durations, u, label=f"{u} follows {a}")
             for a, u in zip(augv, partner, strict=True)]
    if name is None:
        name = (f"perroquet-{pairs}"
                f"(delta={delta}, delta1={delta1}, delta2={delta2}, dmax={dmax}, hmax={hmax})")
    return build_dtnu(augv, partner, constraints, links, name=name)


def _durations(given: tuple[tuple[object, object], ...] | None, d: Time, d_max: Time
               ) -> tuple[tuple[Time, Time], ...]:
    """The link's intervals: ``[delta, dmax]``, or ``given`` checked (ordered, each
    ``low <= high``, all within ``[delta, dmax]``)."""
    if given is None:
        return ((d, d_max),)
    pieces = tuple((_finite(low, "partner_durations"), _finite(high, "partner_durations"))
                   for low, high in given)
    ends = [b for piece in pieces for b in piece]
    if not pieces or ends != sorted(ends) or ends[0] < d or ends[-1] > d_max:
        raise ValueError(f"perroquet: partner_durations must be ordered intervals within "
                         f"[delta, dmax] = [{d}, {d_max}], got {given!r}")
    return pieces


def reactive_perroquet(pairs: int, *, start: object = 0, name: str | None = None) -> DTNU:
    """The reactive variant of the module's docstring for ``pairs`` >= 2 movement
    pairs: not strongly controllable, R-TDC controllable (the AUGV starts at 15 and
    then follows the partner as it is seen)."""
    if not isinstance(pairs, int) or isinstance(pairs, bool) or not 2 <= pairs <= MAX_PAIRS:
        raise ValueError(f"perroquet: the reactive variant needs pairs in 2..{MAX_PAIRS} (one "
                         f"pair has no Eq. 1.2 to break a fixed schedule), got {pairs!r}")
    p = REACTIVE_PARAMETERS
    dmax = REACTIVE_PARTNER_DURATIONS[-1][1]
    if name is None:
        pieces = " v ".join(f"[{x}, {y}]" for x, y in REACTIVE_PARTNER_DURATIONS)
        name = (f"perroquet-reactive-{pairs}(delta={p['delta']}, delta1={p['delta1']}, "
                f"delta2={p['delta2']}, hmax={p['hmax']}, partner {pieces})")
    return perroquet(pairs, p["delta"], p["delta1"], p["delta2"], dmax, p["hmax"],
                     start=start, name=name, partner_durations=REACTIVE_PARTNER_DURATIONS)
