"""Batch grasp generation: hands × objects × seeds from a spec file, on local processes or Ray, to Parquet or
JSON Lines, resumable (issue 15)."""

from app.batch.results import read_done, read_results
from app.batch.run import ENGINES, BatchProgress, BatchSummary, run_batch
from app.batch.spec import MAX_JOBS, BatchSpec, HandSource, Job, ObjectSource, load_spec, parse_spec

__all__ = [
    "ENGINES",
    "MAX_JOBS",
    "BatchProgress",
    "BatchSpec",
    "BatchSummary",
    "HandSource",
    "Job",
    "ObjectSource",
    "load_spec",
    "parse_spec",
    "read_done",
    "read_results",
    "run_batch",
]
