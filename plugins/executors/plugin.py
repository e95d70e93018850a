"""Built-in executors, registered through the public hooks like any third party."""

from __future__ import annotations

from collections.abc import Iterable

from maneuver.hookspecs import hookimpl
from maneuver.plugins.executors.dask_executor import DaskExecutor, DaskExecutorConfig
from maneuver.plugins.executors.local import LocalExecutor, LocalExecutorConfig
from maneuver.specs import ExecutorSpec


@hookimpl
def maneuver_register_executors() -> Iterable[ExecutorSpec]:
    """The local process-pool executor and the Dask one (``maneuver[dist]``)."""
    return [
        ExecutorSpec(name="local", factory=LocalExecutor, config=LocalExecutorConfig,
                     summary="independent jobs on local processes, with a progress line"),
        ExecutorSpec(name="dask", factory=DaskExecutor, config=DaskExecutorConfig,
                     requires=("distributed",), extra="dist",
                     summary="independent jobs on a Dask cluster: a LocalCluster, or "
                             "address=tcp://host:8786"),
    ]
