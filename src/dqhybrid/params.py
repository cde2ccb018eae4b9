r"""Parameter declarations and component registries (layer 0).

Every component (controller, measurement model, plant, reference, robot)
declares each of its parameters once, as a field of a frozen dataclass::

    @CONTROLLERS.register
    @dataclass(frozen=True)
    class HybridHysteresis(Controller):
        kind: ClassVar[str] = "hybrid"
        k1: float = param(gt=0, unit="1/s", doc="gain on the rotation part")
        delta: float = param(gt=0, lt=1, doc="hysteresis width")

The declaration (:class:`Param`: name, kind, allowed range, unit, one-line
doc, default) is the single source of

* the constructor's checks (:class:`Component` validates and converts every
  declared field in ``__post_init__``, with an API-style message:
  ``Expected k1 > 0 and finite, got -1.0``),
* the validation of scenario and sweep files (:meth:`Registry.check_table`,
  with a file-style message: ``FILE: controller.k1 = -1.0: expected a gain > 0``),
* the parameter tables of the documentation (:meth:`Registry.markdown`),
* the numeric parameter vector a compiled kernel reads (:func:`kernel_parameters`).

A :class:`Registry` maps a ``kind`` (the name used in files) to a component
class; adding a component is one module and one ``register``. Hand-written:
scipy.stats-like declarations, but for frozen dataclasses and file formats,
which no library we depend on provides. See ``docs/conventions.md`` and
``docs/architecture.md``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Iterator, Mapping
from typing import Any, ClassVar, Generic, NoReturn, TypeVar, cast, overload

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "REQUIRED",
    "Param",
    "param",
    "schema",
    "Component",
    "Registry",
    "kernel_parameters",
    "FileFail",
    "MAGNITUDE_LIMIT",
    "ComponentTable",
    "Delegated",
]

KINDS = ("real", "int", "bool", "choice", "vector", "matrix", "list", "rows", "str", "component")

#: The largest magnitude a ``real`` or ``int`` parameter may have. No gain, noise level, mass or
#: length of a pose-control problem comes near it, and far larger values (``k1 = 1e300``,
#: ``std = 1e200``) only overflow float64 within a few samples.
MAGNITUDE_LIMIT = 1e12


class _Required:
    """Marker: the parameter has no default."""

    def __repr__(self) -> str:
        return "REQUIRED"


#: The default of a parameter that must be given.
REQUIRED: Any = _Required()

#: ``fail(key, value, expected)`` raises the caller's one-line file error; it never returns.
FileFail = Callable[[str, object, str], NoReturn]

_T = TypeVar("_T")


def _hashable(value: object) -> bool:
    try:
        hash(value)
    except TypeError:
        return False
    return True


def _brief(value: object) -> str:
    """``repr(value)`` on one line (a numpy array's repr spans lines), at most 80 characters."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 80 else text[:77] + "..."


def _shown(value: object) -> str:
    """How a message shows a value: the repr of a plain value (a number, a string, ``None``), else its type
    (and its ``name``, if it has a short one), never the repr of a big object."""
    if value is None or isinstance(value, (bool, int, float, str, bytes, np.generic)):
        return _brief(value)
    name = getattr(value, "name", None)
    label = f" {name!r}" if isinstance(name, str) and len(name) <= 60 else ""
    return f"a {type(value).__name__}{label}"


def _is_real(value: object) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


@dataclasses.dataclass(frozen=True)
class Param:
    """One declared parameter of a component.

    Attributes
    ----------
    name : str
        The field name (set by :func:`schema`).
    kind : {"real", "int", "bool", "choice", "vector", "matrix", "list", "rows", "str", "component"}
        ``"real"``: a finite float within the bounds; ``"int"``: an integer
        within the bounds; ``"choice"``: one of ``choices``; ``"vector"``:
        ``size`` finite floats (a tuple); ``"component"``: another component (a block's inner
        plant, controller or measurement model): from Python an object, in files a nested table
        ``{kind = ..., ...}`` of a component of the :class:`Registry` given as ``choices``.
    doc : str
        One line, shown in the documentation's parameter tables.
    unit : str
        Physical unit (``"1/s"``, ``"s"``, ``"rad"``, ``""`` for none).
    default : object
        :data:`REQUIRED` if the parameter must be given; ``None`` makes it optional.
    gt, ge, lt, le : float or None
        Bounds of a real or int parameter (strict: ``gt``/``lt``).
    choices : tuple, Mapping or None
        Allowed values of a ``"choice"`` parameter; a :class:`Registry` allows
        the names registered at the time of the check (a robot registered later
        is accepted too).
    size : int or None
        Length of a ``"vector"`` parameter, rows (= columns) of a ``"matrix"``, the length of each
        row of a ``"rows"`` parameter (a list of any number of rows; ``"list"``: of numbers).
    noun : str
        How file messages name a value: ``"a number"`` (default for reals),
        ``"a gain"``, ``"an integer"``.
    """

    name: str = ""
    kind: str = "real"
    doc: str = ""
    unit: str = ""
    default: Any = REQUIRED
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple[Any, ...] | Mapping[Any, Any] | None = None
    size: int | None = None
    noun: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"Expected kind in {KINDS}, got {self.kind!r}")
        if self.kind == "choice" and self.choices is None:
            raise ValueError(f"Expected choices for the choice parameter {self.name!r}")
        if self.kind == "component" and not isinstance(self.choices, Registry):
            raise ValueError(f"Expected a Registry as choices of the component parameter {self.name!r}")
        if self.kind in ("vector", "matrix", "rows") and not (isinstance(self.size, int) and self.size > 0):
            raise ValueError(f"Expected a size > 0 for the {self.kind} parameter {self.name!r}")

    # ------------------------------------------------------------ descriptions
    @property
    def _options(self) -> tuple[Any, ...] | Mapping[Any, Any]:
        """``choices`` of a choice parameter (never None there: checked on construction)."""
        return () if self.choices is None else self.choices

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    @property
    def optional(self) -> bool:
        """``None`` is allowed (the default is ``None``)."""
        return self.default is None

    def interval(self) -> str:
        """The allowed range of a real or int parameter: ``"> 0"``, ``"in (0, 1)"``, ``">= 0"``, ``""``."""
        lo = (self.gt, "(") if self.gt is not None else (self.ge, "[") if self.ge is not None else None
        hi = (self.lt, ")") if self.lt is not None else (self.le, "]") if self.le is not None else None
        if lo and hi:
            return f"in {lo[1]}{lo[0]:g}, {hi[0]:g}{hi[1]}"
        if lo:
            return f"{'>' if lo[1] == '(' else '>='} {lo[0]:g}"
        if hi:
            return f"{'<' if hi[1] == ')' else '<='} {hi[0]:g}"
        return ""

    def expected(self) -> str:
        """What a file must give, for one-line messages: ``"a gain > 0"``, ``"-1 or 1"``, ``"true or false"``."""
        if self.kind == "bool":
            return "true or false"
        if self.kind == "choice":
            if len(self._options) == 2 and not isinstance(self._options, Mapping):
                return (
                    f"{self._options[0]!r} or {self._options[1]!r}".replace("'", "")
                    if all(_is_real(c) for c in self._options)
                    else f"one of {list(self._options)}"
                )
            return f"one of {list(self._options)}"
        if self.kind == "vector":
            return f"a list of {self.size} numbers"
        if self.kind == "matrix":
            return f"a {self.size}x{self.size} matrix (a list of {self.size} rows of {self.size} numbers)"
        if self.kind == "list":
            return "a non-empty list of numbers"
        if self.kind == "rows":
            return f"a non-empty list of rows of {self.size} numbers"
        if self.kind == "str":
            return "a string"
        if self.kind == "component":
            reg = cast(Registry, self.choices)
            return f"a {reg.what} table {{kind = ..., ...}} with kind one of {list(reg)}"
        noun = self.noun or ("an integer" if self.kind == "int" else "a number")
        iv = self.interval()
        return f"{noun} {iv}" if iv else noun

    def describe(self) -> str:
        """Type and range for the documentation tables."""
        if self.kind in ("real", "int"):
            iv = self.interval()
            return f"{self.kind} {iv}".strip()
        if self.kind == "choice":
            if isinstance(self._options, Registry):
                return f"a registered {self._options.what}: " + ", ".join(f"`{c}`" for c in self._options)
            return " \\| ".join(repr(c) if isinstance(c, str) else f"{c:g}" for c in self._options)
        if self.kind == "vector":
            return f"{self.size} reals"
        if self.kind == "matrix":
            return f"{self.size}x{self.size} reals"
        if self.kind == "list":
            return "list of reals"
        if self.kind == "rows":
            return f"list of rows of {self.size} reals"
        if self.kind == "component":
            return f"a nested `{cast(Registry, self.choices).what}` table (its `kind` and parameters)"
        return self.kind

    # ------------------------------------------------------------ checking
    def _in_range(self, v: float) -> bool:
        return (
            (self.gt is None or v > self.gt)
            and (self.ge is None or v >= self.ge)
            and (self.lt is None or v < self.lt)
            and (self.le is None or v <= self.le)
        )

    def coerce(self, value: Any) -> Any:
        """The value converted to the parameter's type, or a ``TypeError``/``ValueError`` (API style).

        Messages follow scipy: ``Expected k1 > 0 and finite, got -1.0``.
        """
        if value is None and self.optional:
            return None
        n = self.name
        if self.kind in ("real", "int"):
            if isinstance(value, (bool, np.bool_, str, bytes)):  # float("2") and float(True) would pass
                raise TypeError(f"Expected {n} to be a real number, got {type(value).__name__} {value!r}")
            if not _is_real(value):
                try:
                    v = float(value)
                except (TypeError, ValueError):
                    raise TypeError(f"Expected {n} to be a real number, got {type(value).__name__}") from None
            else:
                v = float(value)
            if math.isfinite(v) and abs(v) > MAGNITUDE_LIMIT:
                raise ValueError(f"Expected {n} of magnitude at most {MAGNITUDE_LIMIT:g}, got {value!r}")
            iv = self.interval()
            if self.kind == "int":
                if not (math.isfinite(v) and v == int(v) and self._in_range(v)):
                    raise ValueError(f"Expected {n} to be an integer{' ' + iv if iv else ''}, got {value!r}")
                return int(v)
            if not (math.isfinite(v) and self._in_range(v)):
                raise ValueError(
                    f"Expected {n} {iv} and finite, got {value!r}"
                    if iv
                    else f"Expected {n} to be finite, got {value!r}"
                )
            return v
        if self.kind == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise TypeError(f"Expected {n} to be True or False, got {_shown(value)}")
            return bool(value)
        if self.kind == "choice":
            if isinstance(value, (bool, np.bool_)) or not _hashable(value) or value not in self._options:
                raise ValueError(f"Expected {n} in {{{', '.join(map(str, self._options))}}}, got {_shown(value)}")
            return next(c for c in self._options if c == value)
        if self.kind == "vector":
            arr = np.asarray(value, dtype=np.float64) if not isinstance(value, str) else None
            if arr is None or arr.shape != (self.size,) or not np.all(np.isfinite(arr)):
                raise ValueError(f"Expected {n} to be {self.size} finite numbers, got {_brief(value)}")
            return tuple(float(x) for x in arr)
        if self.kind == "matrix":
            try:
                arr = None if isinstance(value, str) else np.asarray(value, dtype=np.float64)
            except (TypeError, ValueError):
                arr = None
            k = self.size
            if arr is None or arr.shape != (k, k) or not np.all(np.isfinite(arr)):
                raise ValueError(f"Expected {n} to be a {k}x{k} matrix of finite numbers, got {_brief(value)}")
            return tuple(tuple(float(x) for x in row) for row in arr)
        if self.kind in ("list", "rows"):
            try:
                arr = None if isinstance(value, str) else np.asarray(value, dtype=np.float64)
            except (TypeError, ValueError):
                arr = None
            want = (1,) if self.kind == "list" else (2,)
            if (
                arr is None
                or arr.ndim != want[0]
                or arr.shape[0] < 1
                or not np.all(np.isfinite(arr))
                or (self.kind == "rows" and arr.shape[1] != self.size)
            ):
                raise ValueError(f"Expected {n} to be {self.expected()} (finite), got {_brief(value)}")
            if self.kind == "list":
                return tuple(float(x) for x in arr)
            return tuple(tuple(float(x) for x in row) for row in arr)
        if self.kind == "component":
            kind = getattr(value, "kind", None)
            if isinstance(value, (str, bytes, Mapping)) or _is_real(value) or not isinstance(kind, str):
                reg = cast(Registry, self.choices)
                raise TypeError(
                    f"Expected {n} to be a {reg.what} object (a registered one: {list(reg)}, or your own), "
                    f"got {_shown(value)}"
                )
            return value
        if not isinstance(value, str):
            raise TypeError(f"Expected {n} to be a string, got {type(value).__name__}")
        return value

    def check_file_value(self, key: str, value: Any, fail: FileFail) -> Any:
        """Validate a value read from a TOML file; ``fail(key, value, expected)`` on a mistake."""
        if self.kind in ("real", "int"):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                fail(key, value, "an integer" if self.kind == "int" else "a number")
            if not math.isfinite(float(value)):
                fail(key, value, "a finite number")
            if abs(float(value)) > MAGNITUDE_LIMIT:
                fail(
                    key,
                    value,
                    f"a number of magnitude at most {MAGNITUDE_LIMIT:g} (larger ones overflow "
                    "the simulation's float64 arithmetic)",
                )
            if not self._in_range(float(value)) or (self.kind == "int" and not isinstance(value, int)):
                fail(key, value, self.expected())
            return int(value) if self.kind == "int" else float(value)
        if self.kind == "bool":
            if not isinstance(value, bool):
                fail(key, value, "true or false")
            return value
        if self.kind == "choice":
            if isinstance(value, bool) or not _hashable(value) or value not in self._options:
                fail(key, value, self.expected())
            return next(c for c in self._options if c == value)
        if self.kind == "vector":
            if not isinstance(value, list) or len(value) != self.size:
                fail(key, value, self.expected())
            out = []
            for i, v in enumerate(value):
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    fail(f"{key}[{i}]", v, "a number")
                if not math.isfinite(float(v)):
                    fail(f"{key}[{i}]", v, "a finite number")
                out.append(float(v))
            return tuple(out)
        if self.kind == "matrix":
            if not isinstance(value, list) or len(value) != self.size:
                fail(key, value, self.expected())
            rows = []
            for i, row in enumerate(value):
                if not isinstance(row, list) or len(row) != self.size:
                    fail(f"{key}[{i}]", row, f"a row of {self.size} numbers")
                out_row = []
                for j, v in enumerate(row):
                    if isinstance(v, bool) or not isinstance(v, (int, float)):
                        fail(f"{key}[{i}][{j}]", v, "a number")
                    if not math.isfinite(float(v)):
                        fail(f"{key}[{i}][{j}]", v, "a finite number")
                    out_row.append(float(v))
                rows.append(tuple(out_row))
            return tuple(rows)
        if self.kind == "list":
            if not isinstance(value, list) or not value:
                fail(key, value, self.expected())
            for i, v in enumerate(value):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
                    fail(f"{key}[{i}]", v, "a finite number")
            return tuple(float(v) for v in value)
        if self.kind == "rows":
            if not isinstance(value, list) or not value:
                fail(key, value, self.expected())
            out_rows = []
            for i, row in enumerate(value):
                if not isinstance(row, list) or len(row) != self.size:
                    fail(f"{key}[{i}]", row, f"a row of {self.size} numbers")
                for j, v in enumerate(row):
                    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
                        fail(f"{key}[{i}][{j}]", v, "a finite number")
                out_rows.append(tuple(float(v) for v in row))
            return tuple(out_rows)
        if self.kind == "component":
            return _check_component_table(cast(Registry, self.choices), key, value, fail)
        if not isinstance(value, str):
            fail(key, value, "a string")
        return value


@overload
def param(
    *,
    kind: str = "real",
    doc: str = "",
    unit: str = "",
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: Iterable[Any] | None = None,
    size: int | None = None,
    noun: str | None = None,
) -> Any: ...
@overload
def param(
    default: _T,
    *,
    kind: str = "real",
    doc: str = "",
    unit: str = "",
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: Iterable[Any] | None = None,
    size: int | None = None,
    noun: str | None = None,
) -> _T: ...
def param(
    default: Any = REQUIRED,
    *,
    kind: str = "real",
    doc: str = "",
    unit: str = "",
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: Iterable[Any] | None = None,
    size: int | None = None,
    noun: str | None = None,
) -> Any:
    """A dataclass field that declares a parameter (see :class:`Param`).

    ``default`` is :data:`REQUIRED` for a parameter that must be given.
    """
    if choices is not None and not isinstance(choices, Mapping):  # a registry stays live: its names now
        choices = tuple(choices)
    p = Param(
        kind=kind,
        doc=doc,
        unit=unit,
        default=default,
        gt=gt,
        ge=ge,
        lt=lt,
        le=le,
        choices=choices,
        size=size,
        noun=noun,
    )
    if default is REQUIRED:
        return dataclasses.field(metadata={"param": p})
    return dataclasses.field(default=default, metadata={"param": p})


def schema(cls: Any) -> tuple[Param, ...]:
    """The declared parameters of a component class (or instance), in declaration order."""
    if not dataclasses.is_dataclass(cls):
        return tuple(getattr(cls, "__params__", ()))
    out = []
    for f in dataclasses.fields(cls):
        p = f.metadata.get("param")
        if p is not None:
            out.append(dataclasses.replace(p, name=f.name))
    return tuple(out)


class Component:
    """Mixin of a component whose dataclass fields are declared with :func:`param`.

    ``__post_init__`` converts and checks every declared field
    (:meth:`Param.coerce`), then calls :meth:`check`, which a component
    overrides for checks across parameters.
    """

    #: The name of the component in files and registries.
    kind: ClassVar[str]
    #: File shorthands: ``{"k": ("k1", "k2")}`` lets a file set ``k1 = k2 = k``.
    shorthands: ClassVar[dict[str, tuple[str, ...]]] = {}

    def __post_init__(self) -> None:
        for p in schema(type(self)):
            object.__setattr__(self, p.name, p.coerce(getattr(self, p.name)))
        self.check()

    def check(self) -> None:
        """Checks across parameters (none by default)."""

    def parameters(self) -> dict[str, Any]:
        """The declared parameters and their values (for manifests; an inner component as a nested dict)."""
        out = {}
        for p in schema(type(self)):
            v = getattr(self, p.name)
            if p.kind == "component":
                inner = getattr(v, "parameters", None)
                v = {"kind": v.kind, **(inner() if callable(inner) else {})}
            out[p.name] = v
        return out


def kernel_parameters(component: Any) -> NDArray[np.float64]:
    """The numeric parameters in declaration order as float64 (``None`` -> NaN, bools -> 0/1).

    This is the parameter vector ``prm`` a compiled per-element kernel reads;
    non-numeric parameters are skipped. A component that is not a flat declaration (a chain of
    measurement models) gives its own vector by a ``kernel_vector()`` method.
    """
    custom = getattr(component, "kernel_vector", None)
    if callable(custom):
        return np.asarray(custom(), dtype=np.float64)
    vals = []
    for p in schema(type(component)):
        v = getattr(component, p.name)
        if p.kind in ("real", "int", "bool") or (p.kind == "choice" and all(_is_real(c) for c in p._options)):
            vals.append(np.nan if v is None else float(v))
        elif p.kind == "vector":
            vals.extend(np.nan if v is None else float(x) for x in (v or ()))
        elif p.kind == "matrix":  # row-major
            vals.extend([np.nan] * (p.size or 0) ** 2 if v is None else [float(x) for row in v for x in row])
    return np.array(vals, dtype=np.float64)


def _qualified(obj: object) -> str:
    """``module.QualName`` of a class or function, or of an instance's class."""
    target = obj if hasattr(obj, "__qualname__") else type(obj)
    return f"{getattr(target, '__module__', '?')}.{getattr(target, '__qualname__', repr(target))}"


class Registry(Mapping[str, Any]):
    """Components of one sort (``"controller"``, ``"noise"``, ...) by their ``kind``.

    Parameters
    ----------
    what : str
        The sort, as named in messages (``"controller"``).

    Notes
    -----
    The plugins (:mod:`dqhybrid.plugins`) load the first time any registry is listed (iterated,
    counted, shown) or asked for a name it does not have, never on a registration or a lookup of
    a name it has.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> TOYS = Registry("toy")
    >>> @TOYS.register
    ... @dataclass(frozen=True)
    ... class Spring(Component):
    ...     kind = "spring"
    ...     stiffness: float = param(gt=0, unit="N/m", doc="spring constant")
    >>> TOYS["spring"](stiffness=2.0)
    Spring(stiffness=2.0)
    >>> Spring(-1.0)
    Traceback (most recent call last):
    ...
    ValueError: Expected stiffness > 0 and finite, got -1.0
    """

    def __init__(self, what: str) -> None:
        self.what = what
        self._items: dict[str, Any] = {}
        #: Who registered each name: ``"dqhybrid"`` (shipped), a plugin's label, or absent (other code).
        self._origin: dict[str, str] = {}

    def _all(self) -> dict[str, Any]:
        """The registrations, once the plugins have loaded (the lazy hook: :func:`dqhybrid.plugins.load`)."""
        from dqhybrid import plugins

        plugins.load()
        return self._items

    @overload
    def register(self, obj: _T, *, name: str | None = None) -> _T: ...
    @overload
    def register(self, obj: None = None, *, name: str | None = None) -> Callable[[_T], _T]: ...
    def register(self, obj: _T | None = None, *, name: str | None = None) -> _T | Callable[[_T], _T]:
        """Register ``obj`` under ``name`` (default ``obj.kind``); usable as a decorator. Returns ``obj``.

        A name a plugin registers (:mod:`dqhybrid.plugins`) that dqhybrid ships, or another plugin
        registered, is an error naming both; the plugin is left out.
        """

        def deco(o: _T) -> _T:
            from dqhybrid import plugins

            key = name if name is not None else getattr(o, "kind", None)
            if not isinstance(key, str) or not key:
                raise TypeError(f"Expected a {self.what} with a kind (a non-empty str) or name=, got {o!r}")
            module = str(getattr(o, "__module__", None) or "")
            origin = "dqhybrid" if module.split(".")[0] == "dqhybrid" else plugins.current()
            if key in self._items and self._items[key] is not o:
                prev, prev_origin = self._items[key], self._origin.get(key)
                if origin not in (None, "dqhybrid") and prev_origin != origin:
                    owner = (
                        "dqhybrid ships" if prev_origin == "dqhybrid" else f"{prev_origin or 'other code'} registered"
                    )
                    raise ValueError(
                        f"{origin} registers a {self.what} named {key!r} ({_qualified(o)}), which {owner} "
                        f"({_qualified(prev)}); a plugin's names must be new"
                    )
                if origin == "dqhybrid" and prev_origin is not None and prev_origin != "dqhybrid":  # plugin first
                    plugins.forget(
                        prev_origin,
                        f"ValueError: its {self.what} named {key!r} ({_qualified(prev)}) is one dqhybrid ships "
                        f"({_qualified(o)}); a plugin's names must be new",
                    )
                elif getattr(prev, "__qualname__", None) != getattr(o, "__qualname__", None) or getattr(
                    prev, "__module__", None
                ) != getattr(o, "__module__", None):
                    raise ValueError(f"a {self.what} named {key!r} is already registered ({prev!r})")
            self._items[key] = o
            if origin is None:
                self._origin.pop(key, None)
            else:
                self._origin[key] = origin
            if origin not in (None, "dqhybrid"):
                plugins.note(self, key)
            return o

        return deco if obj is None else deco(obj)

    def origin(self, name: str) -> str | None:
        """Who registered ``name``: ``"dqhybrid"``, a plugin's :attr:`~dqhybrid.plugins.Plugin.label`, or ``None``."""
        return self._origin.get(name)

    def sort(self, key: Callable[[str, Any], Any]) -> None:
        """Reorder the registrations by ``key(name, obj)`` (stable)."""
        self._items = dict(sorted(self._items.items(), key=lambda kv: key(kv[0], kv[1])))

    def unregister(self, name: str) -> None:
        """Remove a registration (tests register toy components and remove them again)."""
        self._items.pop(name, None)
        self._origin.pop(name, None)

    def __getitem__(self, name: str) -> Any:
        try:
            return self._items[name]
        except (KeyError, TypeError):
            pass
        items = self._all()  # a name it does not have: the plugins may bring it
        try:
            return items[name]
        except (KeyError, TypeError):
            raise KeyError(f"no {self.what} named {name!r}; expected one of {list(items)}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._all())

    def __len__(self) -> int:
        return len(self._all())

    def __repr__(self) -> str:
        return f"Registry({self.what!r}, {list(self._all())})"

    def schema(self, name: str) -> tuple[Param, ...]:
        """The declared parameters of the component ``name``."""
        return schema(self[name])

    # ------------------------------------------------------------ files
    def check_kind(self, key: str, value: Any, fail: FileFail, allowed: Iterable[str] | None = None) -> str:
        """``value`` if it names a registered component (of ``allowed``, if given), else ``fail``."""
        names = list(self._all()) if allowed is None else list(allowed)
        if not isinstance(value, str) or value not in names:
            fail(key, value, f"one of {names}")
        return value

    def check_table(
        self, kind: str, table: Mapping[str, Any], prefix: str, fail: FileFail, *, skip: Iterable[str] = ()
    ) -> dict[str, Any]:
        """Validate a file table's parameters of component ``kind``: ``{name: value}`` as given.

        Unknown keys, wrong types, out-of-range values and missing required
        parameters call ``fail(f"{prefix}.{key}", value, expected)``.
        Shorthands (``k`` for ``k1 = k2 = k``) are expanded. Keys in ``skip``
        (and ``kind``) are ignored. Defaults are not filled in.
        """
        cls = self[kind]
        params = {p.name: p for p in schema(cls)}
        short = dict(getattr(cls, "shorthands", {}) or {})
        allowed = set(params) | set(short)
        for key in table:
            if key == "kind" or key in skip:
                continue
            if key not in allowed:
                fail(f"{prefix}.{key}", table[key], f"one of the keys {sorted(allowed)} (unknown key)")
        out = {}
        for key, value in table.items():
            if key == "kind" or key in skip:
                continue
            if key in short:
                target = params[short[key][0]]
                out[key] = target.check_file_value(f"{prefix}.{key}", value, fail)
            else:
                out[key] = params[key].check_file_value(f"{prefix}.{key}", value, fail)
        for s, targets in short.items():
            if s in out and any(t in out for t in targets):
                fail(f"{prefix}.{s}", out[s], f"either {s} or {' and '.join(targets)}, not both")
        for p in params.values():
            covered = p.name in out or any(p.name in t and s in out for s, t in short.items())
            if p.required and not covered:
                alt = [s for s, t in short.items() if p.name in t]
                extra = f" (missing; or {alt[0]} for {' = '.join(short[alt[0]])} = {alt[0]})" if alt else " (missing)"
                fail(f"{prefix}.{p.name}", None, p.expected() + extra)
        return out

    def build(self, kind: str, values: Mapping[str, Any]) -> Any:
        """The component ``kind`` built from file values (shorthands expanded), as :meth:`check_table` returns."""
        cls = self[kind]
        short = dict(getattr(cls, "shorthands", {}) or {})
        kw: dict[str, Any] = {}
        for key, value in values.items():
            if key in short:
                for t in short[key]:
                    kw.setdefault(t, value)
            else:
                kw[key] = value
        for key, value in values.items():  # explicit values win over a shorthand
            if key not in short:
                kw[key] = value
        for p in schema(cls):  # a nested component given as a table (a file's): built by its own registry
            v = kw.get(p.name)
            if p.kind == "component" and isinstance(v, Mapping):
                reg = cast(Registry, p.choices)
                kw[p.name] = reg.build(v["kind"], {k: x for k, x in v.items() if k != "kind"})
        return cls(**kw)

    # ------------------------------------------------------------ docs
    def markdown(self) -> str:
        """One Markdown table of parameters per registered component (the docs' parameter tables)."""
        out = []
        for name, cls in self._all().items():
            doc = (getattr(cls, "__doc__", None) or "").strip().splitlines()
            out.append(f"### `{name}`: {getattr(cls, '__name__', name)}\n")
            if doc:
                out.append(doc[0] + "\n")
            ps = schema(cls)
            if not ps:
                out.append("No parameters.\n")
                continue
            out.append("| parameter | type and range | unit | default | description |")
            out.append("|---|---|---|---|---|")
            for p in ps:
                default = "required" if p.required else ("none" if p.default is None else f"`{p.default!r}`")
                doc_cell = p.doc.replace("|", "\\|")  # a pipe would end the cell
                out.append(f"| `{p.name}` | {p.describe()} | {p.unit or '–'} | {default} | {doc_cell} |")
            short = getattr(cls, "shorthands", {}) or {}
            for s, t in short.items():
                out.append(f"| `{s}` | shorthand | | | sets {' = '.join(f'`{x}`' for x in t)} = `{s}` in files |")
            out.append("")
        return "\n".join(out)


class ComponentTable(dict[str, Any]):
    """A nested component's validated file table ``{"kind": ..., param: value, ...}``.

    What :meth:`dqhybrid.params.Param.check_file_value` gives for a ``"component"`` parameter: a
    dict, so it is JSON-ready in manifests, and hashable (by its sorted items), so the scenario
    specs that hold it stay hashable. :meth:`dqhybrid.params.Registry.build` builds the component
    from it.
    """

    def __hash__(self) -> int:  # type: ignore[override]
        return hash(tuple(sorted(self.items())))


def _check_component_table(registry: Registry, key: str, value: Any, fail: FileFail) -> ComponentTable:
    """A file's nested component table validated by ``registry`` (its kind, its declared parameters, the
    component's own checks across them), else ``fail`` naming the nested key (``controller.controller.k1``)."""
    if not isinstance(value, Mapping):
        fail(key, value, f"a {registry.what} table {{kind = ..., ...}} with kind one of {list(registry)}")
    kind = registry.check_kind(f"{key}.kind", value.get("kind"), fail)
    checked = registry.check_table(kind, value, key, fail)
    try:
        registry.build(kind, checked)
    except (TypeError, ValueError) as exc:  # a check across the nested component's parameters
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        fail(key, dict(value), msg)
    return ComponentTable({"kind": kind, **checked})


_V = TypeVar("_V")


class Delegated(Generic[_V]):
    """A class attribute of a block that is its inner component's: ``output_kind = Delegated("controller")``.

    On an instance it reads the attribute of the same name of the field ``inner`` (the wrapped
    component); on the class, where no inner component exists yet, it is ``on_class`` (``None``:
    registries and file checks that look at the class see "not known before it is built").
    """

    def __init__(self, inner: str, on_class: Any = None) -> None:
        self.inner = inner
        self.on_class = on_class
        self.name = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @overload
    def __get__(self, obj: None, owner: type | None = None) -> Any: ...
    @overload
    def __get__(self, obj: object, owner: type | None = None) -> _V: ...
    def __get__(self, obj: object | None, owner: type | None = None) -> Any:
        if obj is None:
            return self.on_class
        return getattr(getattr(obj, self.inner), self.name)
