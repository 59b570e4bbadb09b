"""Indoor scenes: procedural houses, apartments and office floors, external meshes and maps, and
their ground truth (2D map by slicing the robot's height band, trajectory through every room).

Needs the `mesh` extra (trimesh): ``pip install 'topoeval[mesh]'``.
"""

from .external import export_scene, load_mesh_scene, map_to_scene
from .generators import GENERATORS, generate
from .scene import Room, Scene, SceneObject
from .slicing import estimate_floor_z, slice_mesh
from .suite import (QUICK_MAX_LENGTH_M, SUITE, SUITE_NAME, SUITE_V2, SUITE_V2_NAME, SUITES, get_scene, list_scenes,
                    open_scene)
from .truth import characteristics, scene_map, scene_trajectory

__all__ = [
    "GENERATORS", "QUICK_MAX_LENGTH_M", "SUITE", "SUITES", "SUITE_NAME", "SUITE_V2", "SUITE_V2_NAME", "Room", "Scene",
    "SceneObject", "characteristics",
    "estimate_floor_z", "export_scene", "generate", "get_scene", "list_scenes", "load_mesh_scene", "map_to_scene",
    "open_scene", "scene_map", "scene_trajectory", "slice_mesh",
]
