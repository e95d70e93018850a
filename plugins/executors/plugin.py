"""Built-in executors, registered through the public hooks like any third party.

Lazy references (:func:`~maneuver.specs.lazy_under`): listing them imports neither.
"""

from __future__ import annotations

from collections.abc import Iterable

from maneuver.hookspecs import hookimpl
from maneuver.specs import ExecutorSpec, lazy_under

#: ``"module:name"`` under this package, imported when first used.
_ref = lazy_under("maneuver.plugins.executors")


@hookimpl
def maneuver_register_executors() -> Iterable[ExecutorSpec]:
    """The local process-pool executor and the Dask one (``maneuver[dist]``)."""
    return [
        ExecutorSpec(name="local", factory=_ref("local:LocalExecutor"),
                     config=_ref("local:LocalExecutorConfig"),
                     summary="independent jobs on local processes, with a progress line"),
        ExecutorSpec(name="dask", factory=_ref("dask_executor:DaskExecutor"),
                     config=_ref("dask_executor:DaskExecutorConfig"),
                     requires=("distributed",), extra="dist",
                     summary="independent jobs on a Dask cluster: a LocalCluster, or "
                             "address=tcp://host:8786"),
    ]
