"""Typed benchmark results to and from their JSON form.

The benchmarks' results are dataclasses; :func:`to_json_dict` turns one into the plain dict its
``results.json`` holds (fields in declaration order, nested dataclasses, mappings and sequences
converted, tuples written as lists) and :func:`from_json_dict` reads that dict back into the
dataclass, checking every field against its type hint. A field declared with
:func:`optional_field` is left out of the JSON while it is ``None`` (a count a category has only
on some tasks); every other field is always written, ``None`` as ``null``. A field marked
:func:`not_in_json` (arrays kept for the figures) is never written, and defaults when read; one
made by :func:`json_key` stands in the JSON under another name (one no identifier can be).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar, Union

__all__ = ["optional_field", "not_in_json", "json_key", "to_json_dict", "from_json_dict"]

T = TypeVar("T")

_OMIT_NONE = "omit_if_none"
_NOT_IN_JSON = "not_in_json"
_JSON_NAME = "json_name"


def optional_field(default: Any = None) -> Any:
    """A dataclass field left out of the JSON while it is ``None``."""
    return dataclasses.field(default=default, metadata={_OMIT_NONE: True})


def not_in_json(default: Any = None, default_factory: Any = dataclasses.MISSING) -> Any:
    """A dataclass field never written to the JSON (read back as its default: ``default``, or
    ``default_factory()`` where one is given)."""
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata={_NOT_IN_JSON: True})
    return dataclasses.field(default=default, metadata={_NOT_IN_JSON: True})


def json_key(name: str) -> Any:
    """A (required) dataclass field written to and read from the JSON key ``name``."""
    return dataclasses.field(metadata={_JSON_NAME: name})


def _key(f: dataclasses.Field) -> str:
    return f.metadata.get(_JSON_NAME, f.name)


def to_json_dict(obj: Any) -> Any:
    """``obj`` as JSON-able plain data: a dataclass as a dict of its fields, recursively."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out = {}
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if f.metadata.get(_NOT_IN_JSON) or (value is None and f.metadata.get(_OMIT_NONE)):
                continue
            out[_key(f)] = to_json_dict(value)
        return out
    if isinstance(obj, Mapping):
        return {k: to_json_dict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_json_dict(v) for v in obj]
    return obj


def from_json_dict(cls: type[T], data: Mapping[str, Any], where: str = "") -> T:
    """Read the dataclass ``cls`` from its JSON dict; a missing, unknown or mistyped field raises
    ``ValueError`` naming it by its path (``policies.reference.categories.nominal.runs``)."""
    if not isinstance(data, Mapping):
        raise ValueError(f"{where or cls.__name__}: expected an object, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {_key(f): f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ValueError(f"{where or cls.__name__}: unknown field(s) {', '.join(unknown)}")
    kwargs = {}
    for key, f in fields.items():
        path = f"{where}.{key}" if where else key
        if key not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ValueError(f"{path}: missing")
            continue
        kwargs[f.name] = _read(hints[f.name], data[key], path)
    return cls(**kwargs)


def _read(hint: Any, value: Any, path: str) -> Any:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in (a for a in args if a is not type(None)):
            try:
                return _read(arg, value, path)
            except ValueError as exc:
                errors.append(str(exc))
        raise ValueError(errors[0] if len(errors) == 1 else f"{path}: {value!r} fits none of {hint}")
    if dataclasses.is_dataclass(hint):
        return from_json_dict(hint, value, path)
    if origin in (dict, Mapping) or hint is dict:
        if not isinstance(value, Mapping):
            raise ValueError(f"{path}: expected an object, got {type(value).__name__}")
        vt = args[1] if args else Any
        return {k: _read(vt, v, f"{path}.{k}") for k, v in value.items()}
    if origin in (list, tuple) or hint in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"{path}: expected a list, got {type(value).__name__}")
        vt = args[0] if args else Any
        items = [_read(vt, v, f"{path}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if (origin or hint) is tuple else items
    if hint is Any:
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{path}: expected a number, got {value!r}")
        return value
    if hint in (int, str, bool):
        if not isinstance(value, hint) or (hint is int and isinstance(value, bool)):
            raise ValueError(f"{path}: expected {hint.__name__}, got {value!r}")
        return value
    return value
