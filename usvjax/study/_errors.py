"""The errors of study directories and output paths (one line each for the user, exit code 2)."""

from __future__ import annotations

import contextlib

from ..errors import UsageError


class StudyError(UsageError):
    """A problem with a study directory or an output path (not with a config)."""


class StudyLocked(StudyError):
    """Another process is writing (or reading) the study directory."""


class DamagedFile(StudyError):
    """A file of a study directory is missing, truncated, unreadable or fails its checksum."""


class OutputError(StudyError):
    """An output file could not be written (a full disk, a folder removed underneath, an I/O error):
    one line naming the file and the operating system's reason. ``path`` and ``reason`` are kept
    for callers that add what was kept and how to go on."""

    def __init__(self, path, reason: str):
        self.path, self.reason = path, reason
        super().__init__(f"cannot write {path}: {reason}")

    @classmethod
    def of(cls, path, exc: OSError) -> OutputError:
        """From an ``OSError`` raised while writing ``path`` (its own file name where it has one)."""
        if isinstance(exc, OutputError):
            return exc
        return cls(exc.filename or path, exc.strerror or str(exc) or type(exc).__name__)


@contextlib.contextmanager
def writing(path):
    """Turn an ``OSError`` raised inside the block into an ``OutputError`` naming ``path``."""
    try:
        yield
    except OutputError:
        raise
    except OSError as exc:
        raise OutputError.of(path, exc) from exc
