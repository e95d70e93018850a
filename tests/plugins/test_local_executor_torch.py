"""Forked workers after torch ran in the caller: each worker gets one torch thread.

Without it a worker forked after a parallel torch operation may wait forever on the
OpenMP pool it inherited (seen with a learned child order loaded by the caller, then
``--workers 2``).  Run in a subprocess with a time-out so a regression fails instead
of hanging the suite.
"""

from __future__ import annotations

import subprocess
import sys

from maneuver.testing import needs_extra

needs_extra("torch", "learn")

SCRIPT = """
import torch
torch.set_num_threads(2)
x = torch.randn(400, 400)
(x @ x).sum()  # the caller's OpenMP pool is now running
from maneuver.plugin_host import build_plugin_host
from maneuver.executors import build_executor
from maneuver.plugins.executors.local import worker_start

def job(size):
    import torch
    y = torch.randn(size, size)
    return (torch.get_num_threads(), float((y @ y).abs().sum() > 0))

if __name__ == "__main__":
    executor = build_executor(build_plugin_host(), "local", {"workers": 2}, source="test",
                              defaults={"progress": False})
    print(sorted(executor.map(job, [300, 300, 300, 300])))
"""


def test_forked_workers_use_one_torch_thread_and_finish(tmp_path):
    script = tmp_path / "fork_after_torch.py"
    script.write_text(SCRIPT, encoding="utf-8")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=120, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == str([(1, 1.0)] * 4)
