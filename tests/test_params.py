"""Parameter declarations and registries: one declaration gives the checks, the file validation and the docs."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from dqhybrid.params import REQUIRED, Component, Param, Registry, kernel_parameters, param, schema


class FileProblem(ValueError):
    pass


def fail(key, value, expected):
    raise FileProblem(f"f.toml: {key} = {value!r}: expected {expected}")


TOYS = Registry("toy")


@TOYS.register
@dataclass(frozen=True)
class Spring(Component):
    """A spring for the tests."""

    kind: ClassVar[str] = "spring"
    shorthands: ClassVar[dict] = {"k": ("k1", "k2")}
    k1: float = param(gt=0, unit="N/m", doc="first stiffness", noun="a gain")
    k2: float = param(gt=0, unit="N/m", doc="second stiffness", noun="a gain")
    ratio: float = param(0.5, gt=0, lt=1, doc="a ratio")
    count: int = param(3, kind="int", ge=1, doc="a count")
    sign: int | None = param(None, kind="choice", choices=(-1, 1), doc="a sign")
    flag: bool = param(False, kind="bool", doc="a flag")
    where: tuple = param((0.0, 0.0), kind="vector", size=2, unit="m", doc="a point")


def test_schema_lists_declared_fields_in_order():
    names = [p.name for p in schema(Spring)]
    assert names == ["k1", "k2", "ratio", "count", "sign", "flag", "where"]
    assert schema(Spring)[0].required and not schema(Spring)[2].required
    assert schema(Spring(1.0, 2.0)) == schema(Spring)


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        ({"k1": -1.0, "k2": 1.0}, ValueError, r"Expected k1 > 0 and finite, got -1\.0"),
        ({"k1": np.inf, "k2": 1.0}, ValueError, r"k1 > 0 and finite"),
        ({"k1": "stiff", "k2": 1.0}, TypeError, r"Expected k1 to be a real number, got str"),
        ({"k1": 1.0, "k2": 1.0, "ratio": 1.0}, ValueError, r"Expected ratio in \(0, 1\) and finite"),
        ({"k1": 1.0, "k2": 1.0, "ratio": np.nan}, ValueError, r"ratio in \(0, 1\)"),
        ({"k1": 1.0, "k2": 1.0, "count": 0}, ValueError, r"count to be an integer >= 1"),
        ({"k1": 1.0, "k2": 1.0, "count": 1.5}, ValueError, r"count to be an integer"),
        ({"k1": 1.0, "k2": 1.0, "sign": 0}, ValueError, r"Expected sign in \{-1, 1\}"),
        ({"k1": 1.0, "k2": 1.0, "flag": 1}, TypeError, r"flag to be True or False"),
        ({"k1": 1.0, "k2": 1.0, "where": (1.0,)}, ValueError, r"where to be 2 finite numbers"),
    ],
)
def test_constructor_checks_come_from_the_declaration(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        Spring(**kwargs)


def test_constructor_converts():
    s = Spring(np.float32(2.0), 3, count=2.0, sign=-1, where=[1, 2])
    assert type(s.k1) is float and s.k2 == 3.0 and type(s.count) is int and s.where == (1.0, 2.0)
    assert s.parameters() == {
        "k1": 2.0,
        "k2": 3.0,
        "ratio": 0.5,
        "count": 2,
        "sign": -1,
        "flag": False,
        "where": (1.0, 2.0),
    }
    np.testing.assert_array_equal(kernel_parameters(s), [2.0, 3.0, 0.5, 2.0, -1.0, 0.0, 1.0, 2.0])
    assert np.isnan(kernel_parameters(Spring(1.0, 1.0))[4])  # sign None -> NaN


@pytest.mark.parametrize(
    "table, match",
    [
        ({"k1": -1.0, "k2": 1.0}, r"spring\.k1 = -1\.0: expected a gain > 0$"),
        ({"k1": "x", "k2": 1.0}, r"spring\.k1 = 'x': expected a number$"),
        ({"k1": float("nan"), "k2": 1.0}, r"spring\.k1 = nan: expected a finite number$"),
        ({"k1": 1.0, "k2": 1.0, "ratio": 1.5}, r"spring\.ratio = 1\.5: expected a number in \(0, 1\)$"),
        ({"k1": 1.0, "k2": 1.0, "count": 1.5}, r"spring\.count = 1\.5: expected an integer >= 1$"),
        ({"k1": 1.0, "k2": 1.0, "sign": 0}, r"spring\.sign = 0: expected -1 or 1$"),
        ({"k1": 1.0, "k2": 1.0, "flag": "yes"}, r"spring\.flag = 'yes': expected true or false$"),
        ({"k1": 1.0, "k2": 1.0, "where": [1.0]}, r"spring\.where = \[1\.0\]: expected a list of 2 numbers$"),
        ({"k1": 1.0, "k2": 1.0, "colour": 1}, r"spring\.colour = 1: expected one of the keys .*\(unknown key\)$"),
        ({"k2": 1.0}, r"spring\.k1 = None: expected a gain > 0 \(missing; or k for k1 = k2 = k\)$"),
        ({"k": 1.0, "k1": 2.0}, r"spring\.k = 1\.0: expected either k or k1 and k2, not both$"),
        ({"k": -1.0}, r"spring\.k = -1\.0: expected a gain > 0$"),
    ],
)
def test_file_tables_get_one_line_errors(table, match):
    with pytest.raises(FileProblem, match=r"^f\.toml: " + match):
        TOYS.check_table("spring", table, "spring", fail)


def test_file_table_builds_with_shorthand_and_defaults():
    values = TOYS.check_table("spring", {"kind": "spring", "k": 2.0, "where": [1, 2]}, "spring", fail)
    assert values == {"k": 2.0, "where": (1.0, 2.0)}
    s = TOYS.build("spring", values)
    assert (s.k1, s.k2, s.where, s.count) == (2.0, 2.0, (1.0, 2.0), 3)


def test_registry_lookup_and_kinds():
    assert list(TOYS) == ["spring"] and TOYS["spring"] is Spring
    with pytest.raises(KeyError, match=r"no toy named 'coil'; expected one of \['spring'\]"):
        TOYS["coil"]
    with pytest.raises(FileProblem, match=r"spring\.kind = 'coil': expected one of \['spring'\]"):
        TOYS.check_kind("spring.kind", "coil", fail)
    with pytest.raises(TypeError, match="with a kind"):
        TOYS.register(object())

    @dataclass(frozen=True)
    class Other(Component):
        kind: ClassVar[str] = "spring"

    with pytest.raises(ValueError, match="already registered"):
        TOYS.register(Other)
    reg = Registry("thing")
    reg.register(len, name="length")
    assert reg["length"] is len and reg.schema("length") == ()
    reg.unregister("length")
    assert "length" not in reg


def test_markdown_table_from_the_declaration():
    md = TOYS.markdown()
    assert "### `spring`: Spring" in md and "A spring for the tests." in md
    assert "| `k1` | real > 0 | N/m | required | first stiffness |" in md
    assert "| `ratio` | real in (0, 1) | – | `0.5` | a ratio |" in md
    assert "| `sign` | -1 \\| 1 | – | none | a sign |" in md
    assert "| `k` | shorthand | | | sets `k1` = `k2` = `k` in files |" in md


def test_param_rejects_bad_declarations():
    with pytest.raises(ValueError, match="kind in"):
        Param(kind="complex")
    with pytest.raises(ValueError, match="choices"):
        Param(name="x", kind="choice")
    with pytest.raises(ValueError, match="size"):
        Param(name="x", kind="vector")
    assert repr(REQUIRED) == "REQUIRED"


@dataclass(frozen=True)
class Body(Component):
    """A body with a matrix parameter."""

    kind: ClassVar[str] = "body"
    inertia: tuple = param(((1.0, 0.0), (0.0, 2.0)), kind="matrix", size=2, unit="kg m^2", doc="inertia")


def test_matrix_parameters_are_row_tuples_and_flatten_row_major():
    b = Body(np.array([[1, 2], [3, 4]]))
    assert b.inertia == ((1.0, 2.0), (3.0, 4.0))
    np.testing.assert_array_equal(kernel_parameters(b), [1.0, 2.0, 3.0, 4.0])
    hash(b)  # frozen and hashable, like every component
    for bad in ([1.0, 2.0], [[1.0, np.nan], [0.0, 1.0]], "eye", np.eye(3)):
        with pytest.raises(ValueError, match=r"Expected inertia to be a 2x2 matrix of finite numbers"):
            Body(bad)
    p = schema(Body)[0]
    assert p.describe() == "2x2 reals" and "a list of 2 rows of 2 numbers" in p.expected()


@pytest.mark.parametrize(
    "value, match",
    [
        ([1.0, 2.0, 3.0], r"body\.inertia = \[1\.0, 2\.0, 3\.0\]: expected a 2x2 matrix"),
        ([[1.0, 0.0], [0.0]], r"body\.inertia\[1\] = \[0\.0\]: expected a row of 2 numbers$"),
        ([[1.0, "a"], [0.0, 1.0]], r"body\.inertia\[0\]\[1\] = 'a': expected a number$"),
        ([[1.0, 0.0], [float("inf"), 1.0]], r"body\.inertia\[1\]\[0\] = inf: expected a finite number$"),
    ],
)
def test_matrix_file_values_get_one_line_errors(value, match):
    reg = Registry("body")
    reg.register(Body)
    with pytest.raises(FileProblem, match=r"^f\.toml: " + match):
        reg.check_table("body", {"inertia": value}, "body", fail)
    assert reg.check_table("body", {"inertia": [[1, 0], [0, 3]]}, "body", fail) == {"inertia": ((1.0, 0.0), (0.0, 3.0))}


def test_list_and_rows_parameters_take_any_length_and_check_each_entry():
    from dqhybrid.params import Param

    times = Param(name="times", kind="list")
    assert times.coerce([0, 1.5]) == (0.0, 1.5) and times.describe() == "list of reals"
    rows = Param(name="poses", kind="rows", size=2)
    assert rows.coerce([[1, 2], [3, 4], [5, 6]]) == ((1.0, 2.0), (3.0, 4.0), (5.0, 6.0))
    for bad in ([], [[1, 2, 3]], [[1, float("nan")]], "ab"):
        with pytest.raises(ValueError, match="Expected poses to be a non-empty list of rows of 2 numbers"):
            rows.coerce(bad)
    with pytest.raises(ValueError, match="Expected times to be a non-empty list of numbers"):
        times.coerce([[1.0]])
    seen = []

    def fail(key, value, expected):
        seen.append((key, expected))
        raise ValueError

    for value, want in (([], ("t", "a non-empty list of numbers")), ([1, True], ("t[1]", "a finite number"))):
        with pytest.raises(ValueError):
            times.check_file_value("t", value, fail)
        assert seen[-1] == want
    with pytest.raises(ValueError):
        rows.check_file_value("p", [[1, 2], [3]], fail)
    assert seen[-1] == ("p[1]", "a row of 2 numbers")
    with pytest.raises(ValueError, match="size > 0"):
        Param(name="x", kind="rows")
