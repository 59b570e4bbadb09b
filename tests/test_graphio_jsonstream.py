import json
import re

import pytest

from topoeval.errors import FormatError, TopoevalError
from topoeval.graphio import _jsonstream
from topoeval.graphio._jsonstream import read_array, read_object

DOC = {"alpha": 1.25, "big": {"mesh": [[1, 2, 3]] * 50, "s": "a \"quoted\" ] } string"},
       "items": [{"k": i, "v": [i, i * 0.5, "x" * i]} for i in range(40)], "n": 123456789, "tail": [True, None]}


@pytest.fixture(params=[1, 3, 7, 64, 1 << 20])
def chunk(request, monkeypatch):
    # tiny chunks put every token across a buffer boundary somewhere
    monkeypatch.setattr(_jsonstream, "_CHUNK", request.param)
    return request.param


def test_object_members_and_items_across_chunks(tmp_path, chunk):
    path = tmp_path / "doc.json"
    path.write_text(json.dumps(DOC, indent=2))
    items = []
    out = read_object(path, {"items": items.append}, skip={"big"})
    assert items == DOC["items"]
    assert out["alpha"] == 1.25 and out["n"] == 123456789 and out["tail"] == [True, None]
    assert "big" not in out and out["__keys__"] == set(DOC)


def test_array_items_across_chunks(tmp_path, chunk):
    path = tmp_path / "list.json"
    values = [1, 22, 333.5, -4e-3, "five", {"six": [6]}, [7], None, False]
    path.write_text(json.dumps(values))
    got = []
    read_array(path, got.append)
    assert got == values


def test_empty_containers(tmp_path):
    (tmp_path / "a.json").write_text("[]")
    (tmp_path / "o.json").write_text(' { "items" : [ ] } ')
    got = []
    read_array(tmp_path / "a.json", got.append)
    assert got == []
    assert read_object(tmp_path / "o.json", {"items": got.append})["__keys__"] == {"items"}


@pytest.mark.parametrize("text", ['{"items": [1, 2', '{"items": [1, 2]', '{"a": "unterminated', '[{"a": 1}, ',
                                  '{"big": {"x": [1, 2, {"y": "}"'])
def test_truncated_is_a_format_error(tmp_path, text, chunk):
    path = tmp_path / "t.json"
    path.write_text(text)
    with pytest.raises(FormatError, match="truncated"):
        read_object(path, {"items": lambda _: None}, skip={"big"}) if text.startswith("{") else read_array(path, print)


@pytest.mark.parametrize("text, message", [
    ('{"items": [1, 2,, 3]}', "m.json: malformed JSON at character 16: Expecting value"),
    ('{"items": [1, 2, 3', "m.json: truncated JSON"), ('{"items": 5}', "m.json: 'items' must be a list, got int"),
    ('[1] [2]', "m.json: malformed JSON at character 4: extra data"),
    ('{"a" 1}', "m.json: malformed JSON at character 5: expected ':'"),
    ('{"a": 1 "b": 2}', "m.json: malformed JSON at character 8: expected ',' or '}'"),
])
def test_malformed_is_a_format_error(tmp_path, text, message):
    path = tmp_path / "m.json"
    path.write_text(text)
    with pytest.raises(FormatError, match=re.escape(message)):
        read_object(path, {"items": lambda _: None}) if text.startswith("{") else read_array(path, lambda _: None)


def test_not_utf8_and_missing(tmp_path):
    path = tmp_path / "b.json"
    path.write_bytes(b'["\xff\xfe"]')
    with pytest.raises(FormatError, match="UTF-8"):
        read_array(path, lambda _: None)
    with pytest.raises(TopoevalError, match="not found"):
        read_array(tmp_path / "none.json", lambda _: None)


def test_skipped_member_is_never_built(tmp_path, monkeypatch):
    # a skipped member larger than many chunks passes without decoding it
    monkeypatch.setattr(_jsonstream, "_CHUNK", 1024)
    path = tmp_path / "huge.json"
    path.write_text('{"mesh": [' + ",".join(["[0.5, 1.5, 2.5]"] * 20000) + '], "nodes": [1]}')
    decoded = []
    monkeypatch.setattr(_jsonstream._Cursor, "value", _counting(_jsonstream._Cursor.value, decoded))
    got = []
    read_object(path, {"nodes": got.append}, skip={"mesh"})
    assert got == [1]
    assert all(not isinstance(v, list) or len(v) < 5 for v in decoded)


def _counting(fn, log):
    def wrapper(self):
        v = fn(self)
        log.append(v)
        return v
    return wrapper
