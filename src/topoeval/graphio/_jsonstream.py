"""Reading large JSON documents piece by piece, so memory follows the largest item, not the file.

Graph files of real systems can be hundreds of megabytes (a Hydra scene graph with its mesh); the
readers here decode one array item or one top-level member at a time with the standard library's
decoder, and skip members they do not need without building them.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any, Callable, TextIO

from .._io import open_input
from ..errors import FormatError

_CHUNK = 1 << 20
_NOT_BLANK = re.compile(r"[^ \t\n\r]")
_DECODER = json.JSONDecoder()
# a decode error this close to the end of the buffer may only mean the value goes on in the file
_NEAR_END = 32
_NUMBER_TAIL = re.compile(r"[0-9.eE+\-]*")
_FLAT_RUN = re.compile(r'[^\[\]{}"]*(?:(?:\[[^\[\]{}"]*\]|\{[^\[\]{}"]*\})[^\[\]{}"]*)*')
_STRING_BODY = re.compile(r'(?:[^"\\]|\\.)*"', re.DOTALL)


class _Cursor:
    """A window onto a text file: the unread part of the current chunk, refilled on demand."""

    def __init__(self, fh: TextIO, source: str) -> None:
        self.fh = fh
        self.source = source
        self.buf = ""
        self.pos = 0
        self.consumed = 0  # characters dropped from the front of the buffer so far
        self.eof = False

    # --- buffer ---------------------------------------------------------------------------
    def _more(self, keep_from: int | None = None) -> bool:
        """Append the next chunk (at least as large as what is kept, so re-decoding stays linear)."""
        if self.eof:
            return False
        start = self.pos if keep_from is None else keep_from
        try:
            data = self.fh.read(max(_CHUNK, len(self.buf) - start))
        except UnicodeDecodeError:
            raise FormatError(f"{self.source}: not UTF-8 text near character {self.consumed + len(self.buf)}") from None
        if not data:
            self.eof = True
            return False
        self.consumed += start
        self.buf = self.buf[start:] + data
        self.pos -= start
        return True

    def where(self) -> int:
        return self.consumed + self.pos

    def error(self, what: str) -> FormatError:
        return FormatError(f"{self.source}: malformed JSON at character {self.where()}: {what}")

    def truncated(self) -> FormatError:
        return FormatError(f"{self.source}: truncated JSON (the file ends at character {self.consumed + len(self.buf)} "
                           f"inside the document)")

    # --- tokens ---------------------------------------------------------------------------
    def peek(self) -> str:
        """The next non-blank character, without consuming it; '' at the end of the file."""
        while True:
            m = _NOT_BLANK.search(self.buf, self.pos)
            if m is not None:
                self.pos = m.start()
                return self.buf[self.pos]
            self.pos = len(self.buf)
            if not self._more():
                return ""

    def expect(self, ch: str) -> None:
        c = self.peek()
        if c == "":
            raise self.truncated()
        if c != ch:
            raise self.error(f"expected {ch!r}, found {c!r}")
        self.pos += 1

    def value(self) -> Any:
        """Decode the next JSON value."""
        if self.peek() == "":
            raise self.truncated()
        while True:
            try:
                obj, end = _DECODER.raw_decode(self.buf, self.pos)
            except json.JSONDecodeError as err:
                incomplete = err.pos >= len(self.buf) - _NEAR_END or err.msg.startswith("Unterminated string")
                if incomplete and self._more():
                    continue
                # all the file is read: only an error at its very end means it was cut short
                if err.pos >= len(self.buf.rstrip()) or err.msg.startswith("Unterminated string"):
                    raise self.truncated() from None
                self.pos = err.pos
                raise self.error(err.msg) from None
            except RecursionError:
                raise self.error("nested too deeply") from None
            if isinstance(obj, (int, float)) and not isinstance(obj, bool) and _NUMBER_TAIL.fullmatch(self.buf, end):
                # a number cut by the end of the buffer ("333." then "5") goes on in the next chunk
                if self._more():
                    continue
            self.pos = end
            return obj

    def skip(self) -> None:
        """Step over the next value without building it (bounded memory for huge members)."""
        c = self.peek()
        if c not in ("{", "["):
            self.value()
            return
        self.pos += 1
        depth = 1
        while True:
            # plain text and flat containers ("[1.5, 2, 3]") in one step: the bulk of a mesh
            self.pos = _FLAT_RUN.match(self.buf, self.pos).end()
            if self.pos >= len(self.buf):
                if not self._more():
                    raise self.truncated()
                continue
            ch = self.buf[self.pos]
            if ch == '"':
                start = self.pos
                while True:
                    s = _STRING_BODY.match(self.buf, start + 1)
                    if s is not None and s.end() <= len(self.buf):
                        self.pos = s.end()
                        break
                    self.pos = start
                    if not self._more():
                        raise self.truncated()
                    start = self.pos
                continue
            self.pos += 1
            depth += 1 if ch in "{[" else -1
            if depth == 0:
                return
            if depth < 0:
                raise self.error(f"unbalanced {ch!r}")

    def end(self) -> None:
        if self.peek() != "":
            raise self.error("extra data after the JSON document")


def _open(path: Path) -> TextIO:
    return open_input(path, "JSON file", "r", encoding="utf-8", errors="strict", newline="")


def _items(cur: _Cursor, key: str, handle: Callable[[Any], None]) -> None:
    if cur.peek() != "[":
        got = cur.value()
        raise FormatError(f"{cur.source}: {key!r} must be a list, got {type(got).__name__}")
    cur.expect("[")
    if cur.peek() == "]":
        cur.pos += 1
        return
    while True:
        handle(cur.value())
        c = cur.peek()
        if c == ",":
            cur.pos += 1
        elif c == "]":
            cur.pos += 1
            return
        elif c == "":
            raise cur.truncated()
        else:
            raise cur.error(f"expected ',' or ']' in {key!r}, found {c!r}")


def read_array(path: str | os.PathLike, handle: Callable[[Any], None]) -> None:
    """Call `handle(item)` for each item of the top-level JSON array in `path`, one at a time."""
    path = Path(path)
    with _open(path) as fh:
        cur = _Cursor(fh, str(path))
        if cur.peek() == "\ufeff":
            cur.pos += 1
        _items(cur, "document", handle)
        cur.end()


def read_object(
    path: str | os.PathLike,
    handlers: dict[str, Callable[[Any], None]],
    *,
    skip: frozenset[str] | set[str] = frozenset(),
) -> dict[str, Any]:
    """Walk the top-level JSON object in `path`.

    Members named in `handlers` must be arrays: each item goes to `handlers[key](item)` as it is
    decoded. Members named in `skip` are stepped over unbuilt. All other members are decoded whole
    and returned (keep them small). Returns those members, plus the set of keys seen as "__keys__".
    """
    path = Path(path)
    out: dict[str, Any] = {}
    seen: set[str] = set()
    with _open(path) as fh:
        cur = _Cursor(fh, str(path))
        if cur.peek() == "\ufeff":
            cur.pos += 1
        cur.expect("{")
        if cur.peek() == "}":
            cur.pos += 1
        else:
            while True:
                if cur.peek() != '"':
                    if cur.peek() == "":
                        raise cur.truncated()
                    raise cur.error("expected a member name")
                key = cur.value()
                cur.expect(":")
                seen.add(key)
                if key in handlers:
                    _items(cur, key, handlers[key])
                elif key in skip:
                    cur.skip()
                else:
                    out[key] = cur.value()
                c = cur.peek()
                if c == ",":
                    cur.pos += 1
                elif c == "}":
                    cur.pos += 1
                    break
                elif c == "":
                    raise cur.truncated()
                else:
                    raise cur.error(f"expected ',' or '}}', found {c!r}")
        cur.end()
    out["__keys__"] = seen
    return out
