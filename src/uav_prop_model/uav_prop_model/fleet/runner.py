"""Many flight logs on a Dask cluster: the same code on all local cores or on a cluster.

Why Dask rather than Ray: a flight is one independent, CPU-bound Python task of seconds that
reads and writes files, which is exactly ``Client.submit`` + ``as_completed``; Dask is a
pure-Python wheel (2.5 MB with ``distributed``, against Ray's 81 MB with a C++ core and its
own object store, raylet and dashboard processes), starts a local cluster in about a second,
runs where Python 3.12 runs, and a cluster is ``dask scheduler`` plus ``dask worker ADDR`` on
each machine (or dask-jobqueue / dask-kubernetes), reached by ``--address tcp://HOST:8786``.

:func:`run_fleet`: the logs not done yet (same log, same options: :func:`.flight.done_row`)
are submitted one task each; finished rows stream back as they complete (progress with ETA);
a task that raises or a worker that dies becomes a failed row and the rest go on; then the
fleet tables and the fleet page are written from every flight's ``flight.json``.

Workers: one process per worker, one thread each (the estimator is pure Python: threads would
share one GIL); ``workers`` defaults to the machine's cores. ``workers=0`` runs in this process
without Dask (for debugging and profiling).
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from .flight import DONE_FILE, FleetOptions, done_row, failed_row, flight_dir, run_flight
from .logs import LogEntry, discover


@dataclass
class FleetResult:
    out: Path
    rows: list[dict]
    ran: int                      # flights run now (the rest were done before)
    failed: int
    wall_s: float
    workers: int
    engine: str                   # "dask LocalCluster" / "dask tcp://..." / "in-process"
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def flights_per_s(self) -> float:
        return self.ran / self.wall_s if self.wall_s > 0 else float("nan")


def _client(workers: int, address: str):
    from dask.distributed import Client, LocalCluster
    if address:
        return Client(address), f"dask {address}"
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=40)
    return Client(cluster), f"dask LocalCluster ({workers} workers x 1 thread)"


def _progress(total: int, quiet: bool):
    from ..progress import Progress
    return Progress(total=float(total), label="fleet", unit="flights", quiet=quiet)


def run_fleet(sources: list[str], out: str | Path, options: FleetOptions | None = None, *,
              workers: int | None = None, address: str = "", resume: bool = True,
              quiet: bool = False, log=print) -> FleetResult:
    """Run every log of ``sources`` (module docstring); tables and page written into OUT."""
    from .tables import write_fleet
    options = options or FleetOptions()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    entries = discover(sources)
    if not entries:
        raise ValueError(f"fleet: no flight logs in {sources}")
    done = {e.name: done_row(out, e, options) for e in entries} if resume else {}
    todo = [e for e in entries if done.get(e.name) is None]
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    log(f"fleet: {len(entries)} logs, {len(entries) - len(todo)} done before, "
        f"{len(todo)} to run")
    t0 = time.perf_counter()
    rows = {k: v for k, v in done.items() if v is not None}
    engine = "in-process"
    with _progress(len(todo), quiet) as bar:
        if todo and workers == 0:
            for k, e in enumerate(todo):
                rows[e.name] = run_flight(e, str(out), options)
                bar.update(k + 1, note=e.name)
        elif todo:
            rows_now, engine = _run_dask(todo, out, options, workers, address, bar)
            rows.update(rows_now)
    wall = time.perf_counter() - t0
    ordered = [rows[e.name] for e in entries if e.name in rows]
    failed = sum(r.get("status") != "ok" for r in ordered)
    files = write_fleet(ordered, out)
    return FleetResult(out, ordered, len(todo), failed, wall, workers, engine, files)


def _run_dask(todo: list[LogEntry], out: Path, options: FleetOptions, workers: int,
              address: str, bar) -> tuple[dict, str]:
    from dask.distributed import as_completed
    client, engine = _client(max(1, workers), address)
    rows: dict[str, dict] = {}
    try:
        # the longest logs first (by size): the workers then finish together, not one
        # waiting on a long last flight (longest-processing-time-first scheduling)
        order = sorted(todo, key=lambda e: -_size(e.path))
        futures = {client.submit(run_flight, e, str(out), options, key=f"flight-{e.name}",
                                 pure=False): e for e in order}
        for k, fut in enumerate(as_completed(futures), start=1):
            e = futures[fut]
            try:
                rows[e.name] = fut.result()
            except Exception as exc:   # the task raised outside run_flight, or a worker died
                rows[e.name] = _lost(e, out, options, f"{type(exc).__name__}: {exc}")
            bar.update(k, note=e.name)
    finally:
        cluster = getattr(client, "cluster", None)
        client.close()
        if cluster is not None:
            cluster.close()
    return rows, engine


def _size(path: str) -> int:
    p = Path(path)
    files = p.rglob("*") if p.is_dir() else [p]
    return sum(f.stat().st_size for f in files if f.is_file())


def _lost(entry: LogEntry, out: Path, options: FleetOptions, why: str) -> dict:
    """The row of a task that returned none (a worker died, the task was lost): recorded."""
    row = failed_row(entry, options, why.splitlines()[0][:500] if why else "lost")
    d = flight_dir(out, entry)
    d.mkdir(parents=True, exist_ok=True)
    (d / DONE_FILE).write_text(json.dumps(row) + "\n")
    return row
