"""A sweep: every case of the ``--vary`` grid times every seed, run on a backend, each finished
run written at once as ``OUT/rows/RUN_ID.json`` (so an interrupted sweep loses nothing and a
rerun of the same command skips what is done), then the results table
(``results.parquet``, ``results.csv``), ``sweep.json`` and the summary figures."""

from __future__ import annotations

import csv
import json
import os
import signal
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

from cablesim import interrupt
from cablesim.errors import OutputError, SettingsError, SweepInterrupted
from cablesim.sinks.progress import bar
from cablesim.sweeps.runner import RunRequest
from cablesim.sweeps.specs import Vary, expand

MAX_RUNS = 100_000


@dataclass
class SweepPlan:
    scenario: str
    controller: str | None
    duration: float | None
    base_sets: tuple[str, ...]
    varies: list[Vary]
    seeds: int
    samples: int | None = None
    keep_traces: bool = False
    extra_columns: dict[int, dict] = field(default_factory=dict)  # case -> fixed columns (robustness)
    first_seed: int = 0  # the seeds are first_seed, first_seed + 1, ...

    def requests(self, out: Path, cases: list[dict[str, str]] | None = None) -> list[RunRequest]:
        from cablesim.runs import resolve

        if self.seeds < 1:
            raise SettingsError(f"--seeds must be at least 1, got {self.seeds}")
        cases = expand(self.varies, self.samples) if cases is None else cases
        if len(cases) * self.seeds > MAX_RUNS:
            raise SettingsError(f"the sweep has {len(cases) * self.seeds} runs, more than {MAX_RUNS}")
        out_requests = []
        for index, case in enumerate(cases):
            sets = (*self.base_sets, *(f"{k}={v}" for k, v in case.items()))
            resolve(self.scenario, self.controller, list(sets))  # every case's settings, checked up front
            for seed in range(self.first_seed, self.first_seed + self.seeds):
                request = RunRequest(
                    self.scenario, self.controller, self.duration, sets, seed, index, tuple(case.items())
                )
                if self.keep_traces:
                    request = replace(request, trace_dir=str(out / "traces" / request.run_id))
                out_requests.append(request)
        return out_requests


def _write_json(path: Path, doc) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
    with os.fdopen(fd, "w") as handle:
        json.dump(doc, handle, allow_nan=False)
    os.replace(tmp, path)


class Progress:
    """A progress bar on a terminal's stderr: runs done, failures, ETA."""

    def __init__(self, total: int, skipped: int, stream=None):
        self.total, self.skipped, self.done, self.failed = total, skipped, 0, 0
        self.stream = stream or sys.stderr
        self.start = time.perf_counter()
        self.show = hasattr(self.stream, "isatty") and self.stream.isatty()

    def update(self, row: dict) -> None:
        self.done += 1
        self.failed += row["status"] != "ok"
        if not self.show:
            return
        elapsed = time.perf_counter() - self.start
        left = self.total - self.done
        eta = elapsed / self.done * left
        self.stream.write(
            f"\r{bar(self.done / max(self.total, 1))} {self.done}/{self.total} runs"
            f" ({self.failed} failed, {self.skipped} done before)  ETA {eta:6.1f} s "
        )
        self.stream.flush()

    def close(self) -> None:
        if self.show and self.done:
            self.stream.write("\n")


def run_sweep(
    plan: SweepPlan,
    out: Path,
    backend: str = "local",
    workers: int = 1,
    address: str | None = None,
    cases: list[dict[str, str]] | None = None,
    announce: Callable[[str], None] = lambda m: print(m, file=sys.stderr),
) -> tuple[dict, list[dict]]:
    """Run what is not done yet; return the summary (also written to ``sweep.json``) and the
    table's rows."""
    from cablesim.sweeps import backends

    if workers < 1:
        raise SettingsError(f"--workers must be at least 1, got {workers}")
    if backend not in ("local", "ray"):
        raise SettingsError(f"--backend must be local or ray, got {backend!r}")
    if address and backend != "ray":
        raise SettingsError("--address only applies with --backend ray")
    requests = plan.requests(out, cases)
    rows_dir = out / "rows"
    try:
        rows_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"--out {out} cannot be written: {exc}") from None
    done = {p.stem for p in rows_dir.glob("*.json")}
    todo = [r for r in requests if r.run_id not in done]
    if len(todo) < len(requests):
        announce(
            f"cablesim: {len(requests) - len(todo)} of {len(requests)} runs already done in {out}; "
            f"running {len(todo)}"
        )
    progress = Progress(len(todo), len(requests) - len(todo))
    start = time.perf_counter()
    wall_sum = 0.0
    if todo:
        with interrupt.handle_signals():
            stream = (
                backends.run_ray(todo, workers, address)
                if backend == "ray"
                else backends.run_local(todo, workers)
            )
            try:
                for row in stream:
                    _write_json(rows_dir / f"{row['run_id']}.json", row)
                    wall_sum += row["run_wall_s"]
                    progress.update(row)
            finally:
                progress.close()
            signum = interrupt.requested()
            if signum is not None:
                finished = len(requests) - len(todo) + progress.done
                raise SweepInterrupted(
                    f"interrupted by {signal.Signals(signum).name} after {finished} of {len(requests)} "
                    f"runs (rows kept in {rows_dir}); the same command resumes",
                    signum,
                )
    wall = time.perf_counter() - start
    rows = [json.loads((rows_dir / f"{r.run_id}.json").read_text()) for r in requests]
    for row in rows:
        row.update(plan.extra_columns.get(row["case"], {}))
    table = write_table(out, rows)
    summary = {
        "scenario": plan.scenario,
        "controller": plan.controller,
        "runs": len(requests),
        "ran_now": len(todo),
        "failed": sum(r["status"] != "ok" for r in rows),
        "backend": backend,
        "workers": workers,
        "wall_s": wall,
        "run_wall_sum_s": wall_sum,
        "parallel_efficiency": wall_sum / (workers * wall) if todo and wall > 0 else None,
        "varied": [v.key for v in plan.varies],
        "seeds": plan.seeds,
        "requests": [r.to_json() for r in requests],
        "tables": [str(p) for p in table],
    }
    _write_json(out / "sweep.json", summary)
    return summary, rows


def numeric(text):
    """A varied value as a number when it is one (for the table's column types)."""
    if isinstance(text, str):
        try:
            return float(text)
        except ValueError:
            return text
    return text


def write_table(out: Path, rows: list[dict]) -> list[Path]:
    """results.csv and results.parquet: one row per run, the union of the rows' columns."""
    columns: list[str] = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    rows = [{k: numeric(row.get(k)) if k in row else None for k in columns} for row in rows]
    csv_path = out / "results.csv"
    with open(csv_path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
    paths = [csv_path]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        print("cablesim: warning: pyarrow is not installed: no results.parquet", file=sys.stderr)
        return paths
    for key in columns:  # one type per column: numbers stay numbers, anything mixed becomes text
        kinds = {type(r[key]) for r in rows if r[key] is not None}
        if len(kinds - {int, float}) > 0 and len(kinds) > 1:
            for r in rows:
                r[key] = None if r[key] is None else str(r[key])
        elif kinds == {int, float}:
            for r in rows:
                r[key] = None if r[key] is None else float(r[key])
    pq.write_table(pa.Table.from_pylist(rows), out / "results.parquet")
    return [*paths, out / "results.parquet"]
