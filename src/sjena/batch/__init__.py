"""Batch rendering: job files of thousands of views, resumable, on local workers or Ray.

    >>> from sjena.batch import load_job, run_job
    >>> report = run_job(load_job("orbit.toml"))       # LocalOptions() by default
    >>> report.views_per_s

The job format, outputs, manifest and backends: docs/batch.md.
"""

from .job import Job, OutputSettings, load_job
from .local import LocalOptions
from .pool import BatchError
from .ray_backend import RayOptions
from .runner import BatchReport, VerifyReport, run_job, verify_job

__all__ = ["BatchError", "BatchReport", "Job", "LocalOptions", "OutputSettings", "RayOptions",
           "VerifyReport", "load_job", "run_job", "verify_job"]
