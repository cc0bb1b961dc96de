"""Parquet I/O: atomic writes (temporary name, fsync, rename) with provenance and checksums in
the schema, and reads that verify them.

Every table written here carries, in its schema metadata (key ``usvjax``), the provenance given
by the caller plus ``rows`` and ``checksums``: per column, the SHA-256 of its logical content
(type, nulls and values, serialised canonically; see ``column_checksum``), computed from the
table before it is written. ``read_table_checked`` re-computes them from what it read, so a
truncated, damaged or edited file is a ``DamagedFile`` naming the file, never silent. A write
that fails (``OSError``: a full disk, a folder removed) is an ``OutputError`` naming the file.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ._errors import DamagedFile, OutputError, writing

META_KEY = b"usvjax"
CHECKSUMS = "checksums"
ROWS = "rows"


def column_checksum(col: pa.ChunkedArray | pa.Array) -> str:
    """SHA-256 (32 hex digits) of a column's logical content: its Arrow type, its null positions
    and its values (fixed-width values as little-endian bytes, so every NaN payload counts; other
    types as canonical JSON). Equal for a table and for the same table read back from Parquet."""
    if isinstance(col, pa.ChunkedArray):
        col = col.combine_chunks() if col.num_chunks != 1 else col.chunk(0)
    h = hashlib.sha256(str(col.type).removeprefix("large_").encode() + b"\0")  # string == large_string
    if col.null_count:
        h.update(np.asarray(col.is_null()).tobytes())
    t = col.type
    if pa.types.is_boolean(t):
        h.update(np.asarray(col.fill_null(False)).astype(np.uint8).tobytes())
    elif pa.types.is_integer(t) or pa.types.is_floating(t):
        vals = col.fill_null(0).to_numpy(zero_copy_only=False)
        h.update(np.ascontiguousarray(vals, dtype=vals.dtype.newbyteorder("<")).tobytes())
    else:
        h.update(json.dumps(col.to_pylist(), default=str).encode())
    return h.hexdigest()[:32]


def checksums(table: pa.Table) -> dict[str, str]:
    return {name: column_checksum(table.column(i)) for i, name in enumerate(table.column_names)}


def _fsync_dir(folder: Path) -> None:
    """Make a rename in ``folder`` durable (where the platform allows it)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _reason(exc: OSError) -> str:
    """The operating system's words for a failed write (pyarrow's errors carry them in the text)."""
    if exc.strerror:
        return exc.strerror
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    code = getattr(exc, "errno", None)
    if isinstance(code, int) and code > 0 and os.strerror(code) not in text:
        text = f"{os.strerror(code)} ({text})"
    return text[:200]


def write_table_atomic(table: pa.Table, path: str | Path, meta: dict | None = None, create: bool = True) -> None:
    """Write ``table`` to ``path`` so that ``path`` either does not exist or is complete, with
    ``meta`` plus the table's row count and column checksums in its schema metadata.

    ``create``: make the parent folders (False: a missing folder, e.g. a study folder removed
    during a run, is an error). Any ``OSError`` (a full disk, a missing folder) is an
    ``OutputError`` naming ``path``; no temporary file is left behind."""
    path = Path(path)
    if create:
        with writing(path.parent):
            path.parent.mkdir(parents=True, exist_ok=True)
    md = dict(table.schema.metadata or {})
    md[META_KEY] = json.dumps(
        {**(meta or {}), ROWS: table.num_rows, CHECKSUMS: checksums(table)}, sort_keys=True, default=str
    ).encode()
    table = table.replace_schema_metadata(md)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        pq.write_table(table, tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    except BaseException as exc:  # an interrupted or failed write leaves no temporary file behind
        _discard(tmp)
        if isinstance(exc, OSError):
            raise OutputError(path, _reason(exc)) from exc
        raise


def _discard(tmp: Path) -> None:
    try:
        tmp.unlink(missing_ok=True)
    except OSError:  # its folder is gone (removed underneath): nothing is left to remove
        pass


def write_frame_atomic(df: pd.DataFrame, path: str | Path, meta: dict | None = None, create: bool = True) -> None:
    write_table_atomic(pa.Table.from_pandas(df, preserve_index=False), path, meta, create)


def read_meta(path: str | Path) -> dict:
    """The usvjax provenance stored in a Parquet file's schema metadata (``DamagedFile`` if the
    file cannot be read)."""
    try:
        md = pq.read_schema(path).metadata or {}
        return json.loads(md[META_KEY]) if META_KEY in md else {}
    except FileNotFoundError:
        raise DamagedFile(f"{path} is missing") from None
    except Exception as exc:  # noqa: BLE001 - truncated or not Parquet
        raise DamagedFile(f"{path} is damaged ({_why(exc)})") from None


def _why(exc: Exception) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return text[:160]


def read_table_checked(path: str | Path, columns: list[str] | None = None) -> tuple[pa.Table, dict]:
    """Read ``columns`` (default all) of a Parquet file written by ``write_table_atomic`` and
    verify its row count and the checksum of every column read; returns ``(table, meta)``.
    ``DamagedFile`` names the file and what is wrong. A file without checksums (written by an
    older usvjax) is read unverified."""
    path = Path(path)
    try:
        pf = pq.ParquetFile(path)
        md = pf.schema_arrow.metadata or {}
        meta = json.loads(md[META_KEY]) if META_KEY in md else {}
        if columns is not None:
            missing = [c for c in columns if c not in pf.schema_arrow.names]
            if missing:
                raise DamagedFile(f"{path} is damaged (no column {missing[0]!r})")
        table = pf.read(columns=columns)
    except FileNotFoundError:
        raise DamagedFile(f"{path} is missing") from None
    except DamagedFile:
        raise
    except Exception as exc:  # noqa: BLE001 - truncated, not Parquet, unreadable
        raise DamagedFile(f"{path} is damaged ({_why(exc)})") from None
    sums = meta.get(CHECKSUMS)
    if sums is not None:
        if meta.get(ROWS) != table.num_rows:
            raise DamagedFile(f"{path} is damaged ({table.num_rows} rows, its metadata says {meta.get(ROWS)})")
        if columns is None and set(sums) != set(table.column_names):
            raise DamagedFile(f"{path} is damaged (its columns are not the ones it was written with)")
        for i, name in enumerate(table.column_names):
            if sums.get(name) != column_checksum(table.column(i)):
                raise DamagedFile(f"{path} is damaged (checksum of column {name!r} differs)")
    return table.replace_schema_metadata(None), meta


def read_frame_checked(path: str | Path, columns: list[str] | None = None) -> pd.DataFrame:
    """``read_table_checked`` as a DataFrame."""
    return read_table_checked(path, columns)[0].to_pandas()


def write_json_atomic(obj, path: str | Path) -> None:
    """Write ``obj`` as JSON to ``path`` atomically (temporary name, fsync, rename); an ``OSError``
    is an ``OutputError`` naming ``path``."""
    path = Path(path)
    with writing(path.parent):
        path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "w") as fh:
            json.dump(obj, fh, indent=2, sort_keys=True, default=str)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    except BaseException as exc:
        _discard(tmp)
        if isinstance(exc, OSError):
            raise OutputError(path, _reason(exc)) from exc
        raise


def remove_temporaries(folder: str | Path) -> list[Path]:
    """Delete temporary files left in ``folder`` by a killed writer; returns what was removed."""
    folder = Path(folder)
    gone = []
    if folder.is_dir():
        for p in folder.glob(".*.tmp-*"):
            p.unlink(missing_ok=True)
            gone.append(p)
    return gone
