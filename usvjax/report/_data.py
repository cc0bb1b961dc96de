"""A complete study directory read for its report: the typed manifest and the Parquet outputs."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd

from ..metrics import MetricParams
from ..study import (
    Manifest,
    StudyError,
    read_records,
    read_summary,
    read_trajectories,
    reading,
    repair_command,
    writer_alive,
)
from ._labels import col_header, headers_for, labels_for, short, stems_for

_DEFAULTS = MetricParams()


@dataclasses.dataclass
class StudyData:
    """What a report reads of a study directory: its ``manifest`` (``usvjax.study.Manifest``; the
    dict as written is ``manifest.raw``), the trajectory rows ``traj`` (one per trajectory, sorted,
    plus a ``failed`` column: not converged), the ``summary`` rows per (variant, point) and the
    recorded series ``records`` (long form; ``None`` when the study recorded none)."""

    manifest: Manifest
    traj: pd.DataFrame
    summary: pd.DataFrame
    records: pd.DataFrame | None

    @property
    def root(self) -> Path:
        return self.manifest.root

    @property
    def name(self) -> str:
        return self.manifest.study

    @property
    def hash(self) -> str:
        return self.manifest.config_hash

    @property
    def tag(self) -> str:
        """Provenance stamped on every figure."""
        return f"study {self.name}, config {self.hash}"

    @property
    def config(self) -> dict:
        """The resolved config (nested sections)."""
        return self.manifest.config

    @property
    def method(self) -> str:
        return self.manifest.method

    @property
    def band(self) -> float:
        return float(self.manifest.value("metrics.band", _DEFAULTS.band))

    @property
    def psi_band(self) -> float | None:
        """The heading band of ``converged`` (None: a study from before it was part of it)."""
        v = self.manifest.value("metrics.psi_band")
        return None if v is None else float(v)

    @property
    def success_text(self) -> str:
        """What ``converged`` means in this study, in words."""
        psi = f" and |ψe(T)| ≤ {self.psi_band:g} rad" if self.psi_band is not None else ""
        return f"e(T) ≤ {self.band:g} m{psi}"

    @property
    def duration(self) -> float:
        return float(self.manifest.value("simulation.duration", np.nan))

    @property
    def variant_keys(self) -> list[str]:
        return self.manifest.variant_keys

    @property
    def axes(self) -> list[str]:
        """Swept traced inputs (not variant keys)."""
        return self.manifest.axes

    def variant_label(self, i: int) -> str:
        return self.manifest.variant_label(i)

    def label(self, key: str) -> str:
        """Name of swept input ``key`` in tables, captions and findings, unique among the study's
        axes (``_labels.labels_for``: the short name, the full key where two short names clash)."""
        return labels_for(self.axes).get(key) or short(key)

    def header(self, key: str) -> str:
        """Table header of swept input ``key`` (``_labels.headers_for`` over the study's axes)."""
        return headers_for(self.axes).get(key) or col_header(key)

    def stem(self, key: str) -> str:
        """File-name part of swept input ``key``, unique among the study's axes (``_labels.stems_for``)."""
        return stems_for(self.axes).get(key) or stems_for([key])[key]

    @property
    def n_variants(self) -> int:
        return len(self.manifest.variants)

    def nominal(self, key: str):
        """The base config's value of input ``key`` (``None`` if the config does not set it)."""
        return self.manifest.value(key)

    def grid_axes(self) -> list[str]:
        """Axes with a few discrete values (all axes of a grid study)."""
        if self.method != "grid":
            return []
        return [k for k in self.axes if 1 < self.traj[k].nunique() <= 40]


def load(root: str | Path) -> StudyData:
    """Read the complete study in ``root``, every file verified (``usvjax.study`` readers), under
    a shared lock. Refuses (``StudyError``, naming the repairing command) a study that is being
    written, interrupted or damaged."""
    root = Path(root)
    with reading(root):
        man = Manifest.read(root)
        if man.status != "complete":
            if writer_alive(root):
                why = "is being written right now: run the report when the sweep has finished"
            else:
                why = (
                    f"is not complete (status {man.status!r}"
                    + (": its writer stopped" if man.status == "running" else "")
                    + f"); finish it with `{repair_command(root, man.raw)}`"
                )
            raise StudyError(f"{root} {why}")
        traj = read_trajectories(root)
        summary = read_summary(root)
        records = read_records(root) if man.n_record else None
    if records is not None and not len(records):
        records = None
    traj["failed"] = ~traj["converged"].astype(bool)
    return StudyData(man, traj, summary, records)
