"""Running a sweep's runs: one run in a worker, many in parallel, resumable.

Every finished run is one JSON line appended to ``results.jsonl`` and fsynced at once, keyed
by its run key (a hash of the full parameter set). A restart reads that file and runs only
the keys not in it, so a killed sweep loses at most the runs in flight; a torn last line (a
kill mid-write) is ignored and that run is redone.

Local runs use a process pool on all cores by default; ``scheduler="tcp://HOST:PORT"`` sends
the same tasks to a Dask distributed cluster instead (``pip install 'dask[distributed]'``).
Results do not depend on where or in which order a run is computed: each run is a pure
function of its parameter set (its random streams are seeded from it).
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from itertools import islice
from pathlib import Path
from typing import Any, TextIO

from arnnedvsc_ros import limits
from arnnedvsc_ros.progress import ProgressLine
from arnnedvsc_ros.safe_json import json_safe

RESULTS = "results.jsonl"


# --- one run ----------------------------------------------------------------------------------

def run_one(task: dict[str, Any]) -> dict[str, Any]:
    """Simulate one run and return its record (labels, status, metrics). Never raises for a
    failing run: a controller or plant error is recorded as ``status: error``.

    The run is one compiled call (core/simulation/fast.py) where the plant and controller allow it,
    the
    step-by-step ``simulate`` otherwise or when the task says ``"fast": False`` (the same
    numbers either way; the benchmark times both)."""
    from arnnedvsc_ros.core.simulation.divergence import divergence_line
    from arnnedvsc_ros.offline import run_set

    values = task["values"]
    rec: dict[str, Any] = {k: task.get(k) for k in ("key", "scenario", "controller", "set",
                                                    "seed")}
    rec["drawn"] = task.get("drawn", {})
    t0 = time.perf_counter()
    try:
        done = run_set(values, fast=task.get("fast", True))
        m = {k: v for k, v in done.metrics.items() if k != "wall_s"}  # the record's own wall_s
        div = done.divergence
        rec["status"] = "ok" if div is None else "diverged"
        rec["metrics"] = json_safe(m)
        rec["error"] = "" if div is None else divergence_line(div)
    except (ArithmeticError, ValueError, FloatingPointError) as exc:
        rec["status"] = "error"
        rec["error"] = f"{type(exc).__name__}: {exc}"
        rec["metrics"] = {}
    rec["wall_s"] = time.perf_counter() - t0
    return rec


# --- the store --------------------------------------------------------------------------------

def load_results(out: str | Path) -> dict[str, dict[str, Any]]:
    """Every complete record in ``out/results.jsonl`` by key (the last one wins)."""
    path = Path(out) / RESULTS
    done: dict[str, dict[str, Any]] = {}
    if not path.exists():
        return done
    with path.open() as f:
        for line in f:
            if not line.endswith("\n"):
                break  # torn by a kill mid-write: redo that run
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(rec, dict) and "key" in rec:
                done[rec["key"]] = rec
    return done


class ResultStore:
    """Appends one record per line and fsyncs it before the next is accepted."""

    def __init__(self, out: str | Path) -> None:
        self.dir = Path(out)
        self.dir.mkdir(parents=True, exist_ok=True)
        path = self.dir / RESULTS
        # drop a torn last line so the next record starts on a line of its own
        if path.exists() and path.stat().st_size:
            data = path.read_bytes()
            if not data.endswith(b"\n"):
                path.write_bytes(data[:data.rfind(b"\n") + 1])
        self._f: TextIO = path.open("a")

    def add(self, rec: dict[str, Any]) -> None:
        self._f.write(json.dumps(rec, sort_keys=True, allow_nan=False) + "\n")
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        self._f.close()


# --- progress ---------------------------------------------------------------------------------

class Progress:
    """A one-line progress bar on stderr: done/total, runs/s, ETA."""

    def __init__(self, total: int, skipped: int = 0, stream: TextIO | None = None,
                 enabled: bool = True, width: int = 30) -> None:
        self.total, self.done, self.skipped = total, 0, skipped
        self.stream = stream or sys.stderr
        self.enabled, self.width = enabled, width
        self.t0 = time.perf_counter()
        self.errors = 0
        self._line = ProgressLine(self.stream)  # \r on a terminal, else a line every 5 s
        self._draw()

    def update(self, rec: dict[str, Any]) -> None:
        self.done += 1
        self.errors += rec.get("status") != "ok"
        self._draw()

    @property
    def rate(self) -> float:
        dt = time.perf_counter() - self.t0
        return self.done / dt if dt > 0 else 0.0

    def _draw(self) -> None:
        if not self.enabled:
            return
        n = self.total or 1
        fill = int(self.width * self.done / n)
        rate = self.rate
        eta = (self.total - self.done) / rate if rate > 0 else math.nan
        eta_s = f"{eta:4.0f}s" if math.isfinite(eta) else "   ?s"
        self._line.show(f"  [{'#' * fill}{'.' * (self.width - fill)}] {self.done}/"
                        f"{self.total} runs ({self.skipped} done before), {rate:.2f} runs/s,"
                        f" ETA {eta_s}, {self.errors} failed", force=self.done >= self.total)

    def close(self) -> None:
        if self.enabled and self._line.tty:
            self.stream.write("\n")  # keep the last bar on screen
            self.stream.flush()


# --- executors --------------------------------------------------------------------------------

def _local(tasks: list[dict[str, Any]], workers: int) -> Iterator[dict[str, Any]]:
    if workers <= 1:
        for t in tasks:
            yield run_one(t)
        return
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        # keep a bounded number in flight so results stream back in submission order-ish
        pending = set()
        it = iter(tasks)
        for t in islice(it, 2 * workers):
            pending.add(pool.submit(run_one, t))
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                yield fut.result()
                for t in islice(it, 1):
                    pending.add(pool.submit(run_one, t))


def _dask(tasks: list[dict[str, Any]], scheduler: str) -> Iterator[dict[str, Any]]:
    try:
        from distributed import Client, as_completed
    except ImportError:  # pragma: no cover - depends on the optional extra
        raise RuntimeError("--scheduler needs Dask distributed: pip install "
                           "'dask[distributed]'") from None
    with Client(scheduler) as client:
        futures = client.map(run_one, tasks, key=[f"arnnedvsc-run-{t['key']}" for t in tasks],
                             pure=False)
        for fut in as_completed(futures):
            yield fut.result()


def execute(tasks: list[dict[str, Any]], out: str | Path, workers: int | None = None,
            scheduler: str | None = None, progress: bool = True,
            on_record: Callable[[dict[str, Any]], None] | None = None) -> dict[str, Any]:
    """Run every task whose key is not already in ``out``; return counts and throughput."""
    done = load_results(out)
    todo, seen = [], set()
    for t in tasks:
        if t["key"] not in done and t["key"] not in seen:
            todo.append(t)
            seen.add(t["key"])
    workers = (workers or os.cpu_count() or 1) if scheduler else limits.cap_workers(workers)
    store = ResultStore(out)
    bar = Progress(len(todo), skipped=len(tasks) - len(todo), enabled=progress)
    t0 = time.perf_counter()
    try:
        source = _dask(todo, scheduler) if scheduler else _local(todo, min(workers, len(todo)))
        for rec in source:
            store.add(rec)
            bar.update(rec)
            if on_record is not None:
                on_record(rec)
    finally:
        bar.close()
        store.close()
    wall = time.perf_counter() - t0
    return {"total": len(tasks), "ran": bar.done, "skipped": len(tasks) - len(todo),
            "failed": bar.errors, "wall_s": wall,
            "runs_per_s": bar.done / wall if wall > 0 and bar.done else 0.0,
            "workers": workers if not scheduler else None, "scheduler": scheduler}
