"""Built-in executors, registered through the public hooks like any third party."""

from __future__ import annotations

from collections.abc import Iterable

from maneuver.hookspecs import hookimpl
from maneuver.plugins.executors.local import LocalExecutor, LocalExecutorConfig
from maneuver.specs import ExecutorSpec


@hookimpl
def maneuver_register_executors() -> Iterable[ExecutorSpec]:
    """The local process-pool executor."""
    return [
        ExecutorSpec(name="local", factory=LocalExecutor, config=LocalExecutorConfig,
                     summary="independent jobs on local processes, with a progress line"),
    ]
