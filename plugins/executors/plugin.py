"""Built-in executors, registered through the public hooks like any third party.

Lazy references (:func:`~maneuver.specs.lazy`): listing them imports neither.
"""

from __future__ import annotations

from collections.abc import Iterable

from maneuver.hookspecs import hookimpl
from maneuver.specs import ExecutorSpec, lazy

LOCAL = "maneuver.plugins.executors.local"
DASK = "maneuver.plugins.executors.dask_executor"


@hookimpl
def maneuver_register_executors() -> Iterable[ExecutorSpec]:
    """The local process-pool executor and the Dask one (``maneuver[dist]``)."""
    return [
        ExecutorSpec(name="local", factory=lazy(f"{LOCAL}:LocalExecutor"),
                     config=lazy(f"{LOCAL}:LocalExecutorConfig"),
                     summary="independent jobs on local processes, with a progress line"),
        ExecutorSpec(name="dask", factory=lazy(f"{DASK}:DaskExecutor"),
                     config=lazy(f"{DASK}:DaskExecutorConfig"),
                     requires=("distributed",), extra="dist",
                     summary="independent jobs on a Dask cluster: a LocalCluster, or "
                             "address=tcp://host:8786"),
    ]
