"""Temporal backends as components (``[backend] name = "dtn_auto"`` in a stack).

Each factory returns a :class:`TemporalBackend`: a name and ``solve(dtn, deadline)
-> DTNSolution``, the call the R-TDC search makes at its DTN leaves (thesis
§6.2.2.1).  Registered through the public hook like any third-party plugin.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from maneuver.hookspecs import hookimpl
from maneuver.specs import BackendSpec, CapabilitySpec, Lazy, lazy

if TYPE_CHECKING:
    from maneuver.budget import Deadline
    from maneuver.plugins.backends.temporal.model import DTN, DTNSolution

COMPONENTS = "maneuver.plugins.backends.temporal.components"
#: What the SAT backend needs (:mod:`.sat` reads them from here, so that listing the
#: backends imports no solver).
SAT_MODULES = ("pysat",)
SAT_EXTRA = "sat"


def _component(name: str) -> Lazy:
    return lazy(f"{COMPONENTS}:{name}")

DTN_CAPABILITY = "dtn"
"""Capability: ``solve(dtn, deadline) -> DTNSolution`` on disjunctive temporal networks."""


@runtime_checkable
class DtnBackend(Protocol):
    """What the factory of a ``[backend]`` with capability ``"dtn"`` returns."""

    name: str

    def solve(self, dtn: DTN, deadline: Deadline | None = None) -> DTNSolution: ...


@hookimpl
def maneuver_register_capabilities() -> Iterable[CapabilitySpec]:
    """``dtn``: a backend object with ``solve(dtn, deadline)`` (:class:`DtnBackend`)."""
    return [CapabilitySpec(name=DTN_CAPABILITY, factory=DtnBackend,
                           summary="disjunctive temporal networks: solve(dtn, deadline)")]


@hookimpl
def maneuver_register_backends() -> Iterable[BackendSpec]:
    """The exact STN backend and the three DTN backends (thesis §2.6, §6.2.2.1)."""
    return [
        BackendSpec(name="stn", capabilities=(DTN_CAPABILITY,),
                    factory=_component("stn_backend"),
                    config=_component("StnOptions"),
                    summary="simple temporal networks, exactly (Bellman-Ford on integers)"),
        BackendSpec(name="dtn_milp", capabilities=(DTN_CAPABILITY,),
                    factory=_component("dtn_milp_backend"),
                    config=_component("DtnMilpOptions"),
                    requires=("highspy",),
                    summary="disjunctive temporal networks by big-M MILP on HiGHS, "
                            "verified exactly"),
        BackendSpec(name="dtn_sat", capabilities=(DTN_CAPABILITY,),
                    factory=_component("dtn_sat_backend"),
                    config=_component("DtnSatOptions"),
                    requires=SAT_MODULES, extra=SAT_EXTRA,
                    summary="disjunctive temporal networks by lazy SAT modulo difference "
                            "logic (python-sat)"),
        BackendSpec(name="dtn_auto", capabilities=(DTN_CAPABILITY,),
                    factory=_component("dtn_auto_backend"),
                    config=_component("DtnAutoOptions"),
                    requires=("highspy",),
                    summary="STN fast path, else the faster DTN backend available"),
    ]
