"""Output paths checked before anything is computed: one line instead of a traceback at the end."""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

from ..config import name_from_path
from ._errors import StudyError

DEFAULT_OUT = Path("out")
"""Where output goes without --out: studies in ``out/<study>``, ``simulate`` in ``out/simulate/<name>``,
``check-lyapunov`` in ``out/check-lyapunov/<name>`` (never in a study's folder)."""


def config_folder_name(path: str | Path) -> str:
    """The folder name of a config file's output: its stem where that is a plain folder name
    (``paper.toml`` -> ``paper``); else that stem made plain (``name_from_path``) and 8 hex digits
    of the SHA-256 of the stem, so that distinct names get distinct folders (``my run.toml`` ->
    ``my_run-<hash>``, never the ``my_run`` of ``my_run.toml``)."""
    stem, slug = Path(path).stem, name_from_path(path)
    if slug == stem:
        return slug
    return f"{slug}-{hashlib.sha256(stem.encode('utf-8', 'surrogateescape')).hexdigest()[:8]}"


def simulate_out(name: str) -> Path:
    """The default output directory of ``usvjax simulate`` (``out/simulate/<name>``)."""
    return DEFAULT_OUT / "simulate" / name


def lyapunov_out(name: str) -> Path:
    """The default output directory of ``usvjax check-lyapunov`` (``out/check-lyapunov/<name>``)."""
    return DEFAULT_OUT / "check-lyapunov" / name


def _probe(folder: Path) -> str | None:
    """Why nothing can be created in the existing directory ``folder`` (None: it can). Creates
    and removes an empty temporary directory: permissions alone do not tell (root, read-only
    mounts, /proc)."""
    if not os.access(folder, os.W_OK | os.X_OK):
        return "permission denied"
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".usvjax-probe-", dir=folder))
    except OSError as exc:
        return (exc.strerror or str(exc)).lower()
    return None


def check_output_dir(path: str | Path, option: str = "--out") -> Path:
    """Refuse (``StudyError``, one line) an output directory that cannot be written: a file, a
    directory without write permission, or a path whose nearest existing parent is a file or
    cannot be written. Nothing is created. Returns the path."""
    path = Path(path)
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            raise StudyError(f"{option} {path}: is a file, not a directory")
        why = _probe(path)
        if why:
            raise StudyError(f"{option} {path}: cannot write in this directory ({why})")
        return path
    parent = path.absolute().parent
    while not (parent.exists() or parent.is_symlink()):
        parent = parent.parent
    if not parent.is_dir():
        raise StudyError(f"{option} {path}: cannot create it, {parent} is a file, not a directory")
    why = _probe(parent)
    if why:
        raise StudyError(f"{option} {path}: cannot create it in {parent} ({why})")
    return path
