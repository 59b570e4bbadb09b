"""The bundled scene suites: named, versioned, generated on demand from (name, kind, seed, area).

Suite "suite-v1" has 15 scenes, five each of apartments, houses and office floors, from about 40 m²
to 600 m², standing in for the paper's 15 Matterport3D houses. Suite "suite-v2" has 15 large
cluttered homes ("mansion" kind) from 50 m² to 1000 m², the size of the Matterport3D houses, with
exploration routes (several passes, see `routes`). A scene's content depends only on its entry here
and the generator version, so results stay comparable across runs and machines.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from .generators import GENERATORS, generate
from .scene import Scene

SUITE_NAME = "suite-v1"
SUITE_V2_NAME = "suite-v2"


@dataclass(frozen=True)
class SceneSpec:
    name: str
    kind: str
    seed: int
    area_m2: float


SUITE: tuple[SceneSpec, ...] = (
    SceneSpec("apartment-1", "apartment", 101, 40.0),
    SceneSpec("apartment-2", "apartment", 102, 55.0),
    SceneSpec("apartment-3", "apartment", 103, 72.0),
    SceneSpec("apartment-4", "apartment", 104, 90.0),
    SceneSpec("apartment-5", "apartment", 105, 115.0),
    SceneSpec("house-1", "house", 201, 100.0),
    SceneSpec("house-2", "house", 202, 140.0),
    SceneSpec("house-3", "house", 203, 190.0),
    SceneSpec("house-4", "house", 204, 250.0),
    SceneSpec("house-5", "house", 205, 320.0),
    SceneSpec("office-1", "office", 301, 160.0),
    SceneSpec("office-2", "office", 302, 240.0),
    SceneSpec("office-3", "office", 303, 340.0),
    SceneSpec("office-4", "office", 304, 460.0),
    SceneSpec("office-5", "office", 305, 600.0),
)

# areas spread from 50 to 1000 m², closer together at the small end where most homes are
SUITE_V2: tuple[SceneSpec, ...] = tuple(
    SceneSpec(f"v2-house-{i + 1:02d}", "mansion", 401 + i, a)
    for i, a in enumerate((50.0, 70.0, 95.0, 125.0, 160.0, 200.0, 250.0, 310.0, 380.0, 460.0, 550.0, 650.0, 760.0,
                           880.0, 1000.0))
)
SUITES: dict[str, tuple[SceneSpec, ...]] = {SUITE_NAME: SUITE, SUITE_V2_NAME: SUITE_V2}
# how each suite's ground-truth trajectory is planned (scene_trajectory reads it from the scene's meta)
ROUTES: dict[str, str] = {SUITE_NAME: "tour", SUITE_V2_NAME: "exploration"}

# the small scenes a quick benchmark runs (with a short trajectory, see QUICK_MAX_LENGTH_M)
QUICK_SCENES: tuple[str, ...] = ("apartment-1", "apartment-2", "house-1")
QUICK_SCENES_V2: tuple[str, ...] = ("v2-house-01", "v2-house-02", "v2-house-03")
QUICK_MAX_LENGTH_M = 40.0

_BY_NAME = {s.name: s for s in SUITE}
_V2_BY_NAME = {s.name: s for s in SUITE_V2}
_SUITE_OF = {**{n: SUITE_NAME for n in _BY_NAME}, **{n: SUITE_V2_NAME for n in _V2_BY_NAME}}


def list_scenes(profile: str = "full", suite: str = SUITE_NAME) -> list[str]:
    """Names of a suite's scenes, in order ("quick": the few small ones of a quick run)."""
    if suite not in SUITES:
        raise InputError(f"unknown scene suite {suite!r} ({' or '.join(SUITES)})")
    if profile == "full":
        return [s.name for s in SUITES[suite]]
    if profile == "quick":
        return list(QUICK_SCENES if suite == SUITE_NAME else QUICK_SCENES_V2)
    raise InputError(f"unknown scene profile {profile!r} (full or quick)")


def scene_spec(name: str) -> SceneSpec:
    """The suite entry of `name`, or an ad-hoc one for "KIND:SEED"."""
    if name in _BY_NAME:
        return _BY_NAME[name]
    if name in _V2_BY_NAME:
        return _V2_BY_NAME[name]
    kind, sep, seed = name.partition(":")
    if sep and kind in GENERATORS:
        try:
            return SceneSpec(name, kind, int(seed), float("nan"))
        except ValueError:
            raise InputError(f"scene {name!r}: the seed after ':' must be an integer") from None
    kinds = ", ".join(f"{k}:SEED" for k in sorted(GENERATORS))
    raise InputError(f"unknown scene {name!r}: use a {SUITE_NAME} name ({', '.join(_BY_NAME)}), a {SUITE_V2_NAME} name "
                     f"({SUITE_V2[0].name} to {SUITE_V2[-1].name}) or {kinds}")


@functools.lru_cache(maxsize=None)
def get_scene(name: str) -> Scene:
    """A suite scene by name, or "KIND:SEED" ("house", "apartment", "office", "mansion") for other seeds (cached per process)."""
    spec = scene_spec(name)
    area = None if spec.area_m2 != spec.area_m2 else spec.area_m2
    scene = generate(spec.kind, spec.seed, name=spec.name, area_m2=area)
    if spec.name in _BY_NAME:
        scene = dataclasses.replace(scene, meta={**scene.meta, "suite": SUITE_NAME})
    elif spec.name in _V2_BY_NAME:
        scene = dataclasses.replace(scene, meta={**scene.meta, "suite": SUITE_V2_NAME, "route": ROUTES[SUITE_V2_NAME]})
    return scene


def open_scene(spec: str | os.PathLike) -> Scene:
    """A scene by suite name or "KIND:SEED", or from a file: a mesh (.glb, .ply, .obj) or a map_server YAML / image."""
    text = str(spec)
    path = Path(text)
    suffix = path.suffix.lower()
    if text in _SUITE_OF or (":" in text and not path.exists()):
        return get_scene(text)
    from .external import MESH_SUFFIXES, load_mesh_scene, map_to_scene

    if suffix in MESH_SUFFIXES:
        return load_mesh_scene(path)
    if suffix in (".yaml", ".yml"):
        from ..maps import load_map

        return map_to_scene(load_map(path))
    return get_scene(text)
