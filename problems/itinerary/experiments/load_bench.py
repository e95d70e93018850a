"""``maneuver bench serve``: the service under concurrent clients.

A real server (``maneuver serve`` in a subprocess, uvicorn on a free loopback port)
loads a generated road-like graph: :func:`~maneuver.problems.itinerary.generators.
terrain_graph` (uniform points, Delaunay triangulation, Euclidean weights: planar
with degree about 6, like a street grid), 1000 nodes by default.  ``--clients``
concurrent clients (asyncio, one keep-alive connection each, a lean HTTP/1.1
client: :class:`LeanConnection`) send missions with
``--mandatory`` nodes drawn from ``--seed``, each waiting a random time (exponential,
mean ``--think`` seconds) between its answer and its next request, until
``--requests`` are answered or ``--duration`` has passed.  ``--think 0`` is a closed
loop at saturation, where Little's law sets the latency to clients / throughput
whatever the server does.

Reported: latency percentiles (p50/p95/p99) beside the target (p50 < 20 ms, p99 <
100 ms at 20 clients, no errors), throughput, errors, and whether every answer's cost
equals the one ``load_stack(...).solve`` gives in this process (the ``maneuver
solve`` path, not timed).  Writes ``serve.csv`` (one row per request) and
``serve.png`` (latency CDF and histogram).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import csv
import json
import math
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from maneuver.errors import ConfigError

TARGET_P50_MS = 20.0
TARGET_P99_MS = 100.0
CSV_FIELDS = ("request", "client", "http_status", "latency_ms", "status", "cost",
              "reference_cost", "equal", "same_path", "solve_ms", "queue_ms", "error")
STARTUP_SECONDS = 120.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``maneuver bench serve``."""
    parser.add_argument("--clients", type=int, default=20, help="concurrent clients")
    parser.add_argument("--requests", type=int, default=2000,
                        help="requests answered in all (the measured ones)")
    parser.add_argument("--duration", type=float, default=120.0,
                        help="stop sending after this many seconds")
    parser.add_argument("--warmup", type=int, default=40,
                        help="requests sent first and not measured")
    parser.add_argument("--mandatory", type=int, default=12, help="mandatory nodes per mission")
    parser.add_argument("--nodes", type=int, default=1000, help="nodes of the terrain graph")
    parser.add_argument("--graph", type=Path, default=None, metavar="FILE",
                        help="a map file to serve instead of the generated terrain graph "
                             "(e.g. ../shared/maps/ChicagoSketch_net.tntp)")
    parser.add_argument("--weight", default=None, metavar="ATTR",
                        help="with --graph: the edge attribute that is the cost")
    parser.add_argument("--missions", type=int, default=200,
                        help="distinct missions, sent in turn")
    parser.add_argument("--think", type=float, default=0.25,
                        help="mean seconds a client waits between an answer and its next "
                             "request (exponential; 0: closed loop at saturation)")
    parser.add_argument("--workers", type=int, default=None,
                        help="the server's solve workers (default: its default)")
    parser.add_argument("--pool", choices=("process", "thread"), default="process",
                        help="the server's pool kind")
    parser.add_argument("--stack", default="itinerary/default", help="the stack solving")
    parser.add_argument("--seed", type=int, default=0, help="seeds the graph and missions")
    parser.add_argument("--out", type=Path, default=Path("bench-out/serve"),
                        help="folder for serve.csv and serve.png")


def _check(args: argparse.Namespace) -> None:
    for name, minimum in (("clients", 1), ("requests", 1), ("mandatory", 0), ("nodes", 2),
                          ("missions", 1), ("warmup", 0)):
        value = getattr(args, name)
        if value < minimum:
            raise ConfigError(f"must be at least {minimum}", source="maneuver bench serve",
                              field=f"--{name}", value=value)
    if args.graph is not None and not Path(args.graph).is_file():
        raise ConfigError("no such graph file", source="maneuver bench serve",
                          field="--graph", value=str(args.graph))
    if args.graph is None and args.mandatory + 2 > args.nodes:
        raise ConfigError("needs at least mandatory + 2 nodes", source="maneuver bench serve",
                          field="--mandatory", value=args.mandatory)
    if not (math.isfinite(args.think) and args.think >= 0):
        raise ConfigError("must be >= 0 seconds", source="maneuver bench serve",
                          field="--think", value=args.think)
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise ConfigError("must be > 0 seconds", source="maneuver bench serve",
                          field="--duration", value=args.duration)
    if args.seed < 0:
        raise ConfigError("must be an integer >= 0", source="maneuver bench serve",
                          field="--seed", value=args.seed)
    if args.workers is not None and not 1 <= args.workers <= 64:
        raise ConfigError("must be an integer >= 1 and <= 64 (the server's limit)",
                          source="maneuver bench serve", field="--workers",
                          value=args.workers)


def _check_stack(name: str, host: Any) -> None:
    """Refuse a stack the server would refuse, before the graph is built and the server
    started (its refusal would otherwise come back as the server's log)."""
    from maneuver.errors import UnknownComponentError
    from maneuver.plugin_host import PluginHost, build_plugin_host
    from maneuver.registry import suggest
    from maneuver.stack import named_stacks, resolve_stack

    host = host if isinstance(host, PluginHost) else build_plugin_host()
    try:
        config = resolve_stack(name, host)
    except UnknownComponentError:
        known = sorted(stack for stack, (problem, _) in named_stacks(host).items()
                       if problem == "itinerary")
        close = suggest(name, known)
        hint = f"did you mean {close!r}? " if close else ""
        raise ConfigError(f"unknown stack; {hint}itinerary stacks: {', '.join(known)}",
                          source="maneuver bench serve", field="--stack",
                          value=name) from None
    if config.problem != "itinerary":
        raise ConfigError(f"not an itinerary stack (its problem is {config.problem!r}); "
                          "the service solves itineraries (see 'maneuver stacks')",
                          source="maneuver bench serve", field="--stack", value=name)


def _prepare_out(folder: Path) -> None:
    """The output folder and its three files, proven writable before any work."""
    from maneuver.outputs import prepare_output_file, prepare_output_folder

    prepare_output_folder(folder, field="--out")
    for name in ("serve.csv", "serve.json", "serve.png"):
        prepare_output_file(folder / name, field="--out")


def make_missions(node_ids: Any, count: int, mandatory: int, seed: int,
                  graph: str = "terrain") -> list[dict[str, Any]]:
    """``count`` request bodies on ``graph``: distinct start, dest and mandatory nodes
    drawn from ``node_ids`` (or ``range(node_ids)`` for an int)."""
    import numpy as np

    ids = list(range(node_ids)) if isinstance(node_ids, int) else list(node_ids)
    rng = np.random.default_rng(seed + 1)
    bodies = []
    for _ in range(count):
        nodes = [ids[i] for i in rng.choice(len(ids), size=mandatory + 2, replace=False)]
        bodies.append({"graph": graph, "start": nodes[0], "dest": nodes[1],
                       "mandatory": nodes[2:]})
    return bodies


def free_port() -> int:
    """A free TCP port on the loopback (the server binds it right after)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def tree_cpu_seconds(pid: int) -> float | None:
    """User + system CPU seconds of process ``pid`` and its children (Linux ``/proc``;
    ``None`` elsewhere): what a request costs, whatever else runs on the machine."""
    ticks = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    total = 0.0
    pending = [pid]
    try:
        while pending:
            current = pending.pop()
            stat = Path(f"/proc/{current}/stat").read_text().rsplit(")", 1)[1].split()
            total += (int(stat[11]) + int(stat[12])) / ticks
            for task in Path(f"/proc/{current}/task").iterdir():
                children = (task / "children").read_text().split()
                pending.extend(int(child) for child in children)
    except (OSError, ValueError, IndexError):
        return None
    return total


def _last_line(log: Path) -> str:
    """The server's last log line (its one-line error), shortened: what a refusal at
    start says, on the benchmark's one line."""
    lines = [line.strip() for line in log.read_text(errors="replace").splitlines()
             if line.strip()]
    last = lines[-1].removeprefix("maneuver: error: ") if lines else "(no output)"
    return last if len(last) <= 400 else last[:397] + "..."


def start_server(graph_file: Path, port: int, args: argparse.Namespace,
                 log: Path) -> subprocess.Popen[bytes]:
    """``maneuver serve`` in a subprocess; returns once ``/healthz`` answers."""
    import httpx

    command = [sys.executable, "-m", "maneuver.problems.itinerary.service.cli",
               "--graph", str(graph_file), "--host", "127.0.0.1", "--port", str(port),
               "--pool", args.pool, "--stack", args.stack,
               "--max-mandatory", str(max(args.mandatory, 1)),
               "--max-queue", str(max(4 * args.clients, 32))]
    if args.workers is not None:
        command += ["--workers", str(args.workers)]
    if getattr(args, "weight", None):
        command += ["--weight", args.weight]
    handle = log.open("wb")
    server = subprocess.Popen(command, stdout=handle, stderr=subprocess.STDOUT)
    handle.close()
    deadline = time.monotonic() + STARTUP_SECONDS
    while time.monotonic() < deadline:
        if server.poll() is not None:
            raise ConfigError(f"the server stopped at start (exit {server.returncode}): "
                              f"{_last_line(log)}", source="maneuver bench serve",
                              field="server")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1.0).status_code == 200:
                return server
        except httpx.HTTPError:
            pass
        time.sleep(0.1)
    server.kill()
    raise ConfigError(f"the server did not answer within {STARTUP_SECONDS:g} s",
                      source="maneuver bench serve", field="server", value=port)


class LeanConnection:
    """A minimal HTTP/1.1 keep-alive client on asyncio streams.

    The clients share the 2 cores with the server they measure, so they must cost
    little: httpx spends about 1 ms of CPU per request here, this about 0.1 ms.  It
    reads answers with a Content-Length only (what uvicorn sends for JSON)."""

    def __init__(self, host: str, port: int) -> None:
        self.host = host
        self.port = port
        self._reader: asyncio.StreamReader | None = None
        self._writer: asyncio.StreamWriter | None = None

    async def post(self, path: str, payload: bytes) -> tuple[int, bytes]:
        """``POST path`` with a JSON body; ``(status, body)``."""
        if self._writer is None:
            self._reader, self._writer = await asyncio.open_connection(self.host, self.port)
        assert self._reader is not None
        self._writer.write(
            f"POST {path} HTTP/1.1\r\nHost: {self.host}\r\nContent-Type: application/json"
            f"\r\nContent-Length: {len(payload)}\r\n\r\n".encode() + payload)
        head = await self._reader.readuntil(b"\r\n\r\n")
        lines = head.decode("latin-1").split("\r\n")
        status = int(lines[0].split(" ", 2)[1])
        headers = {}
        for line in lines[1:]:
            if ":" in line:
                name, value = line.split(":", 1)
                headers[name.strip().lower()] = value.strip()
        if "content-length" not in headers:
            raise ValueError(f"an answer without Content-Length: {lines[0]!r}")
        body = await self._reader.readexactly(int(headers["content-length"]))
        if headers.get("connection", "").lower() == "close":
            await self.close()
        return status, body

    async def close(self) -> None:
        """Close the connection (the next request opens another)."""
        if self._writer is not None:
            self._writer.close()
            with contextlib.suppress(OSError):
                await self._writer.wait_closed()
        self._reader = self._writer = None


async def _client(number: int, port: int, payloads: list[bytes], counter: list[int],
                  total: int, stop_at: float, think: float, rows: list[dict[str, Any]],
                  measured: bool) -> None:
    """One client: its own connection, one request at a time."""
    import numpy as np

    rng = np.random.default_rng(10_000 + number)
    connection = LeanConnection("127.0.0.1", port)
    try:
        while counter[0] < total and time.monotonic() < stop_at:
            index = counter[0]
            counter[0] += 1
            started = time.perf_counter()
            row: dict[str, Any] = {"request": index, "client": number,
                                   "mission": index % len(payloads)}
            try:
                status, body = await connection.post("/v1/itinerary",
                                                     payloads[index % len(payloads)])
                latency = time.perf_counter() - started
                answer = json.loads(body)
                row.update(http_status=status, latency_ms=1000 * latency)
                if status == 200:
                    row.update(status=answer["status"], cost=answer["objective"],
                               path=answer["solution"]["path"],
                               solve_ms=1000 * answer["service"]["solve_seconds"],
                               queue_ms=1000 * answer["service"]["queue_seconds"])
                else:
                    row["error"] = answer.get("error")
            except (OSError, asyncio.IncompleteReadError, asyncio.LimitOverrunError,
                    ValueError, KeyError, TypeError) as exc:
                row.update(http_status=0, latency_ms=1000 * (time.perf_counter() - started),
                           error=f"{type(exc).__name__}: {exc}")
                await connection.close()
            if measured:
                rows.append(row)
            if think > 0:
                await asyncio.sleep(float(rng.exponential(think)))
    finally:
        await connection.close()


async def _load(port: int, bodies: list[dict[str, Any]], args: argparse.Namespace,
                total: int, measured: bool, rows: list[dict[str, Any]]) -> float:
    payloads = [json.dumps(body).encode() for body in bodies]
    counter = [0]
    started = time.perf_counter()
    stop_at = time.monotonic() + args.duration
    await asyncio.gather(*(
        _client(i, port, payloads, counter, total, stop_at, args.think if measured else 0.0,
                rows, measured) for i in range(args.clients)))
    return time.perf_counter() - started


def reference_answers(graph: Any, bodies: list[dict[str, Any]],
                      stack_name: str) -> list[tuple[float, list[Any]]]:
    """Each mission solved by ``load_stack(stack).solve`` here (what ``maneuver solve``
    runs), not timed."""
    from maneuver.budget import Budget
    from maneuver.problems.itinerary.model import Mission
    from maneuver.stack import load_stack

    stack = load_stack(stack_name)
    answers = []
    for body in bodies:
        mission = Mission.create(graph, body["start"], body["dest"], body["mandatory"])
        result = stack.solve(mission, Budget(time_limit=10.0))
        answers.append((float(result.objective), list(result.solution["path"])))
    return answers


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    with path.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.DictWriter(stream, fieldnames=CSV_FIELDS, extrasaction="ignore")
        writer.writeheader()
        for row in sorted(rows, key=lambda r: r["request"]):
            writer.writerow({key: row.get(key, "") for key in CSV_FIELDS})


def _plot(path: Path, latencies: Any, title: str) -> bool:
    """The latency CDF and histogram (``False`` without matplotlib)."""
    import numpy as np

    from maneuver.plotting import pyplot_or_none, save_figure

    plt = pyplot_or_none()
    if plt is None or latencies.size == 0:
        return False
    figure, (cdf, histogram) = plt.subplots(1, 2, figsize=(10, 4))
    ordered = np.sort(latencies)
    cdf.plot(ordered, np.arange(1, ordered.size + 1) / ordered.size)
    for value, name in ((TARGET_P50_MS, "p50 target"), (TARGET_P99_MS, "p99 target")):
        cdf.axvline(value, linestyle="--", color="grey")
        cdf.text(value, 0.02, f" {name}", rotation=90, color="grey")
    cdf.set_xscale("log")
    cdf.set_xlabel("latency (ms)")
    cdf.set_ylabel("share of requests")
    cdf.set_title("latency CDF")
    histogram.hist(latencies, bins=50)
    histogram.set_xlabel("latency (ms)")
    histogram.set_ylabel("requests")
    histogram.set_title("latency histogram")
    figure.suptitle(title)
    save_figure(plt, figure, path, dpi=110)
    return True


def run(args: argparse.Namespace, host: Any = None) -> int:
    """Run the load test; exit 0 when there was no error and every cost matched."""
    _check(args)
    _check_stack(args.stack, host)
    _prepare_out(args.out)
    from maneuver.problems.itinerary import generators
    from maneuver.problems.itinerary.formats.io import write_graph

    if args.graph is not None:
        from maneuver.problems.itinerary.service.graphs import read_served_graph

        served = read_served_graph(Path(args.graph), args.weight)
        graph, name = served.graph, served.name
        if args.mandatory + 2 > graph.n:
            raise ConfigError("needs at least mandatory + 2 nodes",
                              source="maneuver bench serve", field="--mandatory",
                              value=args.mandatory)
        args.nodes = graph.n
    else:
        graph, name = generators.terrain_graph(args.nodes, seed=args.seed), "terrain"
    bodies = make_missions(graph.node_ids, args.missions, args.mandatory, args.seed, name)
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="maneuver-bench-serve-") as folder:
        graph_file = Path(args.graph) if args.graph is not None else \
            Path(folder) / "terrain.json"
        if args.graph is None:
            write_graph(graph, graph_file)
        port = free_port()
        server = start_server(graph_file, port, args, Path(folder) / "server.log")
        try:
            asyncio.run(_load(port, bodies, args, args.warmup, False, []))
            server_cpu = tree_cpu_seconds(server.pid)
            client_cpu = time.process_time()
            seconds = asyncio.run(_load(port, bodies, args, args.requests, True, rows))
            client_cpu = time.process_time() - client_cpu
            after = tree_cpu_seconds(server.pid)
            server_cpu = None if server_cpu is None or after is None else after - server_cpu
        finally:
            server.terminate()
            try:
                server.wait(timeout=10)
            except subprocess.TimeoutExpired:
                server.kill()
    references = reference_answers(graph, bodies, args.stack)
    for row in rows:
        if row.get("http_status") == 200:
            cost, path = references[row.pop("mission")]
            row["reference_cost"] = cost
            row["equal"] = math.isclose(row["cost"], cost, rel_tol=1e-9, abs_tol=1e-9)
            row["same_path"] = row.pop("path") == path
    return report(args, rows, seconds, server_cpu, client_cpu)


def report(args: argparse.Namespace, rows: list[dict[str, Any]], seconds: float,
           server_cpu: float | None = None, client_cpu: float | None = None) -> int:
    """Write the CSV and PNG, print the figures beside the target."""
    import numpy as np

    csv_path = args.out / "serve.csv"
    _write_csv(csv_path, rows)
    ok = [r for r in rows if r.get("http_status") == 200]
    errors = len(rows) - len(ok)
    latencies = np.array([r["latency_ms"] for r in ok], dtype=float)
    equal = sum(1 for r in ok if r.get("equal"))
    same_path = sum(1 for r in ok if r.get("same_path"))
    workers = args.workers if args.workers is not None else "default"
    what = Path(args.graph).name if getattr(args, "graph", None) else "terrain graph"
    title = (f"{args.nodes}-node {what}, |M| = {args.mandatory}, {args.clients} "
             f"clients, think {args.think:g} s, {workers} {args.pool} workers")
    plotted = _plot(args.out / "serve.png", latencies, title)
    p50, p95, p99 = (np.percentile(latencies, [50, 95, 99]) if latencies.size
                     else (math.nan,) * 3)
    solve = np.array([r["solve_ms"] for r in ok], dtype=float)
    queue = np.array([r["queue_ms"] for r in ok], dtype=float)
    print(f"maneuver bench serve: {title} ({os.cpu_count()} cores)")
    print(f"  requests: {len(rows)} in {seconds:.1f} s, throughput {len(rows) / seconds:.1f} "
          f"req/s, errors {errors}")
    print(f"  latency ms: p50 {p50:.1f} (target < {TARGET_P50_MS:g}: "
          f"{'met' if p50 < TARGET_P50_MS else 'NOT met'}), p95 {p95:.1f}, "
          f"p99 {p99:.1f} (target < {TARGET_P99_MS:g}: "
          f"{'met' if p99 < TARGET_P99_MS else 'NOT met'}), max "
          f"{latencies.max() if latencies.size else math.nan:.1f}")
    if solve.size:
        print(f"  in the server: solve p50 {np.median(solve):.1f} ms, queue p50 "
              f"{np.median(queue):.2f} ms, queue p99 {np.percentile(queue, 99):.1f} ms")
    if server_cpu is not None and rows:
        per_request = 1000 * server_cpu / len(rows)
        cores = 1 if args.pool == "thread" else (os.cpu_count() or 1)
        where = "one core: the GIL" if args.pool == "thread" else f"{cores} idle cores"
        print(f"  CPU per request: server and its workers {per_request:.1f} ms, clients "
              f"{1000 * (client_cpu or 0) / len(rows):.1f} ms (capacity about "
              f"{1000 * cores / per_request:.0f} req/s on {where}); load average "
              f"{os.getloadavg()[0]:.2f}")
    print(f"  answers equal to load_stack({args.stack!r}).solve: cost {equal}/{len(ok)}, "
          f"same path {same_path}/{len(ok)}")
    print(f"  wrote {csv_path}" + (f" and {args.out / 'serve.png'}" if plotted else ""))
    summary = {"requests": len(rows), "errors": errors, "p50_ms": p50, "p95_ms": p95,
               "p99_ms": p99, "throughput": len(rows) / seconds, "equal": equal,
               "same_path": same_path, "seconds": seconds,
               "server_cpu_ms_per_request": (None if server_cpu is None or not rows
                                             else 1000 * server_cpu / len(rows)),
               "load_average": os.getloadavg()[0]}
    (args.out / "serve.json").write_text(json.dumps(summary, indent=2) + "\n",
                                         encoding="utf-8")
    return 0 if errors == 0 and equal == len(ok) else 1


def main(argv: list[str] | None = None) -> int:
    """``python -m maneuver.problems.itinerary.experiments.load_bench`` (before the
    benchmark is registered)."""
    parser = argparse.ArgumentParser(prog="maneuver bench serve")
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
