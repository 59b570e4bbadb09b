"""The `localgrid` mapper, one module per stage:

- `grid`: each location's local log-odds occupancy grid and its kernels;
- `matching`: scan matching of points on a grid's distance field (Gauss-Newton, correlative search);
- `tracking`: the pose filter that fuses odometry and matches;
- `pose_graph`: planar pose algebra, the locations' pose graph and its optimiser;
- `loop_closure`: place descriptors, candidate search and geometric verification;
- `topology`: the output graph (edges, free-space vertices);
- `mapper`: the mapper itself (`LocalGridMapper`, `LocalGridParams`).
"""

from .mapper import LocalGridMapper, LocalGridParams

__all__ = ["LocalGridMapper", "LocalGridParams"]
