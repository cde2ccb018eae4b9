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

__all__ = [
    "OutputError",
    "OutputExistsError",
    "OutputNotWritableError",
    "PRODUCER",
    "is_dqhybrid_output",
    "check_writable",
    "check_output_dir",
    "atomic_output_dir",
    "write_json",
    "write_text_atomic",
    "to_jsonable",
]


class OutputError(OSError):
    """A result directory that cannot be written where it was asked for; the message is one line."""


class OutputExistsError(OutputError, FileExistsError):
    """The output directory exists and cannot be replaced (no ``force``, or not ours to replace)."""


class OutputNotWritableError(OutputError):
    """The output directory cannot be created where it was asked for (checked before any work)."""


#: ``manifest.json``'s ``"producer"`` value: the mark of a directory dqhybrid wrote.
PRODUCER = "dqhybrid"


def is_dqhybrid_output(path: str | Path) -> bool:
    """Whether ``path`` is a directory dqhybrid wrote: a ``manifest.json`` (``run``, ``reproduce``) whose
    ``producer`` is ``"dqhybrid"`` (or, from versions before that key, that records dqhybrid's version),
    or a ``sweep.json`` with a digest (``sweep``)."""
    path = Path(path)
    try:
        doc = json.loads((path / "manifest.json").read_text(encoding="utf-8"))
        if isinstance(doc, dict) and (
            doc.get("producer") == PRODUCER or (isinstance(doc.get("versions"), dict) and "dqhybrid" in doc["versions"])
        ):
            return True
    except (OSError, ValueError):
        pass
    try:
        doc = json.loads((path / "sweep.json").read_text(encoding="utf-8"))
        return isinstance(doc, dict) and "digest" in doc
    except (OSError, ValueError):
        return False


def _nearest_existing(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def check_writable(out: str | Path) -> Path:
    """Check, before any work, that a directory ``out`` can be created (or replaced) where it is asked for.

    The nearest existing ancestor of ``out``'s parent must be a directory in which a
    temporary directory can be made and removed (this is the real test: ``os.access``
    says yes to root, even under ``/proc``).

    Raises
    ------
    OutputNotWritableError
        Naming the path and what failed.
    """
    out = Path(out)
    parent = out.absolute().parent
    base = _nearest_existing(parent)
    if not base.is_dir():
        raise OutputNotWritableError(f"cannot create output directory {str(out)!r}: {str(base)!r} is not a directory")
    try:
        probe = tempfile.mkdtemp(prefix=".dqhybrid-probe-", dir=base)
        os.rmdir(probe)
    except OSError as exc:
        raise OutputNotWritableError(
            f"cannot create output directory {str(out)!r}: cannot write in {str(base)!r} ({exc.strerror or exc})"
        ) from None
    return out


def check_output_dir(out: str | Path, force: bool = False) -> Path:
    """Check that ``out`` may become a result directory, before any work is done.

    ``out`` must not exist, or (with ``force``) be an empty directory or one that
    dqhybrid wrote (:func:`is_dqhybrid_output`); it must not be the current
    directory or one above it; and it must be creatable (:func:`check_writable`).
    Nothing is touched.

    Raises
    ------
    OutputExistsError
        ``out`` exists and may not be replaced; the message says why and what to do.
    OutputNotWritableError
        ``out`` cannot be created.
    """
    out = Path(out)
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise OutputExistsError(f"output path {str(out)!r} exists and is not a directory")
        if not force:
            raise OutputExistsError(f"output directory {str(out)!r} exists; pass --force to replace it")
        here = Path.cwd().resolve()
        target = out.resolve()
        if target == here or target in here.parents:
            raise OutputExistsError(
                f"output directory {str(out)!r} is the current directory or holds it; "
                f"--force cannot replace it: choose a new directory"
            )
        if any(target.iterdir()) and not is_dqhybrid_output(target):
            raise OutputExistsError(
                f"output directory {str(out)!r} is not empty and dqhybrid did not write it (no dqhybrid "
                f"manifest.json); --force replaces only empty directories and dqhybrid's own results: "
                f"choose another directory or remove it yourself"
            )
    return check_writable(out)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_output_dir(out: str | Path, *, force: bool = False) -> Iterator[Path]:
    """Context manager yielding a temporary directory that becomes ``out`` on success.

    The temporary directory is created next to ``out`` (same file system, so
    the final :func:`os.replace` is atomic), with the permissions the user's
    umask gives a new directory. With ``force=True`` an existing ``out`` (empty, or
    written by dqhybrid: see :func:`check_output_dir`) is first renamed aside and
    removed after the new one is in place.
    """
    out = check_output_dir(out, force)
    parent = out.absolute().parent
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=parent))
    try:
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it 0700; a result folder follows the umask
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


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` whole or not at all: a temporary sibling, then :func:`os.replace`.

    A reader sees the old file or the new one, never half of it; on any error the
    temporary file is removed and ``path`` is left as it was. The new file gets the
    permissions the user's umask gives a new file.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it 0600
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
