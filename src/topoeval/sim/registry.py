"""Registries keyed by name: sensors and odometry noise models are looked up here, and the CLI's
choices and help come from here.

An entry is a frozen dataclass (its fields are the options) plus default overrides, so one class
can back several presets ("paper" and "white" are the same model with different defaults).
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

from ..errors import TopoevalError

T = TypeVar("T")


@dataclass(frozen=True)
class Entry(Generic[T]):
    name: str
    cls: type[T]
    defaults: dict[str, Any] = field(default_factory=dict)
    help: str = ""


class Registry(Generic[T]):
    """Name -> configurable class, with option validation and string parsing for the CLI."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, Entry[T]] = {}

    def register(self, name: str, *, help: str = "", **defaults: Any) -> Callable[[type[T]], type[T]]:
        """Class decorator: register `cls` under `name` (with option defaults)."""

        def deco(cls: type[T]) -> type[T]:
            self.add(name, cls, help=help, **defaults)
            return cls

        return deco

    def add(self, name: str, cls: type[T], *, help: str = "", **defaults: Any) -> None:
        if name in self._entries:
            raise TopoevalError(f"{self.kind} {name!r} is registered twice")
        unknown = set(defaults) - _field_names(cls)
        if unknown:
            raise TopoevalError(f"{self.kind} {name!r}: unknown default option(s) {sorted(unknown)}")
        doc = help or (cls.__doc__ or "").strip().split("\n")[0]
        self._entries[name] = Entry(name, cls, dict(defaults), doc)

    def names(self) -> list[str]:
        return list(self._entries)

    def entry(self, name: str) -> Entry[T]:
        try:
            return self._entries[name]
        except KeyError:
            raise TopoevalError(f"unknown {self.kind} {name!r} (choose from {', '.join(self._entries)})") from None

    def create(self, name: str, **options: Any) -> T:
        """An instance of the entry's class with its defaults, overridden by `options`."""
        entry = self.entry(name)
        unknown = set(options) - _field_names(entry.cls)
        if unknown:
            raise TopoevalError(
                f"{self.kind} {name!r} has no option(s) {', '.join(sorted(unknown))} "
                f"(options: {', '.join(sorted(_field_names(entry.cls)))})"
            )
        try:
            return entry.cls(**{**entry.defaults, **options})
        except (TypeError, ValueError) as err:
            raise TopoevalError(f"{self.kind} {name!r}: {err}") from None

    def options(self, name: str) -> dict[str, Any]:
        """The resolved default options of an entry."""
        return dataclasses.asdict(self.create(name))  # type: ignore[call-overload]

    def parse_options(self, name: str, items: list[str] | tuple[str, ...]) -> dict[str, Any]:
        """Parse 'key=value' strings into typed options, by the entry's dataclass field types."""
        entry = self.entry(name)
        hints = typing.get_type_hints(entry.cls)
        out: dict[str, Any] = {}
        for item in items:
            key, sep, text = item.partition("=")
            key = key.strip().replace("-", "_")
            if not sep or not key:
                raise TopoevalError(f"{self.kind} option {item!r}: expected KEY=VALUE")
            if key not in hints or key not in _field_names(entry.cls):
                raise TopoevalError(
                    f"{self.kind} {name!r} has no option {key!r} (options: {', '.join(sorted(_field_names(entry.cls)))})"
                )
            out[key] = _convert(text.strip(), hints[key], f"{self.kind} option {key}")
        return out


def _field_names(cls: type) -> set[str]:
    return {f.name for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]


def _convert(text: str, hint: Any, what: str) -> Any:
    origin = typing.get_origin(hint)
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        if text.lower() in ("none", "null", ""):
            return None
        return _convert(text, args[0], what)
    try:
        if hint is bool:
            if text.lower() in ("1", "true", "yes", "on"):
                return True
            if text.lower() in ("0", "false", "no", "off"):
                return False
            raise ValueError(text)
        if hint is int:
            return int(text)
        if hint is float:
            return float(text)
        if origin is tuple:
            parts = [p for p in text.replace(",", " ").split()]
            return tuple(float(p) for p in parts)
    except ValueError:
        raise TopoevalError(f"{what}: cannot read {text!r} as {getattr(hint, '__name__', hint)}") from None
    return text
