"""The report's output folder: the files of the previous report there are removed before a report
is written, and only those (``usvjax.study.clear_report``: the folder's record of what the report
wrote, ``.usvjax-files.json``, or the previous ``report.md``'s list of files); ``record`` keeps the
list for the next report. A file the report did not write (``--out`` at a user's folder) stays."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from ..study import clear_report, record_written


def prepare(out: Path) -> None:
    """Create ``out`` and remove the files the previous report wrote in it."""
    out.mkdir(parents=True, exist_ok=True)
    clear_report(out, remove_folder=False)


def record(out: Path, paths: Iterable[Path], config_hash: str | None = None) -> None:
    """Record the files this report wrote in ``out``."""
    record_written(out, paths, verb="report", config_hash=config_hash)
