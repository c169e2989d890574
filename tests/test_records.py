"""Typed results to JSON and back (pendubot_gym.benchmarks.records)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
import pytest

from pendubot_gym.benchmarks.records import from_json_dict, json_key, not_in_json, optional_field, to_json_dict


@dataclass(frozen=True)
class Inner:
    n: int
    x: float
    flag: bool | None = optional_field()


@dataclass
class Outer:
    name: str
    inner: dict[str, Inner]
    rows: list[Inner]
    tags: tuple[str, ...]
    maybe: float | None
    anything: dict
    dashed: int = json_key("dashed-name")
    arrays: dict = not_in_json(default_factory=dict)
    extra: list[int] = field(default_factory=list)


def _outer() -> Outer:
    return Outer(name="a", inner={"k": Inner(1, 0.5, True)}, rows=[Inner(2, 1.0)], tags=("s", "t"), maybe=None,
                 anything={"z": [1, 2]}, dashed=3, arrays={"big": np.zeros(3)})


def test_to_json_dict_keeps_field_order_and_leaves_out_what_it_should():
    d = to_json_dict(_outer())
    assert list(d) == ["name", "inner", "rows", "tags", "maybe", "anything", "dashed-name", "extra"]  # no arrays
    assert d["inner"] == {"k": {"n": 1, "x": 0.5, "flag": True}}
    assert d["rows"] == [{"n": 2, "x": 1.0}]  # an optional None left out
    assert d["tags"] == ["s", "t"] and d["maybe"] is None  # a plain None written as null
    json.dumps(d)


def test_from_json_dict_reads_back_the_same():
    obj = _outer()
    back = from_json_dict(Outer, json.loads(json.dumps(to_json_dict(obj))))
    assert back.tags == ("s", "t") and isinstance(back.inner["k"], Inner) and back.rows[0].flag is None
    assert back.arrays == {}  # not in the JSON: its default
    assert back.dashed == 3
    assert to_json_dict(back) == to_json_dict(obj)


@pytest.mark.parametrize(("change", "message"), [
    (lambda d: d.pop("name"), r"^name: missing"),
    (lambda d: d.pop("dashed-name"), r"^dashed-name: missing"),
    (lambda d: d["inner"]["k"].update(n=1.5), r"^inner\.k\.n: expected int, got 1\.5"),
    (lambda d: d["inner"]["k"].update(n=True), r"^inner\.k\.n: expected int, got True"),
    (lambda d: d["rows"][0].update(x="1"), r"^rows\[0\]\.x: expected a number, got '1'"),
    (lambda d: d["rows"][0].update(x=False), r"^rows\[0\]\.x: expected a number"),
    (lambda d: d.update(rows={}), r"^rows: expected a list, got dict"),
    (lambda d: d.update(inner=[]), r"^inner: expected an object, got list"),
    (lambda d: d.update(surprise=1), r"unknown field\(s\) surprise"),
    (lambda d: d["rows"][0].update(flag="yes"), r"^rows\[0\]\.flag: expected bool, got 'yes'"),
])
def test_a_bad_field_is_named_by_its_path(change, message):
    d = json.loads(json.dumps(to_json_dict(_outer())))
    change(d)
    with pytest.raises(ValueError, match=message):
        from_json_dict(Outer, d)
