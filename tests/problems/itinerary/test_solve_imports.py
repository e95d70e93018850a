"""``maneuver solve GRAPH.json INSTANCE.json`` imports neither networkx nor
scipy.spatial: a solve on a node-link graph uses neither (only GraphML maps, the
networkx conversions, the layout of pictures and snapping points to nodes do), and
importing them costs a large share of a short solve's start-up.

Counted in a fresh interpreter after the whole CLI solve, with the module list
written to a file so that it stays apart from the solve's JSON on stdout.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

UNUSED = ("networkx", "scipy.spatial")

PROBE = """
import json, sys
from pathlib import Path
from maneuver.cli.main import main
modules_file, *arguments = sys.argv[1:]
try:
    code = main(arguments)
except SystemExit as done:
    code = done.code
Path(modules_file).write_text(json.dumps({"code": code, "modules": sorted(sys.modules)}))
"""


def _write_problem(folder: Path) -> tuple[Path, Path]:
    """A five-node node-link graph with positions, and a mission on it."""
    positions = {0: (0, 0), 1: (1, 0), 2: (2, 0), 3: (1, 1), 4: (2, 1)}
    edges = [(0, 1, 1), (1, 2, 1), (1, 3, 2), (3, 4, 1), (2, 4, 3), (0, 3, 4)]
    graph = {"directed": False, "multigraph": False, "graph": {},
             "nodes": [{"id": node, "pos": list(xy)} for node, xy in positions.items()],
             "edges": [{"source": u, "target": v, "weight": w} for u, v, w in edges]}
    graph_path = folder / "graph.json"
    instance_path = folder / "instance.json"
    graph_path.write_text(json.dumps(graph), encoding="utf-8")
    instance_path.write_text(json.dumps({"start": 0, "dest": 4, "mandatory": [2]}),
                             encoding="utf-8")
    return graph_path, instance_path


def test_solving_a_node_link_graph_imports_no_networkx_nor_scipy_spatial(
        tmp_path: Path) -> None:
    graph_path, instance_path = _write_problem(tmp_path)
    modules_file = tmp_path / "modules.json"
    done = subprocess.run(
        [sys.executable, "-c", PROBE, str(modules_file), "solve", str(graph_path),
         str(instance_path), "--time-limit", "20", "--json"],
        capture_output=True, text=True, timeout=180, check=False)
    assert done.returncode == 0, done.stderr
    report = json.loads(modules_file.read_text(encoding="utf-8"))
    assert report["code"] in (0, None), done.stderr
    result = json.loads(done.stdout)
    assert result["status"] == "optimal"
    assert result["solution"]["path"][0] == 0 and result["solution"]["path"][-1] == 4
    imported = sorted(name for name in report["modules"]
                      if any(name == unused or name.startswith(unused + ".")
                             for unused in UNUSED))
    assert imported == [], f"the solve imported {imported[:5]}"
