"""report.html: one self-contained page (no scripts, no network) with the tables, what every metric
means, the settings and conditions of the run, its caveats, and figures that open full size."""

from __future__ import annotations

import base64
import html
import io

import numpy as np

from ..result import METRICS
from .aggregate import TABLE_METRICS, scene_table

#: what each table metric measures, in the words of docs/methodology.md ({...}: the run's settings)
DEFINITIONS = {
    "components": "connected components of the graph with at least {min_component_size} vertices (smaller ones "
                  "are outlier fragments, not counted). 0 means only fragments are left: the worst case, "
                  "not the best.",
    "coverage": "share of the free cells of the regions the ground-truth trajectory passes through that a vertex "
                "of the main (largest) component sees (obstacle-free straight line) within {coverage_radius:g} m.",
    "consistency": "over vertex pairs closer than {consistency_delta:g} m in ground truth, the mean of "
                   "min(d, d~)/d~ (d: ground-truth distance, d~: distance in the method's own frame); "
                   "1 when no pair is that close.",
    "p_obstacle": "share of edges whose straight segment between ground-truth vertex positions crosses an "
                  "obstacle cell of the map.",
    "success": "share of {nav_pairs} random start-goal pairs (seed {seed}) whose shortest graph path, between "
               "the vertices nearest to start and goal, exists and has every edge obstacle-free.",
    "spl": "success weighted by path length: the true shortest path divided by the longer of it and the "
           "route start → nearest vertex → graph path → goal; 0 for failed pairs.",
}
UNITS = {"count": "count", "fraction": "fraction, 0 to 1"}

CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1200px;padding:0 1em;line-height:1.4;color:#222}
h2{margin-top:1.6em;border-bottom:1px solid #ddd}
.scroll{overflow-x:auto;max-width:100%}
table{border-collapse:collapse;margin:.6em 0;font-size:14px}
td,th{border:1px solid #ccc;padding:3px 7px;text-align:right;vertical-align:top}
th{background:#f3f3f3;white-space:nowrap}
table.left td{text-align:left}
td:first-child,th:first-child,td.name{text-align:left;white-space:nowrap}
.nw{white-space:nowrap}
.ci{color:#666;font-size:12px}
.zero{color:#b00;font-weight:bold}
.note{background:#fff8e0;border-left:4px solid #e0b000;padding:.4em .8em;margin:.6em 0}
.fail{color:#b00}
dl.defs dt{font-weight:bold;margin-top:.5em}
dl.defs dd{margin-left:1.5em}
.grid{display:flex;flex-wrap:wrap;gap:10px}
.fig{margin:0}
.grid .fig{width:300px}
.fig img{width:100%;height:auto;border:1px solid #ddd;background:#fff}
.fig figcaption{font-size:12px}
.wide{max-width:900px}
.fig .close{display:none}
.fig:target{position:fixed;top:0;left:0;right:0;bottom:0;width:auto;max-width:none;margin:0;padding:2.5em 1em 1em;
  box-sizing:border-box;background:rgba(20,20,20,.94);overflow:auto;z-index:9;text-align:center}
.fig:target img{width:auto;max-width:100%}
.fig:target figcaption{color:#eee;font-size:14px}
.fig:target .close{display:block;position:fixed;top:.4em;right:1em;color:#fff;font-size:18px}
@media (max-width:700px){.grid .fig{width:100%}}
"""


def encode_image(png: bytes, max_width: int = 1400) -> tuple[str, int, int]:
    """A figure as a small data: URI (WebP; lossless PNG files stay in figures/), with its size in pixels."""
    from PIL import Image

    with Image.open(io.BytesIO(png)) as im:
        im = im.convert("RGB")
        if im.width > max_width:
            im = im.resize((max_width, round(im.height * max_width / im.width)), Image.LANCZOS)
        buf = io.BytesIO()
        im.save(buf, format="WEBP", quality=70, method=4)
        return "data:image/webp;base64," + base64.b64encode(buf.getvalue()).decode(), im.width, im.height


def _e(x) -> str:
    return html.escape(str(x))


def _fmt(x, m) -> str:
    return "-" if x is None or not np.isfinite(x) else (f"{x:.2f}" if m == "components" else f"{x:.3f}")


def _table(head: list[str], body: list[list[str]], cls: str = "") -> str:
    """Cells are HTML already (escape before)."""
    h = "".join(f"<th>{c}</th>" for c in head)
    b = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in body)
    return f"<div class='scroll'><table class='{cls}'><thead><tr>{h}</tr></thead><tbody>{b}</tbody></table></div>"


def _label(m: str) -> str:
    return _e(METRICS[m].label) + (" ↓" if METRICS[m].better == "lower" else " ↑")


def _figure(fid: str, uri: str, w: int, h: int, alt: str, caption: str, back: str, cls: str = "") -> str:
    return (f"<figure class='fig{cls}' id='{fid}'><a class='open' href='#{fid}' title='show full size'>"
            f"<img src='{uri}' width='{w}' height='{h}' alt='{_e(alt)}'></a>"
            f"<figcaption>{caption}</figcaption><a class='close' href='#{back}'>close ✕</a></figure>")


def _method_info(name: str) -> tuple[str, bool]:
    """(description, positions from ground truth) of a mapper, or ('', False) when it is not one."""
    if name.startswith("graphs:"):
        return "precomputed graphs from the folder " + name[len("graphs:"):], False
    try:
        from ..mappers import mapper_class

        cls = mapper_class(name)
        return str(getattr(cls, "description", "")), bool(getattr(cls, "positions_from_ground_truth", False))
    except Exception:  # a plugin that no longer imports: the report still renders
        return "", False


def _noise_help(name: str) -> str:
    try:
        from ..sim.odometry import NOISE

        return NOISE.entry(name).help
    except Exception:
        return ""


def _settings(s: dict) -> list[list[str]]:
    ev = s.get("eval", {})
    sweep = ", ".join("none" if h is None else f"{h:g}" for h in ev.get("height_sweep", []))
    rows = [
        ("scenes", ", ".join(s.get("scenes", [])), ""),
        ("seeds", ", ".join(str(x) for x in s.get("seeds", [])), "trajectory, odometry noise and range noise"),
        ("sensor", s.get("sensor", ""), "simulated range sensor (docs/episodes.md)"
         + ("; recorded logs (carmen:) keep their own laser, and their seeds draw only the odometry "
            "noise (docs/benchmark.md)" if any(str(x).startswith("carmen:") for x in s.get("scenes", [])) else "")),
        ("odometry noise", s.get("noise", ""), _noise_help(str(s.get("noise", "")))),
        ("trajectory length", "whole trajectory" if s.get("max_length_m") is None else f"cut at {s['max_length_m']:g} m",
         ""),
        ("map resolution", f"{s.get('map_resolution', 0):g} m per cell", "ground-truth occupancy grid"),
        ("coverage radius", f"{ev.get('coverage_radius', 0):g} m", "the paper's value is not known"),
        ("consistency delta", f"{ev.get('consistency_delta', 0):g} m", "the paper's value is not known"),
        ("outlier size", f"components under {ev.get('min_component_size', 4)} vertices", "not counted"),
        ("navigation pairs", f"{ev.get('nav_pairs', '')}, seed {ev.get('seed', '')}", "per case"),
        ("unknown cells", f"count as {ev.get('unknown_as', '')}", "for every metric"),
        ("inflation", f"robot radius {ev.get('robot_radius', 0):g} m" if ev.get("inflate") else "none",
         "of obstacles, for ground-truth paths and the graph's edges in navigation"),
        ("height thresholds", sweep + " m", "3D graphs only; none = all vertices"),
        ("vertices outside the map", str(ev.get("outside_vertices", "")), "allow: scored, their edges count as crossing"),
    ]
    for method, params in (s.get("method_params") or {}).items():
        rows.append((f"parameters of {method}", ", ".join(f"{k}={v}" for k, v in params.items()), ""))
    return [[_e(a), _e(b), _e(c)] for a, b, c in rows]


def _conditions(s: dict) -> str:
    noise = _e(s.get("noise", "paper"))
    items = {"gt": "<b>gt</b>: the mapper is given ground-truth poses (<code>--poses gt</code>).",
             "paper": f"<b>paper</b>: the mapper is given odometry with the <code>{noise}</code> noise model "
                      "(<code>--poses odom</code>); the vertices' true positions are reconstructed from the ground-truth "
                      "and odometry poses at each vertex's anchor time."}
    return "<ul>" + "".join(f"<li>{items.get(c, _e(c))}</li>" for c in s.get("conditions", [])) + "</ul>"


def _notes(rows: list[dict], s: dict, methods: dict) -> list[str]:
    notes = []
    n = max((r["scenes"] for r in rows), default=0)
    notes.append(f"Means are over scenes (each scene's value averaged over its seeds first). The intervals are 95% "
                 f"percentile bootstrap intervals of the mean over {n} scene{'s' if n != 1 else ''}: with so few "
                 "scenes they are too narrow and only hint at the spread; they are no significance test. "
                 "An interval [x, x] means every scene gave the same value." if n < 10 else
                 f"Intervals: 95% percentile bootstrap of the mean over {n} scenes.")
    by_method: dict[str, dict[str, dict]] = {}
    for r in rows:
        by_method.setdefault(r["method"], {})[r["condition"]] = r
    for method, conds in by_method.items():
        _, from_gt = methods.get(method, ("", False))
        if from_gt:
            notes.append(f"<b>{_e(method)}</b> uses no poses: it recognises places by appearance, and its vertices "
                         "are given their ground-truth positions at their anchor times. Its rows for the two "
                         "conditions are therefore the same by construction.")
        elif len(conds) > 1 and len({tuple(round(c[m].mean, 9) if c[m].n else None for m in TABLE_METRICS)
                                     for c in conds.values()}) == 1:
            notes.append(f"<b>{_e(method)}</b> gives identical values in every condition.")
    if any(r["components"].n and r["components"].mean == 0 for r in rows):
        notes.append("A components value of <span class='zero'>0</span> means no component reached the outlier "
                     "size: only fragments are left. It is the worst value, although lower is better otherwise.")
    return notes


def _suite_of(scenes: list) -> str:
    """The built-in suite that holds every scene of the run, or ""."""
    from ..scenes.suite import SUITES

    return next((name for name, suite in SUITES.items()
                 if scenes and set(scenes) <= {sc.name for sc in suite}), "")


def report_html(rows, records, height_png, overlays, failed, spec) -> str:
    s = spec.get("spec", {})
    suite = _suite_of(s.get("scenes", []))
    ev = s.get("eval", {})
    methods = {m: _method_info(m) for m in s.get("methods", [])} or {r["method"]: _method_info(r["method"]) for r in rows}
    p = ["<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
         "<meta name='viewport' content='width=device-width, initial-scale=1'>",
         f"<title>topoeval benchmark{': ' + _e(suite) if suite else ''}</title><style>{CSS}</style></head><body>",
         f"<h1>topoeval benchmark{': ' + _e(suite) if suite else ''}</h1>",
         f"<p>topoeval {_e(spec.get('topoeval_version', ''))}, profile {_e(s.get('profile', ''))}, started "
         f"{_e(spec.get('started', ''))}: {len(s.get('scenes', []))} scenes × {len(s.get('methods', []))} methods × "
         f"{len(s.get('conditions', []))} conditions × {len(s.get('seeds', []))} seeds. "
         "Definitions, defaults and choices: docs/methodology.md and docs/benchmark.md of topoeval.</p>",
         "<p><a href='#summary'>summary</a> · <a href='#metrics'>metrics</a> · <a href='#settings'>settings</a> · "
         "<a href='#per-scene'>per scene</a> · <a href='#height'>height thresholds</a> · "
         "<a href='#overlays'>overlays</a> · <a href='#failed'>failed cases</a></p>"]

    p.append("<h2 id='summary'>Summary</h2>")
    p.append("<p>Each cell: mean ± standard deviation over scenes, below it the 95% bootstrap interval of the mean. "
             "↑ higher is better, ↓ lower is better.</p>")
    head = ["method", "condition", "scenes"] + [_label(m) for m in TABLE_METRICS]
    body = []
    for r in rows:
        failed_n = f"<br><span class='fail nw'>{r['failed']} failed</span>" if r["failed"] else ""
        cells = [_e(r['method']), _e(r["condition"]), f"{r['scenes']}{failed_n}"]
        for m in TABLE_METRICS:
            st = r[m]
            zero = m == "components" and st.n and st.mean == 0
            mean = f"<span class='{'nw zero' if zero else 'nw'}'>{_fmt(st.mean, m)} ± {_fmt(st.std, m)}</span>"
            cells.append(f"{mean}<br><span class='nw ci'>[{_fmt(st.ci_low, m)}, {_fmt(st.ci_high, m)}]</span>")
        body.append(cells)
    p.append(_table(head, body))
    p += [f"<p class='note'>{n}</p>" for n in _notes(rows, s, methods)]

    p.append("<h2 id='metrics'>Metrics</h2><dl class='defs'>")
    fill = {"min_component_size": ev.get("min_component_size", 4), "coverage_radius": ev.get("coverage_radius", 0),
            "consistency_delta": ev.get("consistency_delta", 0), "nav_pairs": ev.get("nav_pairs", ""),
            "seed": ev.get("seed", "")}
    for m in TABLE_METRICS:
        info = METRICS[m]
        p.append(f"<dt>{_e(info.label)} — {_e(UNITS.get(info.unit, info.unit))}, {_e(info.better)} is better</dt>"
                 f"<dd>{_e(DEFINITIONS[m].format(**fill))}</dd>")
    p.append("</dl><p>Every metric is computed on the vertices' ground-truth positions, projected to the floor "
             "(consistency also uses the method's own positions). The graphs of 3D mappers are scored with all "
             "their vertices; the height-threshold section shows them cut at each height.</p>")
    p.append("<h3>Conditions</h3>" + _conditions(s))
    p.append("<h3>Methods</h3><ul>" + "".join(
        f"<li><b>{_e(m)}</b>{': ' + _e(d) if d else ''}</li>" for m, (d, _) in methods.items()) + "</ul>")
    p.append("<h2 id='settings'>Settings</h2>")
    p.append(_table(["setting", "value", "note"], _settings(s), "left"))

    p.append("<h2 id='per-scene'>Per scene</h2><p>Each scene's value, averaged over its seeds; "
             "columns are method (condition).</p>")
    for m in TABLE_METRICS:
        cols, scenes, values = scene_table(records, m)
        p.append(f"<h3>{_label(m)} per scene</h3>")
        body = [[_e(sc)] + [(f"<span class='zero'>{_fmt(v, m)}</span>" if m == "components" and v == 0 else _fmt(v, m))
                            for v in row] for sc, row in zip(scenes, values)]
        p.append(_table(["scene"] + [_e(c) for c in cols], body))

    if height_png:
        uri, w, h = encode_image(height_png, 1600)
        p.append("<h2 id='height'>Height thresholding of 3D graphs</h2>")
        p.append("<p>Vertices more than h above the floor are dropped (an edge needs both ends) before every metric is "
                 "computed; means over scenes. Dotted lines: no threshold. Click to enlarge.</p>")
        p.append(_figure("fig-height", uri, w, h, "Components, coverage, P_obstacle and Success of the 3D graphs against "
                         "the height threshold", "Metrics of the 3D graphs against the height threshold h.", "height",
                         " wide"))
    else:
        p.append("<h2 id='height'>Height thresholding of 3D graphs</h2><p>No 3D graph in this run.</p>")

    p.append("<h2 id='overlays'>Graph overlays</h2>")
    if overlays:
        p.append("<p>Each graph on its scene's map (click to enlarge). Main component blue, other components in other "
                 "colours, outlier fragments grey; red: edges crossing an obstacle; orange: free space the main "
                 "component does not cover; dashed: the ground-truth trajectory; × and +: start and goal of failed "
                 f"navigation pairs (at most {_max_failed()} per figure; the legend gives the total).</p><div class='grid'>")
        for i, (r, png) in enumerate(overlays):
            v = r["values"]
            uri, w, h = encode_image(png)
            cap = (f"{r['scene']} · {r['method']} · {r['condition']} (seed {r.get('seed', 0)}): components "
                   f"{v['components']}, coverage {v['coverage']:.2f}, P_obstacle {v['p_obstacle']:.2f}, "
                   f"success {v['success']:.2f}, SPL {v['spl']:.2f}")
            p.append(_figure(f"fig-ov-{i}", uri, w, h, f"Graph of {r['method']} on {r['scene']}, {r['condition']} "
                             "condition, drawn on the map", _e(cap), "overlays"))
        p.append("</div>")
    else:
        p.append("<p>No overlays were drawn.</p>")

    p.append(f"<h2 id='failed'>Failed cases ({len(failed)})</h2>")
    if failed:
        p.append("<ul>" + "".join(f"<li class='fail'>{_e(r['case'])}: {_e(r.get('stage'))}: {_e(r.get('error'))}</li>"
                                  for r in failed) + "</ul>")
    else:
        p.append("<p>none</p>")
    p.append("</body></html>")
    return "\n".join(p)


def _max_failed() -> int:
    from ..plot import MAX_FAILED

    return MAX_FAILED

