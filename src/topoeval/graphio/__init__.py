"""Reading and writing graphs in every supported format, chosen by name or detected by content.

Each format module defines one `GraphFormat` and is listed in `_MODULES`; `load_graph` never decides
by file name alone: JSON files are parsed once and offered to each JSON format's `matches`, other
files are sniffed from their first bytes.
"""

from __future__ import annotations

import importlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from .._io import read_bytes
from ..errors import FormatError, TopoevalError
from ..graph import TopoGraph
from .readers import detect_folder, read_head

_MODULES = ("native", "nodelink", "graphml", "hydra", "prism", "mp3d", "rosbag", "csvgraph")


@dataclass(frozen=True)
class GraphFormat:
    """One graph file format.

    kind "json": `matches(obj)` says whether a parsed JSON document is of this format and
    `from_json(obj, source)` converts it. kind "file": `sniff(head)` looks at the first bytes and
    `load(path)` reads the file itself (binary or streamed formats).
    """

    name: str
    description: str
    kind: str
    matches: Callable[[Any], bool] | None = None
    from_json: Callable[[Any, str], TopoGraph] | None = None
    sniff: Callable[[bytes], bool] | None = None
    load: Callable[..., TopoGraph] | None = None
    save: Callable[[TopoGraph, Path], None] | None = None


_REGISTRY: dict[str, GraphFormat] = {}


def register(fmt: GraphFormat) -> GraphFormat:
    _REGISTRY[fmt.name] = fmt
    return fmt


def formats() -> dict[str, GraphFormat]:
    """All registered formats by name (loading the format modules on first use)."""
    # every time, not only while the registry is empty: a format module imported on its own has
    # registered itself but not the others (importing a loaded module is a dictionary lookup)
    for mod in _MODULES:
        importlib.import_module(f"{__name__}.{mod}")
    return dict(_REGISTRY)


def _format(name: str) -> GraphFormat:
    fmts = formats()
    if name not in fmts:
        raise TopoevalError(f"unknown graph format {name!r}; known: {', '.join(sorted(fmts))}")
    return fmts[name]


def _parse_json(path: Path, data: bytes) -> Any:
    try:
        return json.loads(data)
    except json.JSONDecodeError as err:
        raise FormatError(f"{path}: malformed JSON at line {err.lineno} column {err.colno}: {err.msg}") from None
    except (UnicodeDecodeError, RecursionError) as err:
        raise FormatError(f"{path}: not a JSON text ({type(err).__name__})") from None
    except ValueError as err:  # an integer longer than Python converts (sys.get_int_max_str_digits)
        raise FormatError(f"{path}: malformed JSON: a number is too long ({str(err).split(';')[0]})") from None


# what a reader may raise on content it did not expect; each becomes a one-line FormatError naming the file
_READER_ERRORS = (KeyError, TypeError, ValueError, IndexError, AttributeError, OverflowError)


def detect_format(path: str | os.PathLike) -> str:
    """Name of the format of the graph file at `path`, judged by its content."""
    path = Path(path)
    head = read_head(path, 65536, "graph file") if path.is_file() else b""  # never the whole of a large file
    if not path.exists():
        raise TopoevalError(f"{path}: graph file not found")
    if path.is_dir():
        return detect_folder(path)  # a ROS 2 bag, a PRISM-TopoMap map folder
    fmts = formats()
    for fmt in fmts.values():
        if fmt.kind == "file" and fmt.sniff is not None and fmt.sniff(head):
            return fmt.name
    if head.lstrip()[:1] in (b"{", b"["):
        obj = _parse_json(path, read_bytes(path, "graph file"))
        for fmt in fmts.values():
            try:
                if fmt.kind == "json" and fmt.matches is not None and fmt.matches(obj):
                    return fmt.name
            except _READER_ERRORS as err:
                raise FormatError(f"{path}: malformed {fmt.name} graph ({type(err).__name__}: {err})") from None
        raise FormatError(f"{path}: JSON of no known graph format (known: {', '.join(sorted(fmts))})")
    raise FormatError(f"{path}: not a graph file of any known format (known: {', '.join(sorted(fmts))})")


def load_graph(path: str | os.PathLike, format: str | None = None, **options: Any) -> TopoGraph:
    """Read a graph file; `format=None` detects it from the content. Options go to the format's reader."""
    path = Path(path)
    if not path.exists():
        raise TopoevalError(f"{path}: graph file not found")
    if format is None:
        format = detect_format(path)
    fmt = _format(format)
    if options:
        from .readers import reader_info

        allowed = reader_info(fmt.name).options
        unknown = sorted(set(options) - set(allowed))
        if unknown:
            raise TopoevalError(f"graph format {fmt.name!r} takes no option {unknown[0]!r} "
                                f"(options: {', '.join(allowed) or 'none'})")
    try:
        if fmt.kind == "json":
            obj = _parse_json(path, read_bytes(path, "graph file"))
            if not fmt.matches(obj):  # type: ignore[misc]
                raise FormatError(f"{path}: not a {fmt.name} graph ({fmt.description})")
            return fmt.from_json(obj, str(path), **options)  # type: ignore[misc,call-arg]
        return fmt.load(path, **options)  # type: ignore[misc]
    except TopoevalError:
        raise
    except _READER_ERRORS as err:
        raise FormatError(f"{path}: malformed {fmt.name} graph ({type(err).__name__}: {_short(err)})") from None


def _short(err: BaseException) -> str:
    text = " ".join(str(err).split())
    return text if len(text) <= 200 else text[:197] + "..."


def save_graph(graph: TopoGraph, path: str | os.PathLike, format: str = "topoeval") -> Path:
    """Write `graph` to `path` in a writable format (atomically)."""
    fmt = _format(format)
    if fmt.save is None:
        writable = sorted(n for n, f in formats().items() if f.save is not None)
        raise TopoevalError(f"graph format {format!r} is read-only; writable: {', '.join(writable)}")
    path = Path(path)
    fmt.save(graph, path)
    return path


__all__ = ["GraphFormat", "register", "formats", "detect_format", "load_graph", "save_graph"]
