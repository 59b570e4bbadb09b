"""Every Python example in docs/formats.md runs as written, in an empty folder."""

import importlib.util
import re
import warnings
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "formats.md"
BLOCKS = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.DOTALL) if DOC.is_file() else []
OPTIONAL = ("spark_dsg", "rosbags", "trimesh")


def test_every_format_has_an_example():
    from topoeval.graphio import formats

    text = DOC.read_text()
    for name in formats():
        assert f"## `{name}`" in text, name
    assert len(BLOCKS) >= len(formats())


@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_example_runs(code, tmp_path, monkeypatch):
    for module in OPTIONAL:
        if re.search(rf"^\s*(import|from) {module}\b", code, re.MULTILINE) and importlib.util.find_spec(module) is None:
            pytest.skip(f"{module} not installed")
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        exec(compile(code, str(DOC), "exec"), {"__name__": "__doc_example__"})
