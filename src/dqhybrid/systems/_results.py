r"""Results files of a :class:`~dqhybrid.systems.Solution`: npz or Parquet, with a schema and units.

:meth:`Solution.save <dqhybrid.systems.Solution.save>` and :meth:`Solution.load
<dqhybrid.systems.Solution.load>` call :func:`save_solution` and :func:`solution_fields`.
Both formats hold the same thing (``docs/conventions.md``, "Results files"):

* the arrays ``t``, ``j``, ``x``, ``error``, ``memory``, ``u``, ``y`` and ``trial_ids``;
  ``summary.<field>`` for each :class:`~dqhybrid.systems.Summary` entry (sampled runs);
  ``arc.t``, ``arc.j``, ``arc.x`` for the hybrid arc of a continuous-time run;
  any *extras* (additional arrays handed to ``save``, e.g. those of ``dqhybrid run``);
* one JSON document (:data:`SCHEMA` in ``"schema"``) with the scalar fields (termination,
  period, backend, seed, noise source, note, the arc's termination, message and priority),
  a description of the components, and for every array its ``shape``, ``dtype``, ``unit``
  (one string, or ``units``: one per component), component ``names`` and whether the names
  are ``generic`` (the component declared none).

In an ``.npz`` the JSON is the 0-d string array ``__dqhybrid__`` and every array is a key
of its own. A ``.parquet`` file is a tidy table, one row per instant (and trajectory of a
batch): ``t``, ``j``, ``trajectory`` and ``trial`` for a batch, then one column per component,
``<array>.<component name>`` (``x.eta``, ``u.w_x``, ``memory.m0``; ``u`` and ``y``, one row
shorter than ``t`` in a sampled run, are NaN on the final instant); an extra with one row per
instant or interval of an unbatched run is a column ``<key>`` (1-D) or ``<key>.<component>``;
the JSON is the schema metadata entry ``dqhybrid`` and also holds every array that is not a
column (summaries, arcs, other extras) in ``inline``, exactly: its raw little-endian bytes, base64.
"""

from __future__ import annotations

import base64
import json
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from dqhybrid.hybrid import HybridArc, Priority, TerminationCause


class Solution(Protocol):
    """What this module reads of a :class:`dqhybrid.systems.Solution` (a protocol, so that the module
    that imports this one is not imported back, not even for the type checker)."""

    @property
    def t(self) -> NDArray[np.float64]: ...
    @property
    def j(self) -> NDArray[np.int64]: ...
    @property
    def x(self) -> NDArray[np.float64]: ...
    @property
    def error(self) -> NDArray[np.float64]: ...
    @property
    def memory(self) -> NDArray[np.float64]: ...
    @property
    def u(self) -> NDArray[np.float64]: ...
    @property
    def y(self) -> NDArray[np.float64]: ...
    @property
    def termination(self) -> Any: ...
    @property
    def period(self) -> float | None: ...
    @property
    def backend(self) -> str: ...
    @property
    def seed(self) -> Any: ...
    @property
    def trial_ids(self) -> Any: ...
    @property
    def noise_source(self) -> str: ...
    @property
    def summary(self) -> Any: ...
    @property
    def note(self) -> str: ...
    @property
    def arc(self) -> Any: ...
    @property
    def plant(self) -> Any: ...
    @property
    def controller(self) -> Any: ...
    @property
    def measurement(self) -> Any: ...
    @property
    def reference(self) -> Any: ...

    @property
    def batch_shape(self) -> tuple[int, ...]: ...

    @property
    def sampled(self) -> bool: ...


#: The schema of a results file written by this version (stored in the file; ``load`` accepts only it).
SCHEMA = "dqhybrid-solution/1"
#: The key of the JSON document inside an ``.npz``, and of the Parquet schema metadata.
META_KEY = "__dqhybrid__"
PARQUET_META_KEY = b"dqhybrid"
FORMATS = ("npz", "parquet")
#: Names an extra array may not take (the Solution's own keys and the tidy table's index columns).
RESERVED = ("t", "j", "x", "error", "memory", "u", "y", "trial_ids", "trajectory", "trial", META_KEY)
#: The Solution's per-instant arrays, in file order.
FIELDS = ("t", "j", "x", "error", "memory", "u", "y")
SUMMARY_FIELDS = (
    "n_switches",
    "first_switch_time",
    "last_switch_time",
    "final_x",
    "final_memory",
    "convergence_time",
    "effort",
    "rotation_travelled",
    "trial_ids",
    "v_increases",
)

_POSE = ("eta", "mu_x", "mu_y", "mu_z", "eta'", "mu'_x", "mu'_y", "mu'_z")
_TWIST = ("w_x", "w_y", "w_z", "v_x", "v_y", "v_z")
_WRENCH = ("f_x", "f_y", "f_z", "tau_x", "tau_y", "tau_z")

#: Units of the component names the shipped plants declare (a unit dual quaternion's primary
#: part is dimensionless, its dual part ``1/2 r p`` in metres).
_UNIT_OF_NAME = {
    **dict.fromkeys(_POSE[:4], "1"),
    **dict.fromkeys(_POSE[4:], "m"),
    **dict.fromkeys(_TWIST[:3], "rad/s"),
    **dict.fromkeys(_TWIST[3:], "m/s"),
    **dict.fromkeys(_WRENCH[:3], "N"),
    **dict.fromkeys(_WRENCH[3:], "N·m"),
}


def unit_of(name: str) -> str | None:
    """The unit of a component called ``name`` (None: unknown)."""
    if name in _UNIT_OF_NAME:
        return _UNIT_OF_NAME[name]
    base = name.rstrip("0123456789")
    if base != name:  # joint i: theta{i}, q{i} (rad), qd{i}, theta_dot{i} (rad/s), tau{i} (N·m)
        return {"theta": "rad", "q": "rad", "qd": "rad/s", "theta_dot": "rad/s", "tau": "N·m"}.get(base)
    if name.endswith("_dot") and name[:-4] in _UNIT_OF_NAME:  # a pose rate vec8(x')
        return {"1": "1/s", "m": "m/s"}[_UNIT_OF_NAME[name[:-4]]]
    return None


def output_layout(kind: str | None, n: int) -> tuple[list[str], bool]:
    """Component names of a controller output of ``kind`` with ``n`` components, and whether generic."""
    if kind == "body_twist" and n == 6:
        return list(_TWIST), False
    if kind == "wrench" and n == 6:
        return list(_WRENCH), False
    if kind == "pose_rate" and n == 8:
        return [f"{c}_dot" for c in _POSE], False
    if kind == "joint_velocities":
        return [f"theta_dot{i + 1}" for i in range(n)], False
    if kind == "joint_torques":
        return [f"tau{i + 1}" for i in range(n)], False
    return [f"u{i}" for i in range(n)], True


def _names(declared: Any, n: int, generic: str) -> tuple[list[str], bool]:
    names = [str(s) for s in declared] if declared is not None else []
    if len(names) == n and len(set(names)) == n:
        return names, False
    return [f"{generic}{i}" for i in range(n)], True


def _entry(names: list[str], generic: bool, doc: str) -> dict[str, Any]:
    return {"names": names, "units": [unit_of(n) for n in names], "generic": generic, "doc": doc}


def layout(sol: Solution) -> dict[str, dict[str, Any]]:
    """Names, units and meaning of every array of ``sol`` (what the file's metadata records)."""
    plant, controller = sol.plant, sol.controller
    nx, ne, nm, nu, ny = (getattr(sol, k).shape[-1] for k in ("x", "error", "memory", "u", "y"))
    x_names, x_gen = _names(getattr(plant, "state_names", None), nx, "x")
    e_names, e_gen = _names(getattr(plant, "output_names", None), ne, "e")
    m_names, m_gen = _names(getattr(controller, "memory_names", None), nm, "m")
    kind = getattr(controller, "output_kind", None) if controller is not None else None
    u_names, u_gen = output_layout(kind, nu)
    y_names, y_gen = (e_names, e_gen) if ny == ne else _names(None, ny, "y")
    rows = "one row per instant of t"
    per_interval = (
        "one row per sample interval [t_k, t_{k+1}): one row fewer than t" if sol.sampled else rows + " (continuous)"
    )
    out: dict[str, dict[str, Any]] = {
        "t": {"unit": "s", "doc": "instants: the samples k T (sampled) or the arc's points (continuous)"},
        "j": {"unit": "1", "doc": "hybrid jump count (sampled: the sample count k; continuous: the arc's j)"},
        "x": _entry(x_names, x_gen, "the plant's state, " + rows),
        "error": _entry(e_names, e_gen, "the plant's true output (first 8: the pose error x_d* x), " + rows),
        "memory": _entry(m_names, m_gen, "the controller's memory (sampled: memory[k+1] after sample k), " + rows),
        "u": _entry(u_names, u_gen, f"the controller's output ({kind or 'unknown kind'}) held, " + per_interval),
        "y": _entry(y_names, y_gen, "the measurement the controller used, " + per_interval),
        "trial_ids": {"unit": "1", "doc": "the trial id (noise stream) of each trajectory, batch shape"},
    }
    x_entry = out["x"]
    summary_doc = {
        "n_switches": ("1", "memory changes over the horizon"),
        "first_switch_time": ("s", "NaN where no switch happened"),
        "last_switch_time": ("s", "NaN where no switch happened"),
        "final_memory": ("1", "the final first memory component"),
        "convergence_time": ("s", "NaN if not converged by the horizon"),
        "effort": ("u·s", "int |u| dt, in the output's units times s"),
        "rotation_travelled": ("rad", "int |w_r| dt for a body-twist output, else NaN"),
        "trial_ids": ("1", "the trial ids"),
        "v_increases": ("1", "samples with a Lyapunov increase (-1: the controller has none)"),
    }
    for name, (unit, doc) in summary_doc.items():
        out[f"summary.{name}"] = {"unit": unit, "doc": doc}
    out["summary.final_x"] = {**x_entry, "doc": "the final state, batch shape"}
    return out


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.integer, np.floating, np.bool_)):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def _describe(component: Any) -> dict[str, Any] | None:
    """A component as ``{"class", "kind", "repr"}`` (a record; components are not rebuilt on load)."""
    if component is None:
        return None
    cls = type(component)
    return {
        "class": f"{cls.__module__}.{cls.__qualname__}",
        "kind": getattr(cls, "kind", None),
        "repr": repr(component),
    }


def _collect(sol: Solution, extras: Mapping[str, Any]) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
    """Every array to store (by key) and the JSON document without its ``arrays`` entry filled in."""
    arrays: dict[str, NDArray[Any]] = {k: np.asarray(getattr(sol, k)) for k in FIELDS}
    if sol.trial_ids is not None:
        arrays["trial_ids"] = np.asarray(sol.trial_ids)
    present: list[str] = []
    if sol.summary is not None:
        for name in SUMMARY_FIELDS:
            v = getattr(sol.summary, name)
            if v is not None:
                arrays[f"summary.{name}"] = np.asarray(v)
                present.append(name)
    arc = None
    if sol.arc is not None:
        arrays.update({"arc.t": sol.arc.t, "arc.j": sol.arc.j, "arc.x": sol.arc.x})
        arc = {"termination": sol.arc.termination.name, "message": sol.arc.message, "priority": sol.arc.priority.name}
    extra_keys = []
    for key, value in extras.items():
        if key in arrays or key in RESERVED or key.startswith(("summary.", "arc.")) or not key.isidentifier():
            raise ValueError(
                f"Expected an extra's key to be an identifier other than the Solution's own arrays, got {key!r}"
            )
        arrays[key] = np.asarray(value)
        extra_keys.append(key)
    seed = sol.seed
    doc = {
        "schema": SCHEMA,
        "termination": sol.termination.name,
        "period": sol.period,
        "backend": sol.backend,
        "seed": None if seed is None else _jsonable(seed),
        "seed_type": type(seed).__name__ if isinstance(seed, (list, tuple)) else None,
        "noise_source": sol.noise_source,
        "note": sol.note,
        "summary": present if sol.summary is not None else None,
        "arc": arc,
        "extras": extra_keys,
        "components": {k: _describe(getattr(sol, k)) for k in ("plant", "controller", "measurement", "reference")},
    }
    return arrays, doc


def _array_meta(key: str, a: NDArray[Any], lay: Mapping[str, Any], extra_meta: Mapping[str, Any]) -> dict[str, Any]:
    meta: dict[str, Any] = {"shape": list(a.shape), "dtype": a.dtype.str}
    if key in lay:
        meta.update(lay[key])
    elif key in extra_meta:
        meta.update(extra_meta[key])
    elif key.startswith("arc."):
        meta["doc"] = {"t": "the arc's instants (s)", "j": "its jump counts", "x": "its states"}[key[4:]]
        meta["unit"] = {"t": "s", "j": "1", "x": None}[key[4:]]
    else:
        meta.update({"unit": None, "doc": "an extra array (no declaration given)"})
    return meta


def _atomic_write(path: Path, write: Any) -> None:
    """``write(tmp_path)`` into a temporary sibling of ``path``, then rename it into place."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _format_of(path: Path, format: str | None) -> str:
    if format is not None:
        if format not in FORMATS:
            raise ValueError(f"Expected format in {FORMATS}, got {format!r}")
        return format
    suffix = path.suffix.lower()
    if suffix in (".npz", ""):  # npz is the default
        return "npz"
    if suffix in (".parquet", ".pq"):
        return "parquet"
    raise ValueError(f"Expected a path ending in .npz or .parquet, or none (npz), or format=; got {str(path)!r}")


def _document(
    sol: Solution, extras: Mapping[str, Any], extras_meta: Mapping[str, Mapping[str, Any]]
) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
    """Every array to store and the JSON document describing them."""
    arrays, doc = _collect(sol, extras)
    lay = layout(sol)
    doc["arrays"] = {k: _array_meta(k, a, lay, extras_meta) for k, a in arrays.items()}
    return arrays, doc


def tidy_columns(sol: Solution) -> dict[str, NDArray[Any]]:
    """The columns of the tidy table of ``sol`` (what :meth:`Solution.to_pandas` and the Parquet file hold)."""
    arrays, doc = _document(sol, {}, {})
    return _tidy(sol, arrays, doc)


def save_solution(
    sol: Solution,
    path: str | os.PathLike[str],
    *,
    format: str | None = None,
    extras: Mapping[str, Any] | None = None,
    extras_meta: Mapping[str, Mapping[str, Any]] | None = None,
) -> Path:
    """Write ``sol`` (and ``extras``) to ``path`` atomically; returns the path."""
    p = Path(path)
    fmt = _format_of(p, format)
    arrays, doc = _document(sol, extras or {}, extras_meta or {})
    if fmt == "npz":

        def write(tmp: Path) -> None:
            payload = {META_KEY: np.array(json.dumps(doc))} | {k: a for k, a in arrays.items()}
            with open(tmp, "wb") as f:
                np.savez_compressed(f, **payload)  # type: ignore[arg-type]  # the stub lets **kw bind allow_pickle

    else:
        table = _to_table(sol, arrays, doc)

        def write(tmp: Path) -> None:
            import pyarrow.parquet as pq

            pq.write_table(table, tmp)

    _atomic_write(p, write)
    return p


def _column_names(key: str, meta: Mapping[str, Any], width: int) -> list[str]:
    names = meta.get("names")
    if not names or len(names) != width:
        names = [str(i) for i in range(width)]
    return [f"{key}.{n}" for n in names]


def _to_table(sol: Solution, arrays: dict[str, NDArray[Any]], doc: dict[str, Any]) -> Any:
    """The tidy Parquet table of a solution; arrays that are not columns go into the JSON."""
    import pyarrow as pa

    cols = _tidy(sol, arrays, doc)
    table = pa.table({k: pa.array(v) for k, v in cols.items()})
    return table.replace_schema_metadata({PARQUET_META_KEY: json.dumps(doc).encode("utf-8")})


def _tidy(sol: Solution, arrays: dict[str, NDArray[Any]], doc: dict[str, Any]) -> dict[str, NDArray[Any]]:
    """The tidy table's columns; records in ``doc`` each array's columns, and the rest inline."""
    n = arrays["t"].shape[0]
    batch = sol.batch_shape
    B = int(np.prod(batch)) if batch else 1
    cols: dict[str, NDArray[Any]] = {"t": np.repeat(arrays["t"], B), "j": np.repeat(arrays["j"], B)}
    if batch:
        cols["trajectory"] = np.tile(np.arange(B, dtype=np.int64), n)
        if sol.trial_ids is not None:
            cols["trial"] = np.tile(np.asarray(sol.trial_ids, dtype=np.int64).reshape(-1), n)
    doc["arrays"]["t"]["columns"], doc["arrays"]["j"]["columns"] = ["t"], ["j"]
    as_columns = list(FIELDS[2:])
    for key in doc["extras"]:  # an unbatched run's per-instant or per-interval float extras are columns too
        a = arrays[key]
        per_row = a.ndim in (1, 2) and (
            (a.dtype.kind == "f" and a.shape[0] in (n, n - 1)) or (a.dtype.kind in "iub" and a.shape[0] == n)
        )
        if not batch and n and per_row:
            as_columns.append(key)
    for key in as_columns:
        a = arrays[key]
        flat = a.reshape(-1, a.shape[-1]) if a.ndim >= 2 else a.reshape(-1, 1)
        total = n * (B if key in FIELDS else 1)
        if flat.shape[0] < total:  # per-interval arrays: nothing at the final instant
            flat = np.concatenate([flat, np.full((total - flat.shape[0], flat.shape[1]), np.nan)])
        names = [key] if a.ndim == 1 else _column_names(key, doc["arrays"][key], flat.shape[1])
        for name, v in zip(names, flat.T):
            if name in cols:
                raise ValueError(f"Expected distinct column names, got {name!r} twice (from {key!r})")
            cols[name] = v
        doc["arrays"][key]["columns"] = names
    # bit for bit (NaN payloads and -0.0 too): the raw little-endian bytes, base64
    doc["inline"] = {
        key: base64.b64encode(np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<")).tobytes()).decode("ascii")
        for key, a in arrays.items()
        if key not in as_columns and key not in ("t", "j")
    }
    return cols


def _check_schema(doc: Any, path: Path) -> dict[str, Any]:
    found = doc.get("schema") if isinstance(doc, dict) else None
    if found != SCHEMA:
        raise ValueError(f"{path}: schema {found!r} is not one this version reads (expected {SCHEMA!r})")
    return doc


def _resolve(path: str | os.PathLike[str]) -> Path:
    p = Path(path)
    if p.is_dir():  # a dqhybrid run folder
        p = p / "trajectory.npz"
    return p


def read_solution(
    path: str | os.PathLike[str], *, format: str | None = None
) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
    """The arrays and the JSON document of a results file (checked against :data:`SCHEMA`)."""
    p = _resolve(path)
    fmt = _format_of(p, format)
    if fmt == "npz":
        with np.load(p, allow_pickle=False) as z:
            if META_KEY not in z.files:
                raise ValueError(
                    f"{p}: schema None is not one this version reads (expected {SCHEMA!r}; "
                    f"no {META_KEY} entry: not a dqhybrid results file, or one written before {SCHEMA})"
                )
            doc = _check_schema(json.loads(str(z[META_KEY][()])), p)
            arrays = {k: z[k] for k in z.files if k != META_KEY}
        return arrays, doc
    import pyarrow.parquet as pq

    table = pq.read_table(p)
    raw = (table.schema.metadata or {}).get(PARQUET_META_KEY)
    doc = _check_schema(None if raw is None else json.loads(raw.decode("utf-8")), p)
    return _from_table(table, doc), doc


def _from_table(table: Any, doc: dict[str, Any]) -> dict[str, NDArray[Any]]:
    metas = doc["arrays"]
    n = metas["t"]["shape"][0]
    B = table.num_rows // n if n else 1
    arrays: dict[str, NDArray[Any]] = {}
    for key, meta in metas.items():
        shape, dtype = tuple(meta["shape"]), np.dtype(meta["dtype"])
        if key in doc["inline"]:
            raw = base64.b64decode(doc["inline"][key])
            arrays[key] = np.frombuffer(raw, dtype=dtype.newbyteorder("<")).astype(dtype).reshape(shape)
            continue
        data = np.stack([table.column(c).to_numpy() for c in meta["columns"]], axis=-1)
        if key in ("t", "j"):
            arrays[key] = np.ascontiguousarray(data[::B, 0], dtype=dtype)
            continue
        rows = int(np.prod(shape[:-1])) if len(shape) >= 2 else shape[0]
        arrays[key] = np.ascontiguousarray(data[:rows], dtype=dtype).reshape(shape)
    return arrays


def solution_fields(path: str | os.PathLike[str], *, format: str | None = None) -> dict[str, Any]:
    """The fields of the :class:`~dqhybrid.systems.Solution` stored in ``path`` (a file, or a run folder).

    ``summary`` is the dict of the :class:`~dqhybrid.systems.Summary`'s fields (or None):
    :meth:`Solution.load <dqhybrid.systems.Solution.load>` builds both, so that this module
    never imports the one that imports it.
    """
    arrays, doc = read_solution(path, format=format)
    summary = None
    if doc["summary"] is not None:
        summary = dict.fromkeys(SUMMARY_FIELDS)
        summary.update({name: arrays[f"summary.{name}"] for name in doc["summary"]})
    arc = None
    if doc["arc"] is not None:
        a = doc["arc"]
        arc = HybridArc(
            arrays["arc.t"],
            arrays["arc.j"],
            arrays["arc.x"],
            TerminationCause[a["termination"]],
            a["message"],
            Priority[a["priority"]],
        )
    seed = doc["seed"]
    if isinstance(seed, list):
        seed = tuple(seed) if doc.get("seed_type") == "tuple" else seed
    extras = {k: arrays[k] for k in doc["extras"]}
    for a in extras.values():
        a.setflags(write=False)
    return dict(
        t=arrays["t"],
        j=arrays["j"],
        x=arrays["x"],
        error=arrays["error"],
        memory=arrays["memory"],
        u=arrays["u"],
        y=arrays["y"],
        termination=TerminationCause[doc["termination"]],
        period=doc["period"],
        backend=doc["backend"],
        seed=seed,
        trial_ids=arrays.get("trial_ids"),
        noise_source=doc["noise_source"],
        summary=summary,
        note=doc["note"],
        arc=arc,
        extras=extras,
    )
