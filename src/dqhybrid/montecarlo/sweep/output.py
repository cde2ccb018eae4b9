"""The output directory of a sweep: chunk file names, atomic writes, the out-dir checks and :func:`read_results`.

Part of :mod:`dqhybrid.montecarlo.sweep` (the sweep file, its cells and its statistics are
described there). See ``docs/conventions.md``.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from dqhybrid.montecarlo.sweep.spec import OutDirError

__all__ = ["read_results"]


def _chunk_name(cell: int, start: int, stop: int) -> str:
    return f"cell{cell:05d}_trials{start:08d}-{stop:08d}.parquet"


def _replace_atomic(path: Path, write: Callable[[Path], object]) -> None:
    """``write(tmp)`` to a temporary file next to ``path``, then :func:`os.replace` it onto ``path``.

    A reader (or a killed run) sees the old file or the new one, never a torn one; the
    temporary file is removed if ``write`` fails.
    """
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _write_atomic(table: pa.Table, path: Path) -> None:
    _replace_atomic(path, lambda tmp: pq.write_table(table, tmp))


#: Kernel pseudo-filesystems: never a result directory (as root, some of their folders accept new entries).
_PSEUDO_FS = (Path("/proc"), Path("/sys"))


def _check_out_dir(out_dir: Path, resume: bool) -> dict[str, Any] | None:
    """Check, writing nothing, that ``out_dir`` can take the results; its manifest when it holds a sweep.

    ``out_dir`` must be a new directory (its nearest existing ancestor a writable
    directory), an empty one, or one holding a sweep (``sweep.json``), the latter only
    with ``resume``. Writability is probed by creating and removing a temporary file
    (``os.access`` says yes to root everywhere).

    Raises
    ------
    OutDirError
        ``out_dir`` is a file, sits under a file or under ``/proc`` or ``/sys``, is not
        writable, or is a non-empty directory that holds no sweep.
    FileExistsError
        ``out_dir`` holds a sweep and ``resume`` is False.
    """
    where = f"cannot write the results to {out_dir}"
    real = Path(os.path.realpath(out_dir))
    for pseudo in _PSEUDO_FS:
        if real == pseudo or pseudo in real.parents:
            raise OutDirError(f"{where}: it is under {pseudo}, a kernel pseudo-filesystem")
    manifest = None
    if out_dir.exists():
        if not out_dir.is_dir():
            raise OutDirError(f"{where}: it is a file, not a directory")
        mpath = out_dir / "sweep.json"
        if mpath.is_file():
            if not resume:
                raise FileExistsError(
                    f"{out_dir} already holds sweep results; pass resume=True (--resume) or another directory"
                )
            try:
                manifest = json.loads(mpath.read_text(encoding="utf-8"))
                if not isinstance(manifest, dict):
                    raise ValueError("not a JSON object")
            except (OSError, ValueError) as exc:
                raise OutDirError(f"cannot resume in {out_dir}: {mpath} is not a sweep manifest ({exc})") from None
        else:
            try:
                entries = next(os.scandir(out_dir), None) is not None
            except OSError as exc:
                raise OutDirError(f"{where}: cannot list it ({exc.strerror})") from None
            if entries:
                raise OutDirError(
                    f"{where}: it is a non-empty directory without a sweep.json (not a sweep's results); "
                    f"expected a new or empty directory, or a sweep's result directory"
                )
        probe = out_dir
    else:
        probe = next(a for a in out_dir.absolute().parents if a.exists())
        if not probe.is_dir():
            raise OutDirError(f"{where}: {probe} is a file, not a directory")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".dqhybrid-probe-", dir=probe)
    except OSError as exc:
        raise OutDirError(f"{where}: cannot create files in {probe} ({exc.strerror})") from None
    os.close(fd)
    os.unlink(tmp)
    return manifest


def read_results(out_dir: str | Path, columns: Iterable[str] | None = None) -> pa.Table:
    """All chunk tables of a result directory, sorted by ``(cell, trial)``.

    ``columns``: read only these (``cell`` and ``trial`` are always read).
    """
    files = sorted((Path(out_dir) / "chunks").glob("*.parquet"))
    if not files:
        raise FileNotFoundError(f"no chunk files under {Path(out_dir) / 'chunks'}")
    cols = None if columns is None else list(dict.fromkeys(["cell", "trial", *columns]))
    table = pa.concat_tables([pq.read_table(f, columns=cols) for f in files])
    return table.sort_by([("cell", "ascending"), ("trial", "ascending")])
