"""suite-v1 is frozen: each scene's mesh, ground-truth map and seed-0 trajectory hash to pinned digests.

A change to the generators, the slicer or the planner that alters any of them changes suite-v1's
numbers; it must make a new suite version instead (see docs/scenes.md).
"""

import hashlib

import numpy as np
import pytest

pytest.importorskip("trimesh")

from topoeval.scenes import SUITE, get_scene, scene_map, scene_trajectory  # noqa: E402

# name: (mesh, map, trajectory), sha256 prefixes of the arrays below
PINNED = {
    "apartment-1": ("e1462355e9e6f8fc", "092672920303821a", "6092512c800ea6c2"),
    "apartment-2": ("a0a505c75eab3ab8", "c09851ead42191c2", "151468e99627ec4d"),
    "apartment-3": ("321b546a6aeba21e", "6f8bb61e084514f4", "53daea0de61d1d95"),
    "apartment-4": ("4db6b0f902867902", "f6ced4342975b88e", "be4f9f1f133af88d"),
    "apartment-5": ("d843f7e03e647103", "78986f80f90a5471", "7a2010d4bf9c6804"),
    "house-1": ("1f8781aafd81458b", "d100faa685100356", "694a8e2fc5a14c09"),
    "house-2": ("6b941f839e5600dc", "11e8fbdbeed26728", "f237b8981fca33a8"),
    "house-3": ("e20c6ebfa4f80fc1", "b30538df38fbf487", "0f8a517f207df73c"),
    "house-4": ("5986a3b5016f0e21", "c4e6711667da3724", "69db4554331adc66"),
    "house-5": ("77379d3cb03250d5", "2d33e434cd116db4", "4a53c3db0b4cd23c"),
    "office-1": ("311e508b471b9cc7", "1331441dfbb3f33b", "f9ab3b5385a4e19a"),
    "office-2": ("484486f9afcf08c8", "1af664a72e5745f3", "f0ba616a23dfde7d"),
    "office-3": ("af617d5451a2988a", "61fe7b7729ffb794", "1aa71cd253b31f82"),
    "office-4": ("29a3ff58832e57f4", "151446329861f6d2", "f21b0e43517337c9"),
    "office-5": ("f44d76687606eeab", "23af9d2be26f6bef", "90647e3482152aa9"),
}


def _digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def test_every_suite_v1_scene_is_pinned():
    assert [s.name for s in SUITE] == list(PINNED)


@pytest.mark.parametrize("name", list(PINNED))
def test_suite_v1_scene_is_unchanged(name):
    scene = get_scene(name)
    m = scene_map(scene)
    traj = scene_trajectory(scene, seed=0)
    got = (
        _digest(np.round(scene.mesh.vertices, 6), scene.mesh.faces.astype(np.int64)),
        _digest(m.grid.astype(np.int8), np.round(np.asarray(m.origin, dtype=float), 6)),
        _digest(np.round(traj.positions, 6)),
    )
    assert got == PINNED[name]
