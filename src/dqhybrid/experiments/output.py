"""Atomic result directories: write into a temporary sibling, move into place at the end.

An interrupted or failed run leaves nothing at ``--out`` (the temporary
directory is removed), and an existing ``--out`` is replaced only with
``force=True``. See ``docs/reproduction.md``.

Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["OutputExistsError", "atomic_output_dir", "write_json", "to_jsonable"]


class OutputExistsError(FileExistsError):
    """The output directory exists and ``force`` was not given."""


def check_output_dir(out: str | Path, force: bool = False) -> Path:
    """Raise :class:`OutputExistsError` if ``out`` exists (and is not to be replaced)."""
    out = Path(out)
    if out.exists() and not force:
        raise OutputExistsError(f"output directory {str(out)!r} exists; pass --force to replace it")
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"output path {str(out)!r} exists and is not a directory")
    return out


@contextlib.contextmanager
def atomic_output_dir(out: str | Path, *, force: bool = False) -> Iterator[Path]:
    """Context manager yielding a temporary directory that becomes ``out`` on success.

    The temporary directory is created next to ``out`` (same file system, so
    the final :func:`os.replace` is atomic). With ``force=True`` an existing
    ``out`` is first renamed aside and removed after the new one is in place.
    """
    out = check_output_dir(out, force)
    parent = out.resolve().parent
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=parent))
        os.replace(out, old / "previous")
    os.replace(tmp, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays and non-finite floats (-> None) for JSON."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if np.isfinite(v) else None
    return obj


def write_json(path: str | Path, obj: Any) -> None:
    """Write ``obj`` as indented JSON (NaN/inf become ``null``)."""
    Path(path).write_text(json.dumps(to_jsonable(obj), indent=2, allow_nan=False) + "\n", encoding="utf-8")
