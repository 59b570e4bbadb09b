"""gvd3d's CPU time per frame against an earlier version of it, and whether their graphs are identical.

The earlier version (`--against`, a git revision, default HEAD) is gvd3d.py and _voxels.py as
committed there, loaded beside the working tree's; both run the same frames (held in memory) in
the same process, one after the other, `--repeat` times each (the best is kept). Graphs are
compared field by field: vertex ids, positions, anchor times, edges, attributes, meta.

    python benchmarks/bench_gvd3d.py --scene v2-house-01 --max-length 30
    python benchmarks/bench_gvd3d.py --episode run.episode --frames 800 --poses gt
    python benchmarks/bench_gvd3d.py --episode a.episode --episode b.episode --against bd559ea
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def load_earlier(rev: str, where: Path):
    """The Gvd3dMapper class of gvd3d.py at `rev`, with its own _voxels.py (not registered)."""
    import topoeval.mappers  # noqa: F401  (the package its relative imports resolve in)

    def show(name: str) -> str:
        return subprocess.run(["git", "show", f"{rev}:src/topoeval/mappers/{name}.py"], cwd=ROOT, check=True,
                              capture_output=True, text=True).stdout

    mods = {}
    for name, text in (("_voxels", show("_voxels")),
                       ("gvd3d", show("gvd3d").replace("from ._voxels import", "from ._earlier_voxels import")
                        .replace("@register_mapper\n", ""))):
        full = f"topoeval.mappers._earlier{name if name.startswith('_') else '_' + name}"
        path = where / (full.rsplit(".", 1)[1] + ".py")
        path.write_text(text)
        spec = importlib.util.spec_from_file_location(full, path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[full] = mod
        spec.loader.exec_module(mod)
        mods[name] = mod
    return mods["gvd3d"].Gvd3dMapper


def run(cls, frames) -> tuple[float, float, object]:
    """(CPU s, wall s, graph) of one mapper over the frames and its final graph()."""
    mapper = cls()
    c0, t0 = time.process_time(), time.perf_counter()
    for f in frames:
        mapper.update(f)
    g = mapper.graph()
    return time.process_time() - c0, time.perf_counter() - t0, g


def differences(a, b) -> list[str]:
    out = []
    if a.ids != b.ids:
        out.append("vertex ids")
    for name in ("positions", "anchor_times", "edges"):
        x, y = getattr(a, name), getattr(b, name)
        if x.shape != y.shape or not np.array_equal(x, y, equal_nan=True):
            out.append(name)
    for name in ("vertex_attrs", "edge_attrs", "meta"):
        if getattr(a, name) != getattr(b, name):
            out.append(name)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episode", type=Path, action="append", help="an episode file (repeatable)")
    ap.add_argument("--scene", help="simulate this scene instead (seed 0, paper noise)")
    ap.add_argument("--max-length", type=float, help="with --scene: metres of route")
    ap.add_argument("--frames", type=int, default=0, help="first frames of each episode (0: all)")
    ap.add_argument("--poses", default="odom", choices=("odom", "gt"))
    ap.add_argument("--against", default="HEAD", help="git revision of the earlier gvd3d (default HEAD)")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()

    from topoeval.mappers import frames_for
    from topoeval.mappers.gvd3d import Gvd3dMapper
    from topoeval.sim import open_episode, simulate

    with tempfile.TemporaryDirectory() as tmp:
        earlier = load_earlier(args.against, Path(tmp))
        paths = list(args.episode or [])
        if args.scene:
            path = Path(tmp) / f"{args.scene}.episode"
            simulate(args.scene, out=path, noise="paper", seed=0, max_length_m=args.max_length)
            paths.append(path)
        if not paths:
            ap.error("give --episode or --scene")
        print(f"{'episode':28s} {'poses':5s} {'frames':>6s} {'CPU s then':>10s} {'now':>7s} {'fps then':>8s} "
              f"{'now':>6s} {'ratio':>6s}  graphs")
        for path in paths:
            frames = list(frames_for(open_episode(path), args.poses))
            if args.frames > 0:
                frames = frames[: args.frames]
            for cls in (earlier, Gvd3dMapper):  # compile outside the timing
                run(cls, frames[:30])
            best = {}
            for _ in range(args.repeat):
                for label, cls in (("then", earlier), ("now", Gvd3dMapper)):
                    cpu, wall, g = run(cls, frames)
                    if label not in best or cpu < best[label][0]:
                        best[label] = (cpu, wall, g)
            (c0, _, g0), (c1, _, g1) = best["then"], best["now"]
            diff = differences(g0, g1)
            same = "identical" if not diff else "DIFFER: " + ", ".join(diff)
            n = len(frames)
            print(f"{path.name[:28]:28s} {args.poses:5s} {n:6d} {c0:10.2f} {c1:7.2f} {n / c0:8.1f} {n / c1:6.1f} "
                  f"{c1 / c0:6.3f}  {same} ({g1.num_vertices} vertices, {g1.num_edges} edges)", flush=True)


if __name__ == "__main__":
    main()
