"""Random truncations and byte flips of valid scene assets: the readers fail, if at all, with a
one-line TopoevalError that names the file."""

import functools
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from topoeval.assets import load_scene_map, scene_levels
from topoeval.errors import TopoevalError
from test_assets_house import house_text

EXAMPLES = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def damage(draw, data: bytes) -> bytes:
    b = bytearray(data[: draw(st.integers(0, len(data)))] if draw(st.booleans()) else data)
    for pos, bits in draw(st.lists(st.tuples(st.integers(0, 1 << 30), st.integers(1, 255)), max_size=4)):
        if b:
            b[pos % len(b)] ^= bits
    return bytes(b)


def survives(data: bytes, name: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / name
        path.write_bytes(data)
        for read in (lambda: scene_levels(path), lambda: load_scene_map(path, level=0, resolution=0.2)):
            try:
                read()
            except TopoevalError as err:
                assert name in str(err) and "\n" not in str(err), str(err)


@functools.lru_cache(maxsize=None)
def mesh_bytes(kind: str) -> bytes:
    trimesh = pytest.importorskip("trimesh")
    box, T = trimesh.creation.box, trimesh.transformations.translation_matrix
    room = trimesh.util.concatenate([box((3, 2, 0.1), transform=T([1.5, 1, -0.05])),
                                     box((0.2, 2, 2), transform=T([3.1, 1, 1]))])
    data = room.export(file_type=kind)
    return data if isinstance(data, bytes) else data.encode()


def test_house():
    @EXAMPLES
    @given(damage(house_text().encode()))
    def run(bad):
        survives(bad, "scan.house")
    run()


@pytest.mark.parametrize("kind", ["glb", "ply", "obj"])
def test_mesh(kind):
    data = mesh_bytes(kind)

    @EXAMPLES
    @given(damage(data))
    def run(bad):
        survives(bad, f"scene.{kind}")
    run()
