"""JSON-safe values of saved states: tagged metadata, float arrays with NaN, joint limits.

The encoding behind :meth:`fauna_nb.model.Skeleton.to_state` and the JSON documents
of :mod:`fauna_nb.io.json_format` (layouts and the tag rules are described there):
tuples, numeric arrays and non-finite floats are tagged so they come back as they
went in; joint limits are saved as ``{"class": "module.Class", "data": ...}`` and
restored only from classes in ``fauna_nb`` or passed explicitly.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping

import numpy as np

__all__ = [
    "TAGS",
    "array_to_list",
    "decode",
    "encode",
    "float_array",
    "limits_from_dict",
    "limits_to_dict",
    "require",
    "scalar",
    "string",
]

#: Keys that mark tagged values; metadata may not use them.
TAGS = ("__tuple__", "__ndarray__", "__float__")


def require(d: Mapping, key: str, what: str):
    """``d[key]``; a ValueError naming ``what`` when the key is missing."""
    if key not in d:
        raise ValueError(f"{what}: missing key {key!r}")
    return d[key]


def _float_tag(v: float):
    if math.isfinite(v):
        return v
    return {"__float__": "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")}


def array_to_list(a: np.ndarray, what: str):
    """Nested lists of ``a``; float NaN -> None, infinities refused (ValueError naming ``what``)."""
    if a.dtype.kind == "f":
        if np.any(np.isinf(a)):
            raise ValueError(f"{what} contains infinite values; JSON cannot store them")
        obj = a.astype(np.float64).astype(object)
        obj[np.isnan(a)] = None
        return obj.tolist()
    return a.tolist()


def encode(value, where: str):
    """Metadata value -> JSON-compatible value (tagged where needed)."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)) and not isinstance(value, np.bool_):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        return _float_tag(float(value))
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biuf":
            raise TypeError(
                f"{where}: only numeric or boolean arrays can be saved, got {value.dtype}"
            )
        return {
            "__ndarray__": array_to_list(value, where),
            "dtype": value.dtype.str,
            "shape": list(value.shape),
        }
    if isinstance(value, tuple):
        return {"__tuple__": [encode(v, f"{where}[{k}]") for k, v in enumerate(value)]}
    if isinstance(value, list):
        return [encode(v, f"{where}[{k}]") for k, v in enumerate(value)]
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"{where}: dict keys must be strings, got {k!r}")
            if k in TAGS:
                raise ValueError(f"{where}: the key {k!r} is reserved by the JSON format")
            out[k] = encode(v, f"{where}[{k!r}]")
        return out
    raise TypeError(f"{where}: cannot save a {type(value).__name__} to JSON")


def decode(value):
    """Inverse of :func:`encode`: tagged tuples, arrays and non-finite floats come back."""
    if isinstance(value, list):
        return [decode(v) for v in value]
    if isinstance(value, dict):
        if "__tuple__" in value:
            return tuple(decode(v) for v in value["__tuple__"])
        if "__float__" in value:
            return float(value["__float__"])
        if "__ndarray__" in value:
            dtype = np.dtype(value["dtype"])
            data = value["__ndarray__"]
            if dtype.kind == "f":
                a = np.array(data, dtype=object)
                a = np.where(a == None, np.nan, a).astype(dtype)  # noqa: E711
            else:
                a = np.array(data, dtype=dtype)
            return a.reshape(value["shape"])
        return {k: decode(v) for k, v in value.items()}
    return value


def float_array(value, shape: tuple, what: str) -> np.ndarray:
    """``value`` as a float array of exactly ``shape``; a ValueError naming ``what``."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be numbers (nested lists), got {value!r:.80}") from None
    if a.shape != shape:
        raise ValueError(f"{what} must have shape {shape}, got {a.shape}")
    return a


def scalar(value, what: str) -> float:
    """A JSON number (not a bool) as float; a ValueError naming ``what``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{what} must be a number, got {value!r}")
    return float(value)


def string(value, what: str) -> str:
    """``value`` if it is a str; a ValueError naming ``what``."""
    if not isinstance(value, str):
        raise ValueError(f"{what} must be a string, got {value!r}")
    return value




def limits_to_dict(limits, seg_name: str):
    """Joint limits -> ``{"class": "module.Class", "data": ...}`` (None stays None)."""
    if limits is None:
        return None
    to_dict = getattr(limits, "to_dict", None)
    if not callable(to_dict):
        raise TypeError(
            f"segment {seg_name!r}: limits of type {type(limits).__name__} have no to_dict(); "
            "they cannot be saved to JSON"
        )
    cls = type(limits)
    return {
        "class": f"{cls.__module__}.{cls.__qualname__}",
        "data": encode(to_dict(), f"segment {seg_name!r} limits"),
    }


def limits_from_dict(d, seg_name: str, limit_classes):
    """Inverse of :func:`limits_to_dict`; only fauna_nb classes or ``limit_classes`` are used."""
    if d is None:
        return None
    if not isinstance(d, Mapping) or "class" not in d or "data" not in d:
        raise ValueError(
            f"segment {seg_name!r}: limits must be null or {{'class', 'data'}}, got {d!r}"
        )
    qual = d["class"]
    cls = None
    if limit_classes and qual in limit_classes:
        cls = limit_classes[qual]
    elif limit_classes and qual.rsplit(".", 1)[-1] in limit_classes:
        cls = limit_classes[qual.rsplit(".", 1)[-1]]
    else:
        module, _, name = qual.rpartition(".")
        if not (module == "fauna_nb" or module.startswith("fauna_nb.")):
            raise ValueError(
                f"segment {seg_name!r}: limits class {qual!r} is not part of fauna_nb; pass it in "
                "limit_classes to load it"
            )
        try:
            cls = getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError):
            raise ValueError(f"segment {seg_name!r}: limits class {qual!r} not found") from None
    from_dict = getattr(cls, "from_dict", None)
    if not callable(from_dict):
        raise ValueError(f"segment {seg_name!r}: limits class {qual!r} has no from_dict()")
    return from_dict(decode(d["data"]))
