"""First-hit ray casting on a triangle mesh.

Embree (through the `embreex` package, the backend trimesh's `ray_pyembree` uses) answers
distance queries directly, with a per-ray far limit, so one call per step gives the ranges of a
whole sensor. Without embreex the caster falls back to trimesh's pure-Python intersector, which is
correct but one to two orders of magnitude slower.
"""

from __future__ import annotations

import numpy as np

from ..errors import TopoevalError

_INSTALL_HINT = "install the simulation extra: pip install 'topoeval[sim]'"


def _import_trimesh():
    try:
        import trimesh
    except ImportError as err:
        raise TopoevalError(f"ray casting needs trimesh ({err}); {_INSTALL_HINT}") from err
    return trimesh


class RayCaster:
    """Casts rays against one mesh.

    mesh: a `trimesh.Trimesh` (metres). `backend` is "embreex" when Embree is used, otherwise
    "trimesh"; pass backend="trimesh" to force the slow fallback.
    """

    def __init__(self, mesh, *, backend: str | None = None) -> None:
        trimesh = _import_trimesh()
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            raise TopoevalError("ray casting needs a non-empty trimesh.Trimesh")
        self.mesh = mesh
        if backend is None:
            backend = "embreex" if trimesh.ray.has_embree else "trimesh"
        if backend == "embreex":
            from embreex import rtcore_scene
            from embreex.mesh_construction import TriangleMesh

            # Embree works in float32: shift to the mesh's corner so coordinates stay small
            self._shift = np.asarray(mesh.bounds[0], dtype=np.float64)
            self._scene = rtcore_scene.EmbreeScene()
            TriangleMesh(
                scene=self._scene,
                vertices=(np.asarray(mesh.vertices, np.float64) - self._shift).astype(np.float32),
                indices=np.asarray(mesh.faces, dtype=np.int32),
            )
        elif backend == "trimesh":
            from trimesh.ray.ray_triangle import RayMeshIntersector

            self._intersector = RayMeshIntersector(mesh)
        else:
            raise TopoevalError(f"unknown ray casting backend {backend!r} (embreex or trimesh)")
        self.backend = backend

    def cast(self, origins: np.ndarray, directions: np.ndarray, max_range: np.ndarray | float) -> np.ndarray:
        """Distance to the first hit along each ray, `inf` where nothing lies within `max_range`.

        origins: (3,) or (N, 3) metres; directions: (N, 3) unit vectors; max_range: scalar or (N,).
        Returns (N,) float64 metres.
        """
        d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        n = len(d)
        o = np.broadcast_to(np.asarray(origins, dtype=np.float64), (n, 3))
        far = np.broadcast_to(np.asarray(max_range, dtype=np.float64), (n,))
        if n == 0:
            return np.zeros(0)
        if self.backend == "embreex":
            t = self._scene.run(
                np.ascontiguousarray(o - self._shift, dtype=np.float32),
                np.ascontiguousarray(d, dtype=np.float32),
                dists=np.array(far, dtype=np.float32),
                query="DISTANCE",
            ).astype(np.float64)
            # a miss leaves the far limit in place
            return np.where(t < far.astype(np.float32) * (1 - 1e-6), t, np.inf)
        locations, index_ray, _ = self._intersector.intersects_location(o, d, multiple_hits=False)
        t = np.full(n, np.inf)
        if len(index_ray):
            dist = np.einsum("ij,ij->i", locations - o[index_ray], d[index_ray])
            t[index_ray] = dist
        return np.where(t < far, t, np.inf)
