"""Result files: rows written as jobs finish, a done-log that says which jobs are finished, and resume.

- Parquet: `output` is a folder of part files (`part-<n>-<id>.parquet`, each written to a hidden temporary name
  and renamed, so a part is whole or absent); `pyarrow.parquet.read_table(output)` reads them as one table.
  Every part's schema metadata, and the folder's `_common_metadata`, hold the run's settings under
  `handbench.batch` (JSON).
- JSON Lines: `output` is one file; its first line is `{"handbench_batch": <header>}`, every other line a row.
  Non-finite numbers are written as null (JSON has none): an unlimited payload reads back as null there.
- The done-log `<output>.done.jsonl`: the header line, then one line per finished job (rows or none: a job
  that found nothing is known by its line alone), appended and fsynced after its rows are on disk.
Resume (`ResultFile.open` on an existing output) checks that the settings are the same, drops rows of jobs
without a done line (a kill between the rows and the line), and answers the finished jobs.
"""

from __future__ import annotations

import json
import math
import os
import uuid
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from app import __version__
from app.batch.rows import COLUMNS, SCHEMA, from_arrow, table
from app.batch.spec import BatchSpec
from app.batch.worker import JobResult
from app.core.errors import InvalidInputError

META_KEY = b"handbench.batch"
HEADER_KEY = "handbench_batch"


def done_log_path(output: Path) -> Path:
    return output.with_name(output.name + ".done.jsonl")


def header(spec: BatchSpec) -> dict[str, Any]:
    """What the run records: the handbench version and the spec's settings."""
    return {"version": __version__, "settings": spec.settings()}


class ResultFile:
    """The output of one batch, opened for appending (see the module docstring)."""

    def __init__(self, spec: BatchSpec):
        self.spec = spec
        self.output = spec.output
        self.log = done_log_path(spec.output)
        self.header = header(spec)
        self.done: dict[str, dict[str, Any]] = {}  # job key -> its done-log record
        self._parts = 0

    def open(self) -> set[str]:
        """Create the output, or check and reconcile an earlier run's; the keys of the jobs finished already."""
        if self.log.exists():
            if not self.output.exists():
                raise InvalidInputError(
                    f"the done-log {str(self.log)!r} is there but not its output: delete the done-log to start again",
                    field="output",
                )
            self._resume()
        elif self.output.exists():
            raise InvalidInputError(
                f"output {str(self.output)!r} exists without its done-log {self.log.name}: not a batch to resume; "
                "choose another output or delete it",
                field="output",
            )
        else:
            self._create()
        return set(self.done)

    def write(self, results: Iterable[JobResult]) -> None:
        """Rows of finished jobs to the output, then their done lines (in that order, each fsynced)."""
        results = [r for r in results if not r.cancelled]
        if not results:
            return
        rows = [row for r in results for row in r.rows]
        part = self._write_rows(rows) if rows else None
        records = [{**r.record, "part": part if r.rows else None} for r in results]
        _append_lines(self.log, records)
        self.done.update((r["job"], r) for r in records)

    # --- creating and resuming -----------------------------------------------------------------------------

    def _create(self) -> None:
        self.output.parent.mkdir(parents=True, exist_ok=True)
        if self.spec.format == "parquet":
            self.output.mkdir()
            pq.write_metadata(SCHEMA.with_metadata(self._metadata()), self.output / "_common_metadata")
        else:
            _append_lines(self.output, [{HEADER_KEY: self.header}])
        _append_lines(self.log, [{HEADER_KEY: self.header}])

    def _resume(self) -> None:
        lines = _read_lines(self.log)
        first = lines[0] if lines else {}
        if HEADER_KEY not in first:
            raise InvalidInputError(f"{str(self.log)!r} is not a batch done-log (no header line)", field="output")
        _check_same(first[HEADER_KEY]["settings"], self.header["settings"], self.output)
        self.done = {r["job"]: r for r in lines[1:]}
        kept = self._reconcile_parquet() if self.spec.format == "parquet" else self._reconcile_jsonl()
        if kept != set(self.done):
            self.done = {k: r for k, r in self.done.items() if k in kept}
        _rewrite_lines(self.log, [first, *self.done.values()])

    def _reconcile_parquet(self) -> set[str]:
        """Delete temporaries and parts no done line names (a kill after the rows, before the lines); the done
        jobs whose rows are there."""
        for tmp in self.output.glob(".part-*"):
            tmp.unlink()
        named = {r.get("part") for r in self.done.values()}
        parts = sorted(self.output.glob("part-*.parquet"))
        for part in parts:
            if part.name not in named:
                part.unlink()
        present = {p.name for p in parts if p.name in named}
        self._parts = len(parts)
        return {k for k, r in self.done.items() if r.get("part") is None or r["part"] in present}

    def _reconcile_jsonl(self) -> set[str]:
        """Drop rows of jobs without a done line, rows written twice (a stop inside a write) and a torn line."""
        lines = _read_lines(self.output)
        seen: set[tuple[Any, Any]] = set()
        kept = []
        for line in lines[1:]:
            key = (line.get("job"), line.get("rank"))
            if line.get("job") in self.done and key not in seen:
                seen.add(key)
                kept.append(line)
        if len(kept) != len(lines) - 1 or not self.output.read_bytes().endswith(b"\n"):
            _rewrite_lines(self.output, [lines[0], *kept])
        return set(self.done)

    # --- writing -------------------------------------------------------------------------------------------

    def _metadata(self) -> dict[bytes, bytes]:
        return {META_KEY: json.dumps(self.header, sort_keys=True).encode()}

    def _write_rows(self, rows: list[dict[str, Any]]) -> str:
        if self.spec.format == "jsonl":
            _append_lines(self.output, [_finite(r) for r in rows])
            return self.output.name
        name = f"part-{self._parts:06d}-{uuid.uuid4().hex[:8]}.parquet"
        tmp = self.output / f".{name}.tmp"
        pq.write_table(table(rows, self._metadata()), tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, self.output / name)
        _fsync_dir(self.output)
        self._parts += 1
        return name


def read_results(output: str | Path) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """(rows sorted by hand, object, seed and rank; the run's header: version and settings) of a batch output of
    either format, rows as `rows.grasp_row` writes them (Parquet: the parts its done-log names)."""
    output = Path(output)
    if output.is_dir():
        meta = pq.read_schema(output / "_common_metadata").metadata
        head = json.loads(meta[META_KEY])
        named = {r.get("part") for r in read_done(output).values()}
        parts = sorted(p for p in output.glob("part-*.parquet") if p.name in named)
        rows = [from_arrow(r) for p in parts for r in pq.read_table(p).to_pylist()] if parts else []
    else:
        lines = _read_lines(output)
        head, rows = lines[0][HEADER_KEY], lines[1:]
    rows.sort(key=lambda r: (r["hand"], r["object"], r["seed"], r["rank"]))
    return [{k: r[k] for k in COLUMNS} for r in rows], head


def read_done(output: str | Path) -> dict[str, dict[str, Any]]:
    """The done-log's records by job key."""
    return {r["job"]: r for r in _read_lines(done_log_path(Path(output)))[1:]}


def _check_same(old: dict[str, Any], new: dict[str, Any], output: Path) -> None:
    for key in sorted(set(old) | set(new)):
        if old.get(key) != new.get(key):
            raise InvalidInputError(
                f"output {str(output)!r} holds a batch with other {key!r} settings; resume with the same spec, "
                "or choose another output",
                field=key if key != "search" else "search",
            )


def _finite(row: dict[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}


def _read_lines(path: Path) -> list[dict[str, Any]]:
    """Every whole JSON line (a torn last line, from a kill mid-write, is left out)."""
    text = path.read_text(encoding="utf-8")
    lines = text.split("\n")
    whole = lines[:-1] if not text.endswith("\n") else lines
    return [json.loads(line) for line in whole if line]


def _append_lines(path: Path, items: list[dict[str, Any]]) -> None:
    data = "".join(json.dumps(i, separators=(",", ":"), allow_nan=False) + "\n" for i in items)
    with open(path, "a", encoding="utf-8") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def _rewrite_lines(path: Path, items: list[dict[str, Any]]) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.unlink(missing_ok=True)
    _append_lines(tmp, items)
    os.replace(tmp, path)


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
