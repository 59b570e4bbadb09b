"""The bundled scene suite: named, versioned, generated on demand from (name, kind, seed, area).

Suite "suite-v1" has 15 scenes, five each of apartments, houses and office floors, from about 40 m²
to 600 m², standing in for the paper's 15 Matterport3D houses. A scene's content depends only on its
entry here and the generator version, so results stay comparable across runs and machines.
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

# the small scenes a quick benchmark runs (with a short trajectory, see QUICK_MAX_LENGTH_M)
QUICK_SCENES: tuple[str, ...] = ("apartment-1", "apartment-2", "house-1")
QUICK_MAX_LENGTH_M = 40.0

_BY_NAME = {s.name: s for s in SUITE}


def list_scenes(profile: str = "full") -> list[str]:
    """Names of the default suite's scenes, in order ("quick": the few small ones of a quick run)."""
    if profile == "full":
        return [s.name for s in SUITE]
    if profile == "quick":
        return list(QUICK_SCENES)
    raise InputError(f"unknown scene profile {profile!r} (full or quick)")


def scene_spec(name: str) -> SceneSpec:
    """The suite entry of `name`, or an ad-hoc one for "KIND:SEED"."""
    if name in _BY_NAME:
        return _BY_NAME[name]
    kind, sep, seed = name.partition(":")
    if sep and kind in GENERATORS:
        try:
            return SceneSpec(name, kind, int(seed), float("nan"))
        except ValueError:
            raise InputError(f"scene {name!r}: the seed after ':' must be an integer") from None
    kinds = ", ".join(f"{k}:SEED" for k in sorted(GENERATORS))
    raise InputError(f"unknown scene {name!r}: use a {SUITE_NAME} name ({', '.join(_BY_NAME)}) or {kinds}")


@functools.lru_cache(maxsize=None)
def get_scene(name: str) -> Scene:
    """A suite scene by name, or "house:SEED", "apartment:SEED", "office:SEED" for other seeds (cached per process)."""
    spec = scene_spec(name)
    area = None if spec.area_m2 != spec.area_m2 else spec.area_m2
    scene = generate(spec.kind, spec.seed, name=spec.name, area_m2=area)
    if spec.name in _BY_NAME:
        scene = dataclasses.replace(scene, meta={**scene.meta, "suite": SUITE_NAME})
    return scene


def open_scene(spec: str | os.PathLike) -> Scene:
    """A scene by suite name or "KIND:SEED", or from a file: a mesh (.glb, .ply, .obj) or a map_server YAML / image."""
    text = str(spec)
    path = Path(text)
    suffix = path.suffix.lower()
    if text in _BY_NAME or (":" in text and not path.exists()):
        return get_scene(text)
    from .external import MESH_SUFFIXES, load_mesh_scene, map_to_scene

    if suffix in MESH_SUFFIXES:
        return load_mesh_scene(path)
    if suffix in (".yaml", ".yml"):
        from ..maps import load_map

        return map_to_scene(load_map(path))
    return get_scene(text)
