"""The YAML-to-dataclass converter of the experiment schema: a mapping read from YAML
becomes the frozen dataclasses of :mod:`gustrun.schema.spec`, every value checked against its
field's annotation. Each problem is reported through ``err(where, message)`` with the field's
path (``algorithms[1].settings``, ``seeds[2]``), so that a file's errors are listed all at
once, a line each.
"""
from __future__ import annotations

import dataclasses
import difflib
import typing
from typing import Literal

from gustrun.schema.spec import file_fields


def describe(tp) -> str:
    """What a value of annotation ``tp`` is, in words (for errors)."""
    origin = typing.get_origin(tp)
    if tp is int:
        return "an integer"
    if tp is float:
        return "a number"
    if tp is bool:
        return "true or false"
    if tp is str:
        return "a string"
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin is typing.Union:
        inner = [a for a in typing.get_args(tp) if a is not type(None)]
        return describe(inner[0]) + " or null"
    if origin is list:
        (inner,) = typing.get_args(tp)
        return f"a list of {describe(inner).replace('an ', '').replace('a ', '')}s"
    if origin is dict:
        return "a mapping"
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    return str(tp)


def convert(value, tp, where: str, err):
    """Check ``value`` against annotation ``tp``; return it (dataclasses built)."""
    origin = typing.get_origin(tp)
    if origin is typing.Union:
        if value is None:
            return None
        inner = [a for a in typing.get_args(tp) if a is not type(None)]
        return convert(value, inner[0], where, err)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            err(where, f"expected a mapping of {sorted(f.name for f in dataclasses.fields(tp))}, "
                       f"got {value!r}")
            return tp()
        return build(tp, value, where, err)
    ok = True
    if tp is bool:
        ok = isinstance(value, bool)
    elif tp is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif tp is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        value = float(value) if ok else value
    elif tp is str:
        ok = isinstance(value, str)
    elif origin is Literal:
        ok = value in typing.get_args(tp)
    elif origin is list:
        if not isinstance(value, list):
            ok = False
        else:
            (inner,) = typing.get_args(tp)
            return [convert(v, inner, f"{where}[{i}]", err) for i, v in enumerate(value)]
    elif origin is dict:
        ok = isinstance(value, dict)
        if ok:
            for k in value:
                if not isinstance(k, str):
                    err(where, f"keys must be strings, got {k!r}")
            value = dict(value)
    if not ok:
        err(where, f"expected {describe(tp)}, got {value!r}")
    return value


def build(cls, data: dict, prefix: str, err):
    """``cls(**data)`` with every field of ``data`` converted by its annotation; unknown keys
    and bad values reported to ``err(where, message)`` (where = ``prefix.field``)."""
    hints = typing.get_type_hints(cls)
    names = file_fields(cls)
    for key in data:
        if key not in names:
            where = f"{prefix}.{key}" if prefix else str(key)
            close = difflib.get_close_matches(str(key), names, n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            err(where, f"unknown field; {hint}allowed here: {', '.join(names)}")
    kwargs = {}
    for name in names:
        if name in data:
            where = f"{prefix}.{name}" if prefix else name
            kwargs[name] = convert(data[name], hints[name], where, err)
    return cls(**kwargs)
