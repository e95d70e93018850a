"""The component specs of the DTNU's learned guidance, with lazy references only.

Why a module of its own: the DTNU plugin registers these when ``maneuver --help``
lists components, which must import neither numpy nor torch
(``tests/framework/test_lazy_registration.py``); :mod:`.networks` and
:mod:`.mpnn_order` re-export them.
"""

from __future__ import annotations

from maneuver.plugins.learning.requirements import NEEDS_TORCH
from maneuver.specs import ChildOrderSpec, Lazy, ModelSpec, lazy

PROBLEM = "dtnu"
#: The architecture of the thesis' MPNN on the graph encoding of
#: :mod:`maneuver.problems.dtnu.learning.graph_encoding`.
ARCHITECTURE = "mpnn-dtnu"
MODEL_NAME = "mpnn_dtnu"
ORDER_NAME = "mpnn_order"


def _ref(target: str) -> Lazy:
    return lazy(f"maneuver.problems.dtnu.learning.{target}")


def model_specs() -> list[ModelSpec]:
    """The ``[model]`` component ``mpnn_dtnu`` (a checkpoint of ``"mpnn-dtnu"``)."""
    return [ModelSpec(name=MODEL_NAME, factory=_ref("networks:load_dtnu_model"),
                      config=lazy("maneuver.plugins.learning.models:ModelOptions"),
                      applies_to=(PROBLEM,), **NEEDS_TORCH,
                      architecture=ARCHITECTURE,
                      summary="MPNN predicting which d-OR children are R-TDC (§6.2.4)")]


def child_order_specs() -> list[ChildOrderSpec]:
    """The child order ``mpnn_order`` of MPNN-TS-X (§6.2.6)."""
    return [ChildOrderSpec(name=ORDER_NAME, factory=_ref("mpnn_order:mpnn_order"),
                           config=_ref("mpnn_order:MpnnOrderOptions"), applies_to=(PROBLEM,),
                           **NEEDS_TORCH, uses_model=True,
                           model_architectures=(ARCHITECTURE,),
                           summary="d-OR children by decreasing MPNN probability down to "
                                   "max_depth, progress-first below (MPNN-TS-X, §6.2.6)")]
