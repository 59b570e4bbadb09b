"""Hostile inputs for every reader, command and setting: the cases of tests/test_hostile_inputs.py.

Each case is (id, argv, expected exit code, texts the one stderr line must hold). An argv item
"{name}" is replaced by the path of file `name` in the case's folder, made by the function of the
same name in FILES (or copied from the example world: map.yaml, map.pgm, graph.json, gt.tum,
est.tum), so a case states its input in one line.
"""

from __future__ import annotations

import gzip
import io
import json
import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np

DIGITS400 = "1" * 400
DIGITS5000 = "1" * 5000


# --- files -------------------------------------------------------------------------------------
def _gt_graph(vertices, edges=()) -> str:
    return json.dumps({"format": "topoeval-graph", "version": 1, "frame": "ground_truth",
                       "vertices": vertices, "edges": [{"u": u, "v": v} for u, v in edges]})


def _pgm(w: int, h: int, body: bytes = b"") -> bytes:
    return f"P5\n{w} {h}\n255\n".encode() + body


def _png16(values: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(values.astype(np.uint16)).save(buf, format="PNG")
    return buf.getvalue()


def _yaml_for(image: str, **extra) -> str:
    meta = {"image": image, "resolution": 0.05, "origin": [0.0, 0.0, 0.0], "negate": 0,
            "occupied_thresh": 0.65, "free_thresh": 0.196, **extra}
    return "\n".join(f"{k}: {json.dumps(v)}" for k, v in meta.items()) + "\n"


def _episode(header_patch=None, members=None, header_bytes: bytes | None = None) -> bytes:
    """A tiny valid episode (2 frames, one chunk, a 4x4 map), then patched."""
    header = {"format": "topoeval-episode", "version": 1, "frames": 2, "points": 2, "chunk_size": 64,
              "chunks": [{"start": 0, "count": 2, "points": 2, "encoding": "plain", "dtype": "float32"}],
              "map": {"resolution": 0.05, "origin": [0.0, 0.0, 0.0], "shape": [4, 4]}, "scan": None,
              "meta": {"trajectory": {"length_m": 0.1}}}
    header.update(header_patch or {})

    def npy(a):
        buf = io.BytesIO()
        np.lib.format.write_array(buf, a, allow_pickle=False)
        return buf.getvalue()

    pose = np.array([[0, 0, 0, 0, 0, 0, 1], [0.1, 0, 0, 0, 0, 0, 1]], float)
    data = {
        "trajectory/timestamps.npy": npy(np.array([0.0, 0.1])),
        "trajectory/gt_poses.npy": npy(pose), "trajectory/odom_poses.npy": npy(pose),
        "map/grid.npy": npy(np.zeros((4, 4), np.uint8)),
        "chunks/000000/counts.npy": npy(np.array([1, 1], np.int32)),
        "chunks/000000/points.npy": npy(np.zeros((3, 2), np.float32)),
    }
    data.update(members or {})
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, blob in data.items():
            zf.writestr(name, blob)
        zf.writestr("episode.json", header_bytes if header_bytes is not None else json.dumps(header))
    return buf.getvalue()


def _npy_header_only(shape, dtype="<f8") -> bytes:
    """An .npy member that declares `shape` but carries no data."""
    head = f"{{'descr': '{dtype}', 'fortran_order': False, 'shape': {tuple(shape)}, }}".encode()
    head += b" " * (63 - (len(head) + 10) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(head)) + head


def _billion_laughs() -> str:
    ents = ['<!ENTITY a0 "lol">'] + [f'<!ENTITY a{i} "{f"&a{i - 1};" * 10}">' for i in range(1, 10)]
    return ('<?xml version="1.0"?><!DOCTYPE g [' + "".join(ents) + ']>'
            '<graphml xmlns="http://graphml.graphdrawing.org/xmlns"><graph edgedefault="undirected">'
            '<node id="&a9;"/></graph></graphml>')


def _graphml(nodes, edges=()) -> str:
    keys = ('<key id="x" for="node" attr.name="x" attr.type="double"/>'
            '<key id="y" for="node" attr.name="y" attr.type="double"/>')
    ns = "".join(f'<node id="{i}"><data key="x">{x}</data><data key="y">{y}</data></node>' for i, x, y in nodes)
    es = "".join(f'<edge source="{u}" target="{v}"/>' for u, v in edges)
    return ('<?xml version="1.0"?><graphml xmlns="http://graphml.graphdrawing.org/xmlns">' + keys
            + f'<graph edgedefault="undirected">{ns}{es}</graph></graphml>')


def _mp3d(poses) -> str:
    items = []
    for i, (x, y) in enumerate(poses):
        items.append({"image_id": f"v{i}", "pose": [1, 0, 0, x, 0, 1, 0, y, 0, 0, 1, 1.2, 0, 0, 0, 1],
                      "included": True, "visible": [True] * len(poses),
                      "unobstructed": [j != i for j in range(len(poses))], "height": 1.2})
    return json.dumps(items)


def _carmen(lines: list[str]) -> bytes:
    return gzip.compress(("\n".join(lines) + "\n").encode())


FILES = {
    # maps
    "bomb.pgm": lambda: _pgm(100000, 100000),
    "bomb.yaml": lambda: _yaml_for("bomb.pgm"),
    "trunc.pgm": lambda: _pgm(100, 100, b"\x00" * 10),
    "trunc.yaml": lambda: _yaml_for("trunc.pgm"),
    "notimage.pgm": lambda: b"this is not an image",
    "notimage.yaml": lambda: _yaml_for("notimage.pgm"),
    "noimage.yaml": lambda: "resolution: 0.05\norigin: [0, 0, 0]\n",
    "missingimage.yaml": lambda: _yaml_for("nowhere.pgm"),
    "badres.yaml": lambda: _yaml_for("map.pgm", resolution=-1),
    "strres.yaml": lambda: _yaml_for("map.pgm", resolution="abc"),
    "nanorigin.yaml": lambda: "image: map.pgm\nresolution: 0.05\norigin: [.nan, 0, 0]\n",
    "hugeorigin.yaml": lambda: "image: map.pgm\nresolution: 0.05\norigin: [1.0e+300, 0, 0]\n",
    "origin4.yaml": lambda: _yaml_for("map.pgm", origin=[0, 0, 0, 0]),
    "thresh.yaml": lambda: _yaml_for("map.pgm", occupied_thresh=0.1, free_thresh=0.5),
    "mode.yaml": lambda: _yaml_for("map.pgm", mode="bogus"),
    "list.yaml": lambda: "- 1\n- 2\n",
    "broken.yaml": lambda: "image: [unclosed\n",
    "pytag.yaml": lambda: "image: !!python/object/apply:os.system ['true']\nresolution: 0.05\n",
    "tinyres.yaml": lambda: _yaml_for("map.pgm", resolution=1e-9),
    # graphs
    "empty.json": lambda: "",
    "trunc.json": lambda: '{"format": "topoeval-graph", "version": 1, "vertices": [{"id": 0, "position": [1, ',
    "digits400.json": lambda: _gt_graph([{"id": 0, "position": [1, 1, 0]}]).replace("[1, 1, 0]", f"[{DIGITS400}, 1, 0]"),
    "digits5000.json": lambda: _gt_graph([{"id": 0, "position": [1, 1, 0]}]).replace("[1, 1, 0]", f"[{DIGITS5000}, 1, 0]"),
    "float400.json": lambda: _gt_graph([{"id": 0, "position": [1, 1, 0]}]).replace("[1, 1, 0]", f"[{DIGITS400}.0, 1, 0]"),
    "far.json": lambda: _gt_graph([{"id": 0, "position": [1e308, 1, 0]}, {"id": 1, "position": [1, 1, 0]}], [(0, 1)]),
    "nanpos.json": lambda: '{"nodes": [{"id": 0, "x": NaN, "y": 0}], "links": []}',
    "dup-native.json": lambda: _gt_graph([{"id": 0, "position": [1, 1, 0]}, {"id": 0, "position": [2, 1, 0]}]),
    "dup-nodelink.json": lambda: json.dumps({"nodes": [{"id": 0, "x": 1, "y": 1}, {"id": 0, "x": 4, "y": 1}],
                                             "links": []}),
    "dup.graphml": lambda: _graphml([(0, 1, 1), (0, 4, 1)]),
    "digits400-nodelink.json": lambda: json.dumps({"nodes": [{"id": 0, "x": 1, "y": 1}], "links": []}).replace(
        '"x": 1', f'"x": {DIGITS400}'),
    "digits400.graphml": lambda: _graphml([(0, DIGITS400, 1)]),
    "broken.graphml": lambda: '<?xml version="1.0"?><graphml><graph><node id="0"></graph>',
    "laughs.graphml": _billion_laughs,
    "xxe.graphml": lambda: ('<?xml version="1.0"?><!DOCTYPE g [<!ENTITY e SYSTEM "file:///etc/passwd">]>'
                            '<graphml xmlns="http://graphml.graphdrawing.org/xmlns"><graph edgedefault="undirected">'
                            '<node id="&e;"/></graph></graphml>'),
    "unknown-edge.json": lambda: _gt_graph([{"id": 0, "position": [1, 1, 0]}], [(0, 7)]),
    "unknown-kind.json": lambda: '{"hello": "world"}',
    "garbage.bin": lambda: bytes(range(256)) * 4,
    "deep.json": lambda: "[" * 100000 + "]" * 100000,
    "nopos.json": lambda: json.dumps({"nodes": [{"id": 0}], "links": []}),
    "strpos.json": lambda: json.dumps({"nodes": [{"id": 0, "x": "abc", "y": 1}], "links": []}),
    "prism400.json": lambda: json.dumps({"vertices": [{"pose_for_visualization": [1, 1, 0]}], "edges": [[]]}).replace(
        "[1, 1, 0]", f"[{DIGITS400}, 1, 0]"),
    "mp3d400.json": lambda: _mp3d([(1, 1), (2, 1)]).replace('"pose": [1, 0, 0, 1,', f'"pose": [1, 0, 0, {DIGITS400},', 1),
    "mp3d-dup.json": lambda: _mp3d([(1, 1), (2, 1)]).replace('"v1"', '"v0"'),
    "csv-nodes.csv": lambda: "id,x,y\n0,1,1\n1,abc,1\n",
    "csv-dup.csv": lambda: "id,x,y\n0,1,1\n0,2,1\n",
    "csv-noedges.csv": lambda: "id,x,y\n0,1,1\n",
    # trajectories
    "badline.tum": lambda: "0 1 1 0 0 0 0 1\nnot a pose\n",
    "nan.tum": lambda: "0 nan 1 0 0 0 0 1\n1 2 1 0 0 0 0 1\n",
    "backwards.tum": lambda: "1 1 1 0 0 0 0 1\n0 2 1 0 0 0 0 1\n",
    "fewcols.tum": lambda: "0 1 1 0\n1 2 1 0\n",
    "zeroquat.tum": lambda: "0 1 1 0 0 0 0 0\n1 2 1 0 0 0 0 0\n",
    # config files
    "badtype.yaml": lambda: "nav_pairs: abc\n",
    "unknownkey.yaml": lambda: "coverage_radiuss: 5.0\n",
    "nanconfig.yaml": lambda: "coverage_radius: .nan\n",
    "broken.toml": lambda: "nav_pairs = = 3\n",
    "list-config.yaml": lambda: "- nav_pairs\n",
    "pytag-config.yaml": lambda: "nav_pairs: !!python/object/apply:os.system ['true']\n",
    # episodes
    "ok.episode": lambda: _episode(),
    "frames-abc.episode": lambda: _episode({"frames": "abc"}),
    "chunks-5.episode": lambda: _episode({"chunks": 5}),
    "chunks-gap.episode": lambda: _episode({"chunks": [{"start": 1, "count": 2, "points": 2, "encoding": "plain",
                                                        "dtype": "float32"}]}),
    "npy-1e11.episode": lambda: _episode(members={"trajectory/timestamps.npy": _npy_header_only((100_000_000_000,))}),
    "npy-shape.episode": lambda: _episode(members={"chunks/000000/counts.npy": _npy_header_only((7,), "<i4")}),
    "header-inflates.episode": lambda: _episode(header_bytes=b" " * (100 * 2**20) + b"{}"),
    "version99.episode": lambda: _episode({"version": 99}),
    "mapshape.episode": lambda: _episode({"map": {"resolution": 0.05, "origin": [0, 0, 0], "shape": [10**6, 10**6]}}),
    "notzip.episode": lambda: b"PK but not really a zip",
    "noheader.episode": lambda: _zip_without_header(),
    "trunc.episode": lambda: _episode()[:200],
    # CARMEN logs
    "empty.log.gz": lambda: _carmen([]),
    "garbage.log.gz": lambda: _carmen(["FLASER abc def"]),
    "notgzip.log.gz": lambda: b"\x1f\x8b\x08 broken gzip",
}


def _zip_without_header() -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("other.txt", "x")
    return buf.getvalue()


# --- cases ---------------------------------------------------------------------------------------
EVAL = ["eval", "--map", "{map.yaml}", "--graph", "{graph.json}", "--gt-traj", "{gt.tum}", "--est-traj", "{est.tum}"]
GT_EVAL = ["eval", "--map", "{map.yaml}", "--graph"]


def eval_with(flag: str, value: str) -> list[str]:
    args = list(EVAL)
    args[args.index(flag) + 1] = value
    return args


def with_set(*overrides: str) -> list[str]:
    return [*EVAL, *[x for o in overrides for x in ("--set", o)]]


CASES: list[tuple[str, list[str], int, tuple[str, ...]]] = [
    # command line (exit 2)
    ("usage-unknown-option", ["eval", "--bogus"], 2, ("--bogus", "topoeval eval --help")),
    ("usage-missing-option", ["eval"], 2, ("--map",)),
    ("usage-unknown-command", ["nosuch"], 2, ("nosuch",)),
    ("usage-jobs-0", ["bench", "--jobs", "0"], 2, ("--jobs",)),
    ("usage-option-without-value", ["eval", "-m"], 2, ("-m",)),
    ("usage-map-missing-method", ["map", "--episode", "x.episode", "--out", "g.json"], 2, ("--method",)),
    ("usage-simulate-seed", ["simulate", "--scene", "apartment-1", "--out", "e.episode", "--seed", "-1"], 2, ("--seed",)),
    ("usage-example-seed", ["example", "ex", "--seed", "-1"], 2, ("--seed",)),
    ("usage-scenes-seed", ["scenes", "show", "apartment-1", "--seed", "-1"], 2, ("--seed",)),
    ("usage-not-a-number", ["eval", "--map", "{map.yaml}", "--graph", "{graph.json}", "--resolution", "abc"], 2,
     ("--resolution",)),
    ("usage-extra-argument", ["formats", "extra"], 2, ("extra",)),
    ("usage-unknown-subcommand", ["scenes", "bogus"], 2, ("bogus",)),
    ("usage-config-unknown-option", ["config", "--bogus"], 2, ("--bogus",)),
    ("usage-episode-unknown-subcommand", ["episode", "bogus"], 2, ("bogus",)),
    # maps (exit 1)
    ("map-missing", eval_with("--map", "nowhere.yaml"), 1, ("nowhere.yaml", "not found")),
    ("map-is-directory", eval_with("--map", "."), 1, ("directory",)),
    ("map-pgm-bomb", eval_with("--map", "{bomb.yaml}"), 1, ("bomb.pgm", "100000 x 100000")),
    ("map-pgm-truncated", eval_with("--map", "{trunc.yaml}"), 1, ("trunc.pgm",)),
    ("map-not-an-image", eval_with("--map", "{notimage.yaml}"), 1, ("notimage.pgm", "image")),
    ("map-yaml-no-image", eval_with("--map", "{noimage.yaml}"), 1, ("noimage.yaml", "image")),
    ("map-image-missing", eval_with("--map", "{missingimage.yaml}"), 1, ("missingimage.yaml", "nowhere.pgm")),
    ("map-negative-resolution", eval_with("--map", "{badres.yaml}"), 1, ("badres.yaml", "resolution")),
    ("map-string-resolution", eval_with("--map", "{strres.yaml}"), 1, ("strres.yaml",)),
    ("map-nan-origin", eval_with("--map", "{nanorigin.yaml}"), 1, ("nanorigin.yaml", "origin")),
    ("map-huge-origin", eval_with("--map", "{hugeorigin.yaml}"), 1, ("hugeorigin.yaml", "origin")),
    ("map-origin-4-values", eval_with("--map", "{origin4.yaml}"), 1, ("origin4.yaml", "origin")),
    ("map-thresholds-reversed", eval_with("--map", "{thresh.yaml}"), 1, ("thresh.yaml", "free_thresh")),
    ("map-unknown-mode", eval_with("--map", "{mode.yaml}"), 1, ("mode.yaml", "mode")),
    ("map-yaml-list", eval_with("--map", "{list.yaml}"), 1, ("list.yaml",)),
    ("map-yaml-broken", eval_with("--map", "{broken.yaml}"), 1, ("broken.yaml", "YAML")),
    ("map-yaml-python-tag", eval_with("--map", "{pytag.yaml}"), 1, ("pytag.yaml",)),
    ("map-tiny-resolution", eval_with("--map", "{tinyres.yaml}"), 1, ("tinyres.yaml", "resolution")),
    ("map-plain-image-no-resolution", eval_with("--map", "{map.pgm}"), 1, ("map.pgm", "--resolution")),
    # graphs (exit 1)
    ("graph-missing", eval_with("--graph", "nowhere.json"), 1, ("nowhere.json", "not found")),
    ("graph-empty", [*GT_EVAL, "{empty.json}"], 1, ("empty.json",)),
    ("graph-truncated-json", [*GT_EVAL, "{trunc.json}"], 1, ("trunc.json", "malformed JSON")),
    ("graph-400-digits", [*GT_EVAL, "{digits400.json}"], 1, ("digits400.json",)),
    ("graph-5000-digits", [*GT_EVAL, "{digits5000.json}"], 1, ("digits5000.json", "too long")),
    ("graph-400-digit-float", [*GT_EVAL, "{float400.json}"], 1, ("float400.json", "infinite")),
    ("graph-vertex-1e308", [*GT_EVAL, "{far.json}", "--set", "outside_vertices=allow"], 1, ("far.json", "vertex 0")),
    ("graph-nan-position", [*GT_EVAL, "{nanpos.json}"], 1, ("nanpos.json", "NaN")),
    ("graph-duplicate-native", [*GT_EVAL, "{dup-native.json}"], 1, ("dup-native.json", "duplicate vertex id 0")),
    ("graph-duplicate-nodelink", [*GT_EVAL, "{dup-nodelink.json}"], 1, ("dup-nodelink.json", "duplicate vertex id 0")),
    ("graph-duplicate-graphml", [*GT_EVAL, "{dup.graphml}"], 1, ("dup.graphml", "duplicate vertex id '0'")),
    ("graph-duplicate-mp3d", [*GT_EVAL, "{mp3d-dup.json}"], 1, ("mp3d-dup.json", "v0")),
    ("graph-duplicate-csv", [*GT_EVAL, "{csv-dup.csv}"], 1, ("csv-dup.csv",)),
    ("graph-400-digits-nodelink", [*GT_EVAL, "{digits400-nodelink.json}"], 1, ("digits400-nodelink.json",)),
    ("graph-400-digits-graphml", [*GT_EVAL, "{digits400.graphml}"], 1, ("digits400.graphml",)),
    ("graph-400-digits-prism", [*GT_EVAL, "{prism400.json}"], 1, ("prism400.json",)),
    ("graph-400-digits-mp3d", [*GT_EVAL, "{mp3d400.json}"], 1, ("mp3d400.json",)),
    ("graph-graphml-broken", [*GT_EVAL, "{broken.graphml}"], 1, ("broken.graphml", "GraphML")),
    ("graph-graphml-billion-laughs", [*GT_EVAL, "{laughs.graphml}"], 1, ("laughs.graphml",)),
    ("graph-graphml-xxe", [*GT_EVAL, "{xxe.graphml}"], 1, ("xxe.graphml",)),
    ("graph-unknown-edge-end", [*GT_EVAL, "{unknown-edge.json}"], 1, ("unknown-edge.json",)),
    ("graph-json-unknown-kind", [*GT_EVAL, "{unknown-kind.json}"], 1, ("unknown-kind.json", "no known graph format")),
    ("graph-binary-garbage", [*GT_EVAL, "{garbage.bin}"], 1, ("garbage.bin",)),
    ("graph-deep-json", [*GT_EVAL, "{deep.json}"], 1, ("deep.json",)),
    ("graph-no-position", [*GT_EVAL, "{nopos.json}"], 1, ("nopos.json", "position")),
    ("graph-string-position", [*GT_EVAL, "{strpos.json}"], 1, ("strpos.json", "non-numeric")),
    ("graph-csv-bad-number", [*GT_EVAL, "{csv-nodes.csv}"], 1, ("csv-nodes.csv",)),
    ("graph-csv-no-edges", [*GT_EVAL, "{csv-noedges.csv}"], 1, ("edges.csv", "not found")),
    ("graph-unknown-format", [*EVAL, "--graph-format", "bogus"], 1, ("bogus", "known")),
    ("graph-unknown-reader-option", [*EVAL, "--graph-option", "topic=/graph"], 1, ("topic",)),
    ("graph-reader-option-no-value", [*EVAL, "--graph-option", "topic"], 1, ("topic",)),
    ("graph-estimate-frame-without-trajectories", ["eval", "--map", "{map.yaml}", "--graph", "{graph.json}"], 1,
     ("graph.json",)),
    # trajectories (exit 1)
    ("traj-missing", eval_with("--gt-traj", "nowhere.tum"), 1, ("nowhere.tum", "not found")),
    ("traj-bad-line", eval_with("--gt-traj", "{badline.tum}"), 1, ("badline.tum:2", "8 numbers")),
    ("traj-nan", eval_with("--gt-traj", "{nan.tum}"), 1, ("nan.tum",)),
    ("traj-backwards", eval_with("--gt-traj", "{backwards.tum}"), 1, ("backwards.tum",)),
    ("traj-few-columns", eval_with("--gt-traj", "{fewcols.tum}"), 1, ("fewcols.tum",)),
    ("traj-zero-quaternion", eval_with("--est-traj", "{zeroquat.tum}"), 1, ("zeroquat.tum",)),
    # settings (exit 1)
    ("set-radius-1e20", with_set("coverage_radius=1.0e+20"), 1, ("coverage_radius", "1e+20")),
    ("set-height-nan", with_set("height_threshold=.nan"), 1, ("height_threshold", "finite")),
    ("set-robot-radius-inf", with_set("inflate=true", "robot_radius=.inf"), 1, ("robot_radius", "finite")),
    ("set-delta-sweep-nan", with_set("delta_sweep=[.nan]"), 1, ("delta_sweep", "finite")),
    ("set-delta-sweep-text", with_set("delta_sweep=[abc]"), 1, ("delta_sweep", "number")),
    ("set-height-sweep-text", with_set("height_sweep=[abc]"), 1, ("height_sweep", "number")),
    ("set-floor-z-text", with_set("floor_z=abc"), 1, ("floor_z", "number")),
    ("set-nav-pairs-negative", with_set("nav_pairs=-3"), 1, ("nav_pairs", "-3")),
    ("set-nav-pairs-fraction", with_set("nav_pairs=1.5"), 1, ("nav_pairs", "integer")),
    ("set-seed-negative", with_set("seed=-1"), 1, ("seed",)),
    ("set-unknown-key", with_set("bogus=1"), 1, ("unknown key 'bogus'",)),
    ("set-no-value", with_set("nav_pairs"), 1, ("key=value",)),
    ("set-bad-choice", with_set("unknown_as=bogus"), 1, ("unknown_as", "occupied")),
    ("set-bad-bool", with_set("inflate=maybe"), 1, ("inflate", "true or false")),
    ("set-zero-radius", with_set("coverage_radius=0"), 1, ("coverage_radius",)),
    ("config-file-missing", [*EVAL, "--config", "nowhere.yaml"], 1, ("nowhere.yaml", "not found")),
    ("config-file-bad-type", [*EVAL, "--config", "{badtype.yaml}"], 1, ("badtype.yaml", "nav_pairs")),
    ("config-file-unknown-key", [*EVAL, "--config", "{unknownkey.yaml}"], 1, ("unknownkey.yaml", "coverage_radiuss")),
    ("config-file-nan", [*EVAL, "--config", "{nanconfig.yaml}"], 1, ("nanconfig.yaml", "coverage_radius")),
    ("config-file-broken-toml", [*EVAL, "--config", "{broken.toml}"], 1, ("broken.toml", "malformed")),
    ("config-file-list", [*EVAL, "--config", "{list-config.yaml}"], 1, ("list-config.yaml", "mapping")),
    ("config-file-python-tag", [*EVAL, "--config", "{pytag-config.yaml}"], 1, ("pytag-config.yaml",)),
    ("config-command-bad-set", ["config", "--set", "coverage_radius=-1"], 1, ("coverage_radius",)),
    # episodes (exit 1)
    ("episode-missing", ["episode", "info", "nowhere.episode"], 1, ("nowhere.episode", "not found")),
    ("episode-frames-text", ["episode", "info", "{frames-abc.episode}"], 1, ("frames-abc.episode", "frames")),
    ("episode-chunks-number", ["episode", "info", "{chunks-5.episode}"], 1, ("chunks-5.episode", "chunks")),
    ("episode-chunks-gap", ["episode", "info", "{chunks-gap.episode}"], 1, ("chunks-gap.episode", "chunk 0")),
    ("episode-npy-1e11", ["episode", "export", "{npy-1e11.episode}", "--gt", "gt-out.tum"], 1,
     ("npy-1e11.episode", "timestamps")),
    ("episode-npy-wrong-shape", ["map", "--episode", "{npy-shape.episode}", "--method", "skeleton", "--out", "g.json",
                                 "--quiet"], 1, ("npy-shape.episode", "counts")),
    ("episode-header-inflates", ["episode", "info", "{header-inflates.episode}"], 1, ("header-inflates.episode",
                                                                                      "header")),
    ("episode-version-99", ["episode", "info", "{version99.episode}"], 1, ("version99.episode", "version")),
    ("episode-map-shape", ["episode", "info", "{mapshape.episode}"], 1, ("mapshape.episode", "map")),
    ("episode-not-zip", ["episode", "info", "{notzip.episode}"], 1, ("notzip.episode",)),
    ("episode-no-header", ["episode", "info", "{noheader.episode}"], 1, ("noheader.episode", "episode.json")),
    ("episode-truncated", ["episode", "info", "{trunc.episode}"], 1, ("trunc.episode",)),
    ("episode-given-a-graph", ["map", "--episode", "{graph.json}", "--method", "skeleton", "--out", "g.json"], 1,
     ("graph.json",)),
    ("mapper-unknown", ["map", "--episode", "{ok.episode}", "--method", "bogus", "--out", "g.json"], 1,
     ("bogus",)),
    # CARMEN logs (exit 1)
    ("carmen-empty", ["episode", "from-carmen", "{empty.log.gz}", "--out", "e.episode"], 1, ("empty.log.gz",)),
    ("carmen-garbage", ["episode", "from-carmen", "{garbage.log.gz}", "--out", "e.episode"], 1, ("garbage.log.gz",)),
    ("carmen-not-gzip", ["episode", "from-carmen", "{notgzip.log.gz}", "--out", "e.episode"], 1, ("notgzip.log.gz",)),
    # outputs (exit 1)
    ("out-parent-is-file", [*EVAL, "--out", "{graph.json}/r.json"], 1, ("graph.json", "file")),
    ("out-is-directory", [*EVAL, "--out", "."], 1, ("directory",)),
    ("example-into-a-file", ["example", "{graph.json}"], 1, ("graph.json", "file")),
    ("plot-bad-suffix", ["plot", "--map", "{map.yaml}", "--graph", "{graph.json}", "--gt-traj", "{gt.tum}",
                         "--est-traj", "{est.tum}", "--out", "fig.bmp"], 1, ("fig.bmp", ".png")),
    ("plot-parent-is-file", ["plot", "--map", "{map.yaml}", "--graph", "{graph.json}", "--gt-traj", "{gt.tum}",
                             "--est-traj", "{est.tum}", "--out", "{graph.json}/fig.png"], 1, ("graph.json", "file")),
    ("map-out-parent-is-file", ["map", "--episode", "{ok.episode}", "--method", "skeleton", "--out",
                                "{graph.json}/g.json"], 1, ("graph.json", "file")),
    ("simulate-out-parent-is-file", ["simulate", "--scene", "apartment-1", "--out", "{graph.json}/e.episode"], 1,
     ("graph.json", "file")),
    ("simulate-negative-length", ["simulate", "--scene", "apartment-1", "--out", "e.episode", "--max-length", "-5"], 1,
     ("--max-length",)),
    ("simulate-unknown-scene", ["simulate", "--scene", "bogus-scene", "--out", "e.episode"], 1, ("bogus-scene",)),
    ("scenes-export-parent-is-file", ["scenes", "export", "apartment-1", "{graph.json}/s.glb"], 1,
     ("graph.json", "file")),
    ("convert-missing-input", ["convert", "nowhere.json", "out.json"], 1, ("nowhere.json", "not found")),
]
