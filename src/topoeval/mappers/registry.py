"""The mapper registry: built-in mappers register with a decorator; a user's own mapper is found by
a dotted path ("package.module:ClassName") or through the Python entry point group
"topoeval.mappers" (name = the mapper's registry key, value = "package.module:ClassName").
"""

from __future__ import annotations

import dataclasses
import importlib
from importlib.metadata import entry_points
from typing import Any

from .base import Mapper, MapperError

ENTRY_POINT_GROUP = "topoeval.mappers"

_MAPPERS: dict[str, type[Mapper]] = {}


def register_mapper(cls: type[Mapper]) -> type[Mapper]:
    """Class decorator: add a Mapper subclass to the registry under its `name`."""
    _check_class(cls, cls.__name__)
    if cls.name in _MAPPERS and _MAPPERS[cls.name] is not cls:
        raise MapperError(f"mapper {cls.name!r} is registered twice")
    _MAPPERS[cls.name] = cls
    return cls


def _check_class(cls: Any, where: str) -> None:
    if not (isinstance(cls, type) and issubclass(cls, Mapper)):
        raise MapperError(f"{where} is not a topoeval.mappers.Mapper subclass")
    if not cls.name or not isinstance(cls.name, str):
        raise MapperError(f"{where}: a mapper needs a non-empty `name`")
    if not dataclasses.is_dataclass(cls.Params):
        raise MapperError(f"{where}: `Params` must be a dataclass")


def _entry_points() -> dict[str, Any]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def _load_entry_point(ep: Any) -> type[Mapper]:
    try:
        cls = ep.load()
    except Exception as err:  # any import failure of a plugin is reported the same way
        raise MapperError(f"mapper {ep.name!r} (entry point {ep.value}) cannot be loaded: {err}") from err
    _check_class(cls, f"entry point {ep.name!r} ({ep.value})")
    return cls


def _load_dotted(path: str) -> type[Mapper]:
    module_name, _, attr = path.partition(":")
    if not module_name or not attr:
        raise MapperError(f"mapper path {path!r} must look like package.module:ClassName")
    try:
        module = importlib.import_module(module_name)
    except ImportError as err:
        raise MapperError(f"mapper {path!r}: cannot import {module_name!r} ({err})") from err
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise MapperError(f"mapper {path!r}: {module_name!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    _check_class(obj, f"mapper {path!r}")
    return obj


def mapper_class(name: str) -> type[Mapper]:
    """The Mapper subclass for a registered name, an entry point name or a dotted path."""
    if name in _MAPPERS:
        return _MAPPERS[name]
    if ":" in name:
        return _load_dotted(name)
    eps = _entry_points()
    if name in eps:
        return _load_entry_point(eps[name])
    valid = sorted(set(_MAPPERS) | set(eps))
    raise MapperError(f"unknown mapper {name!r} (choose from {', '.join(valid)}, "
                      "or give a Mapper subclass as package.module:ClassName)")


def get_mapper(name: str, **params: Any) -> Mapper:
    """A new mapper `name` (registered, entry point, or "package.module:ClassName") with `params`."""
    return mapper_class(name)(**params)


def list_mappers() -> list[tuple[str, str]]:
    """(name, description) of the built-in mappers, in registration order, then the entry points."""
    out = [(n, c.description) for n, c in _MAPPERS.items()]
    for n, ep in sorted(_entry_points().items()):
        if n in _MAPPERS:
            continue
        try:
            out.append((n, _load_entry_point(ep).description))
        except MapperError as err:
            out.append((n, f"(cannot be loaded: {err})"))
    return out
