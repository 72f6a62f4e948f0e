"""One config system for every stage: typed frozen dataclasses, dotted overrides, JSON round trip.

``apply_overrides(cfg, ["a.b=1"])`` parses each value by the field's type (bool: true/false/1/0/yes/no;
tuples: comma-separated) and raises ValueError naming the key and listing the valid ones; typed
values (``{"a.b": 1}``) are checked against the field's type instead of parsed.
``parse_cli_overrides(argv)`` reads ``--config.a.b=VALUE`` arguments for every stage's CLI.
"""
from __future__ import annotations

import dataclasses
import typing
from typing import Any


def _hints(cls) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _parse_value(text: str, typ, key: str):
    origin = typing.get_origin(typ)
    try:
        if typ is bool:
            low = text.strip().lower()
            if low not in ("true", "false", "1", "0", "yes", "no"):
                raise ValueError(text)
            return low in ("true", "1", "yes")
        if typ in (int, float, str):
            return typ(text)
        if origin is tuple:
            (elem, *rest) = typing.get_args(typ)
            items = [t for t in text.replace("(", "").replace(")", "").split(",") if t.strip()]
            return tuple(_parse_value(t.strip(), elem, key) for t in items)
    except ValueError:
        raise ValueError(f"config key {key!r}: cannot read {text!r} as {typ}") from None
    raise ValueError(f"config key {key!r}: unsupported type {typ}")


def _check_value(val, typ, key: str):
    """A typed override value checked against the field's type (an int is a valid float)."""
    origin = typing.get_origin(typ)
    if origin is tuple and isinstance(val, (list, tuple)):
        (elem, *_) = typing.get_args(typ)
        return tuple(_check_value(v, elem, key) for v in val)
    if typ is float and isinstance(val, (int, float)) and not isinstance(val, bool):
        return float(val)
    if typ in (int, bool) and type(val) is typ:
        return val
    raise ValueError(f"config key {key!r}: {val!r} is not a {typ}")


def apply_overrides(cfg, overrides: dict[str, str] | list[str]):
    """Return ``cfg`` with dotted overrides applied: ``{"encoder.k": "16"}`` or ``["steps=10"]``.

    String values are parsed by the field's type (bool: true/false; tuples: comma-separated);
    other values must already have it (``{"encoder.k": 16}``). An unknown key raises ValueError
    listing the valid keys.
    """
    if isinstance(overrides, (list, tuple)):
        pairs = {}
        for item in overrides:
            key, sep, val = item.partition("=")
            if not sep:
                raise ValueError(f"override {item!r} is not of the form key=value")
            pairs[key] = val
        overrides = pairs
    for key, value in overrides.items():
        cfg = _set(cfg, key.split("."), value, key)
    return cfg


def _set(cfg, path: list[str], value, full: str):
    names = [f.name for f in dataclasses.fields(cfg)]
    if path[0] not in names:
        raise ValueError(f"unknown config key {full!r}; valid keys: {sorted(_flat_keys(cfg))}")
    typ = _hints(type(cfg))[path[0]]
    cur = getattr(cfg, path[0])
    if dataclasses.is_dataclass(cur):
        if len(path) == 1:
            raise ValueError(f"config key {full!r} is a group; set one of its fields "
                             f"({', '.join(f'{full}.{f.name}' for f in dataclasses.fields(cur))})")
        return dataclasses.replace(cfg, **{path[0]: _set(cur, path[1:], value, full)})
    if len(path) > 1:
        raise ValueError(f"unknown config key {full!r}; valid keys: {sorted(_flat_keys(cfg))}")
    parsed = _parse_value(value, typ, full) if isinstance(value, str) else _check_value(value, typ, full)
    return dataclasses.replace(cfg, **{path[0]: parsed})


def _flat_keys(cfg, prefix: str = "") -> list[str]:
    out = []
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        out += _flat_keys(v, f"{prefix}{f.name}.") if dataclasses.is_dataclass(v) else [prefix + f.name]
    return out


def config_to_dict(cfg) -> dict:
    """Nested plain dict (JSON-ready) of a config dataclass."""
    return dataclasses.asdict(cfg)


def config_from_dict(d: dict, cls):
    """Inverse of :func:`config_to_dict`; unknown keys raise ValueError."""
    hints, kwargs = _hints(cls), {}
    for key, val in d.items():
        if key not in hints:
            raise ValueError(f"unknown key {key!r} in saved {cls.__name__}; valid: {sorted(hints)}")
        typ = hints[key]
        if dataclasses.is_dataclass(typ):
            val = config_from_dict(val, typ)
        elif typing.get_origin(typ) is tuple:
            val = tuple(val)
        kwargs[key] = val
    return cls(**kwargs)


def parse_cli_overrides(rest: list[str]) -> dict[str, str]:
    """``["--config.a.b=1", ...]`` -> ``{"a.b": "1"}``; anything else raises ValueError."""
    out = {}
    for item in rest:
        if not item.startswith("--config."):
            raise ValueError(f"unrecognised argument {item!r} (config overrides are --config.KEY=VALUE)")
        key, sep, val = item[len("--config."):].partition("=")
        if not sep:
            raise ValueError(f"{item!r}: write --config.{key}=VALUE")
        out[key] = val
    return out


def validate_positive(cfg, names: tuple[str, ...]) -> None:
    """Raise ValueError unless each named field of ``cfg`` (dotted path allowed) is > 0."""
    for name in names:
        v = cfg
        for part in name.split("."):
            v = getattr(v, part)
        if not v > 0:
            raise ValueError(f"config {name} must be > 0, got {v!r}")
