"""topoeval: benchmark topological maps for indoor robot navigation."""

from importlib.metadata import PackageNotFoundError, version as _version

from .errors import FormatError, InputError, TopoevalError
from .graph import TopoGraph
from .graphio import load_graph, save_graph
from .maps import OccupancyMap, load_map, save_map
from .trajectory import Trajectory, read_tum, write_tum

try:
    __version__ = _version("topoeval")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0"

__all__ = [
    "FormatError", "InputError", "TopoevalError", "TopoGraph", "OccupancyMap", "Trajectory",
    "load_graph", "save_graph", "load_map", "save_map", "read_tum", "write_tum", "__version__",
]
