"""Frozen records to JSON-ready data and back, driven by their type annotations.

:func:`record_data` writes a dataclass as a dict of its fields (numpy arrays as nested lists,
non-finite floats as the strings ``"nan"``, ``"inf"``, ``"-inf"``, arrays annotated
:class:`Float32Field` as base64 of little-endian float32); :func:`record_from_data` rebuilds it
from the annotations: arrays come back as arrays, tuples as tuples, records as records. Both
refuse unknown and missing keys, naming them.
"""

from __future__ import annotations

import base64
import dataclasses
import types
import typing
from typing import Annotated, Any, Union

import numpy as np

from ._checks import GraspoptError
from ._files import json_ready

__all__ = ["Float32Field", "record_data", "record_from_data", "encode_value", "decode_value", "as_float"]

#: The annotation of an array written compactly: base64 of little-endian float32 with its shape.
Float32Field = Annotated[np.ndarray, "float32 base64"]


def _is_float32(annotation: object) -> bool:
    return typing.get_origin(annotation) is Annotated and "float32 base64" in getattr(annotation, "__metadata__", ())

_NON_FINITE = {"nan": float("nan"), "inf": float("inf"), "-inf": float("-inf"),
               "NaN": float("nan"), "Infinity": float("inf"), "-Infinity": float("-inf")}


def as_float(value: object) -> float:
    """A JSON number, or one of the strings written for NaN and the infinities, as a float.

    Examples
    --------
    >>> as_float("inf"), as_float(2)
    (inf, 2.0)
    """
    if isinstance(value, str):
        if value not in _NON_FINITE:
            raise GraspoptError(f"expected a number, got {value!r}")
        return _NON_FINITE[value]
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise GraspoptError(f"expected a number, got {value!r}")
    return float(value)


def encode_value(value: object, annotation: object = Any) -> object:
    """``value`` as JSON-ready data, written as its annotation says (records, arrays, float32 fields)."""
    if _is_float32(annotation) and value is not None:
        array = np.ascontiguousarray(value, dtype="<f4")
        return {"shape": list(array.shape), "float32_base64": base64.b64encode(array.tobytes()).decode("ascii")}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return record_data(value)
    if isinstance(value, (tuple, list)):
        item = _item_annotation(annotation)
        return [encode_value(v, item) for v in value]
    if isinstance(value, dict):
        return {str(k): encode_value(v, Any) for k, v in value.items()}
    return json_ready(value)


def record_data(record: object) -> dict:
    """The fields of a dataclass record as JSON-ready data (see the module docstring).

    Examples
    --------
    >>> import dataclasses
    >>> @dataclasses.dataclass(frozen=True)
    ... class Point:
    ...     xyz: np.ndarray
    ...     label: str | None = None
    >>> record_data(Point(np.array([1.0, np.inf, 0.0])))
    {'xyz': [1.0, 'inf', 0.0], 'label': None}
    """
    hints = typing.get_type_hints(type(record), include_extras=True)
    return {f.name: encode_value(getattr(record, f.name), hints[f.name])
            for f in dataclasses.fields(record) if f.metadata.get("serialise", True)}  # type: ignore[arg-type]


def _item_annotation(annotation: object) -> object:
    args = typing.get_args(annotation)
    if typing.get_origin(annotation) is tuple and args:
        return args[0]
    return Any


def _optional(annotation: object) -> tuple[object, bool]:
    origin = typing.get_origin(annotation)
    if origin is Union or origin is types.UnionType:
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return (args[0] if len(args) == 1 else Any), True
    return annotation, False


def decode_value(value: object, annotation: object, where: str) -> object:
    """``value`` read back as ``annotation`` says; ``where`` names it in errors."""
    annotation, optional = _optional(annotation)
    if value is None:
        if optional or annotation is Any:
            return None
        raise GraspoptError(f"{where}: null where a value is required")
    if _is_float32(annotation):
        if not isinstance(value, dict) or set(value) != {"shape", "float32_base64"}:
            raise GraspoptError(f"{where}: expected {{'shape', 'float32_base64'}}")
        raw = base64.b64decode(value["float32_base64"].encode("ascii"), validate=True)
        return np.frombuffer(raw, dtype="<f4").reshape([int(s) for s in value["shape"]]).astype(np.float32)
    if annotation is np.ndarray:
        return np.array(_floats(value), dtype=float)
    if isinstance(annotation, type) and dataclasses.is_dataclass(annotation):
        return record_from_data(annotation, value, where)
    origin = typing.get_origin(annotation)
    if annotation is tuple:
        if not isinstance(value, list):
            raise GraspoptError(f"{where}: expected a list, got {type(value).__name__}")
        return tuple(value)
    if origin is tuple:
        if not isinstance(value, list):
            raise GraspoptError(f"{where}: expected a list, got {type(value).__name__}")
        item = _item_annotation(annotation)
        return tuple(decode_value(v, item, f"{where}[{i}]") for i, v in enumerate(value))
    if origin is dict or annotation is dict:
        if not isinstance(value, dict):
            raise GraspoptError(f"{where}: expected an object, got {type(value).__name__}")
        args = typing.get_args(annotation)
        item = args[1] if len(args) == 2 else Any
        return {k: decode_value(v, item, f"{where}.{k}") for k, v in value.items()}
    if annotation is float:
        return as_float(value)
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise GraspoptError(f"{where}: expected an integer, got {value!r}")
        return value
    if annotation is bool:
        if not isinstance(value, bool):
            raise GraspoptError(f"{where}: expected true or false, got {value!r}")
        return value
    if annotation is str:
        if not isinstance(value, str):
            raise GraspoptError(f"{where}: expected a string, got {value!r}")
        return value
    return _floats(value) if isinstance(value, str) and value in _NON_FINITE else value


def _floats(value: object) -> object:
    if isinstance(value, list):
        return [_floats(v) for v in value]
    return as_float(value) if value is not None else float("nan")


def record_from_data(cls: type, data: object, where: str = "record") -> Any:
    """A record of type ``cls`` from :func:`record_data` output.

    Raises
    ------
    GraspoptError
        A missing or unknown key, or a value of the wrong type, named with its path.

    Examples
    --------
    >>> import dataclasses
    >>> @dataclasses.dataclass(frozen=True)
    ... class Point:
    ...     xyz: np.ndarray
    >>> record_from_data(Point, {"xyz": [1, "nan"]}).xyz
    array([ 1., nan])
    """
    if not isinstance(data, dict):
        raise GraspoptError(f"{where}: expected an object, got {type(data).__name__}")
    hints = typing.get_type_hints(cls, include_extras=True)
    stored = [f for f in dataclasses.fields(cls) if f.metadata.get("serialise", True)]
    unknown = sorted(set(data) - {f.name for f in stored})
    if unknown:
        raise GraspoptError(f"{where}: unknown key(s) {unknown}")
    values = {}
    for f in stored:
        if f.name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise GraspoptError(f"{where}: missing {f.name!r}")
            continue
        values[f.name] = decode_value(data[f.name], hints[f.name], f"{where}.{f.name}")
    return cls(**values)
