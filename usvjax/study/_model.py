"""An expanded study: variants x points x seeds, laid out on one global trajectory index.

Trajectory ``i`` belongs to variant ``i // (P * S)``, point ``(i // S) % P`` and replicate
``i % S``; its random key is ``trajectory_key(simulation.seed, i % (P * S))``: the variants of a
study are paired, each sees the same draws. A ``Study`` knows the
compiled ``structure`` of each variant and the traced ``params`` of any set of trajectories, so
whoever runs it (a local chunk, a Dask worker, a one-trajectory re-run) builds them the same way.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import config as cfg
from ..batch import trajectory_keys
from ..simulate import Params, RecordSpec, Structure, shared_leaves


@dataclasses.dataclass(frozen=True)
class Axis:
    """One swept traced key. ``kind`` is ``values`` (explicit list or range: ``values`` holds
    them) or ``dist`` (``dist`` and its numbers in ``args``)."""

    key: str
    kind: str
    values: tuple = ()
    dist: str = ""
    args: tuple = ()

    def canonical(self) -> dict:
        if self.kind == "values":
            return {"values": list(self.values)}
        return {"dist": self.dist, **dict(self.args)}

    def describe(self) -> str:
        if self.kind == "values":
            v = self.values
            shown = ", ".join(f"{x:g}" for x in v) if len(v) <= 6 else f"{v[0]:g}, {v[1]:g}, ..., {v[-1]:g}"
            return f"{len(v)} values [{shown}]"
        return f"{self.dist}(" + ", ".join(f"{k}={x:g}" for k, x in self.args) + ")"

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Map uniform numbers on [0, 1) to this axis (a discrete choice for value lists)."""
        if self.kind == "values":
            n = len(self.values)
            idx = np.minimum((u * n).astype(np.int64), n - 1)
            return np.asarray(self.values, dtype=np.float64)[idx]
        a = dict(self.args)
        if self.dist == "uniform":
            return a["low"] + u * (a["high"] - a["low"])
        if self.dist == "loguniform":
            lo, hi = math.log(a["low"]), math.log(a["high"])
            return np.exp(lo + u * (hi - lo))
        from scipy.stats import norm  # normal, optionally truncated to [low, high]

        m, s = a["mean"], a["std"]
        plo = norm.cdf((a["low"] - m) / s) if "low" in a else 0.0
        phi = norm.cdf((a["high"] - m) / s) if "high" in a else 1.0
        q = np.clip(plo + u * (phi - plo), 1e-12, 1 - 1e-12)
        x = m + s * norm.ppf(q)
        if "low" in a:
            x = np.maximum(x, a["low"])
        if "high" in a:
            x = np.minimum(x, a["high"])
        return x


@dataclasses.dataclass(frozen=True)
class Variant:
    index: int
    assignment: tuple  # ((key, value), ...) of the swept structural keys
    values: dict  # the full resolved values of this variant

    def label(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.assignment) or "(base)"


@dataclasses.dataclass(frozen=True)
class Chunk:
    part: int
    variant: int
    start: int  # global trajectory indices [start, stop)
    stop: int

    @property
    def size(self) -> int:
        return self.stop - self.start


def record_samples(n_steps: int, every: int) -> int:
    """Samples per recorded trajectory: every ``every`` steps plus the final time."""
    return n_steps // max(1, min(every, n_steps)) + 1


def chunk_plan(n_variants: int, per_variant: int, chunk: int) -> list[Chunk]:
    """The parts of a study: ``chunk`` consecutive global indices of one variant each (the last
    one of a variant shorter), numbered in order. Readers rebuild it from the manifest's counts."""
    out: list[Chunk] = []
    for v in range(n_variants):
        lo, hi = v * per_variant, (v + 1) * per_variant
        for s in range(lo, hi, chunk):
            out.append(Chunk(len(out), v, s, min(s + chunk, hi)))
    return out


@dataclasses.dataclass
class Study:
    """An expanded study: everything needed to run it, nothing run yet."""

    resolved: cfg.Resolved
    name: str
    method: str
    seeds: int
    samples: int | None
    axes: list[Axis]
    variant_keys: list[str]
    variants: list[Variant]
    points: dict[str, np.ndarray]  # axis key -> (P,) values
    chunk_size: int  # as requested
    chunk: int  # effective (>= 2, <= largest variant)
    config: dict  # canonical resolved config (recorded and hashed)
    config_hash: str
    n_record: int  # the first n_record global indices are recorded
    command: list[str] | None = None  # the `usvjax sweep` argv that reproduces it (without --out)
    _structures: dict = dataclasses.field(default_factory=dict, repr=False, compare=False)
    _shared: dict = dataclasses.field(default_factory=dict, repr=False, compare=False)

    def __getstate__(self):  # travels to Dask workers without its compiled-structure cache
        state = dict(self.__dict__)
        state["_structures"] = {}
        return state

    @property
    def n_points(self) -> int:
        return len(next(iter(self.points.values()))) if self.points else 1

    @property
    def n_variants(self) -> int:
        return len(self.variants)

    @property
    def per_variant(self) -> int:
        return self.n_points * self.seeds

    @property
    def n_trajectories(self) -> int:
        return self.n_variants * self.per_variant

    @property
    def n_steps(self) -> int:
        return int(round(self.resolved.values["simulation.duration"] / self.resolved.values["simulation.dt"]))

    @property
    def seed(self) -> int:
        return self.resolved.values["simulation.seed"]

    @property
    def record(self) -> RecordSpec | None:
        return cfg.build_record(self.resolved.values) if self.n_record else None

    def chunks(self) -> list[Chunk]:
        return chunk_plan(self.n_variants, self.per_variant, self.chunk)

    def locate(self, index: np.ndarray):
        """(variant, point, seed) of global trajectory indices."""
        index = np.asarray(index, dtype=np.int64)
        return index // self.per_variant, (index // self.seeds) % self.n_points, index % self.seeds

    def inputs(self, index: np.ndarray) -> dict[str, np.ndarray]:
        """The identifying and swept-input columns of trajectories ``index`` (output order)."""
        index = np.asarray(index, dtype=np.int64)
        variant, point, seed = self.locate(index)
        cols = {"trajectory": index, "point": point, "variant": variant, "seed": seed}
        for j, key in enumerate(self.variant_keys):
            labels = np.array([v.assignment[j][1] for v in self.variants], dtype=object)
            cols[key] = labels[variant]
        for key, vals in self.points.items():
            cols[key] = vals[point]
        return cols

    def input_columns(self) -> list[str]:
        return self.variant_keys + list(self.points)

    def structure(self, variant: int) -> Structure:
        """The compiled structure of ``variant`` (built once per study)."""
        if variant not in self._structures:
            self._structures[variant] = cfg.build_structure(self.variants[variant].values)
        return self._structures[variant]

    def values(self, index) -> dict:
        """Resolved values of trajectories ``index`` (all of one variant): every swept key as a
        ``(B,)`` array of the trajectories' points, the rest the variant's scalars."""
        index = np.asarray(index, dtype=np.int64).reshape(-1)
        variant, point, _ = self.locate(index)
        if index.size and not np.all(variant == variant[0]):
            raise ValueError("trajectories of one batch must belong to one variant")
        values = dict(self.variants[int(variant[0]) if index.size else 0].values)
        for key, x in self.points.items():
            values[key] = x[point]
        return values

    def key_index(self, index) -> np.ndarray:
        """The index each trajectory's random key is folded from: its place within its variant,
        ``point * S + replicate``, so every variant (e.g. every controller of a comparison) runs
        on the same disturbance draws, plant factors and initial offsets (paired)."""
        return np.asarray(index, dtype=np.int64) % self.per_variant

    def params(self, index) -> Params:
        """Traced params of trajectories ``index`` (B,) of one variant, keys included."""
        index = np.asarray(index, dtype=np.int64).reshape(-1)
        return cfg.build_params(self.values(index), trajectory_keys(self.seed, self.key_index(index)))

    def shared(self, variant: int) -> tuple[bool, ...] | None:
        """One flag per leaf of the variant's params (``jax.tree.leaves`` order): True where the
        leaf is the same in every trajectory of the variant (no swept key, draw or seed reaches
        it), tested on its first and last trajectories, which differ in every swept key that takes
        two values (a grid's corners; a random design's draws) and in the seed. ``usvjax.batch.run``
        checks the claim on every chunk before it uses it (``unbatched_leaves``)."""
        if variant not in self._shared:
            lo = variant * self.per_variant
            probe = np.unique([lo, lo + self.per_variant - 1])
            self._shared[variant] = shared_leaves(self.params(probe)) if probe.size > 1 else None
        return self._shared[variant]

    def padded(self, chunk: Chunk) -> np.ndarray:
        """The chunk's indices padded to the study's chunk size with copies of its last one
        (every chunk of a variant then has the same shape and compiles once)."""
        idx = np.arange(chunk.start, chunk.stop, dtype=np.int64)
        return np.concatenate([idx, np.full(self.chunk - idx.size, idx[-1], dtype=np.int64)])
