"""Topological mappers: baselines that rebuild how the methods the paper evaluated make their graph
of locations (docs/methodology.md, "Methods"), runnable on any episode.

    from topoeval.mappers import run_mapper, list_mappers
    graph = run_mapper("office-1.episode", "skeleton")          # odometry poses
    graph = run_mapper("office-1.episode", "gvd3d", poses="gt")  # ground-truth poses

A mapper is fed frames one at a time (`MapperFrame`: timestamp, pose, robot-frame points, scan) and
returns its graph whenever asked; each vertex carries its anchor time. Write your own by
subclassing `Mapper` and registering it with `@register_mapper`, or point to it as
"package.module:ClassName" or through the entry point group "topoeval.mappers".
"""

from .base import Mapper, MapperError, MapperFrame, NoParams, describe_params, param
from .registry import ENTRY_POINT_GROUP, get_mapper, list_mappers, mapper_class, register_mapper
from .run import frames_for, run_mapper

# the built-in mappers register themselves on import
from . import appearance, gvd3d, skeleton, waypoint  # noqa: E402,F401  isort: skip

__all__ = [
    "ENTRY_POINT_GROUP", "Mapper", "MapperError", "MapperFrame", "NoParams", "describe_params", "frames_for",
    "get_mapper", "list_mappers", "mapper_class", "param", "register_mapper", "run_mapper",
]
from . import localgrid  # noqa: E402,F401  isort: skip
