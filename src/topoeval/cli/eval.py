"""`topoeval eval`: score one or several graphs on one map and print the metric table."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Optional

import typer

from . import _inputs as opt
from ._common import console, out

GRAPHS = typer.Option(..., "--graph", "-g", help="Graph file (format detected from its content). Repeat it to compare "
                      "several graphs on the same map: one table, a column per graph.")
EST_MANY = typer.Option(None, "--est-traj", help="The method's own trajectory (TUM): once for every graph, or once per "
                        "--graph, in the same order.")
REGION = typer.Option(None, "--region", help="The free region coverage and navigation score: auto, largest, all, a "
                      "region number (1 = the largest) or a point x,y in metres (the same as --set region=...).")


def _notes(result) -> list[str]:
    d = result.diagnostics
    notes = [
        f"reconstruction: {d['reconstruction']['mode']}",
        f"component sizes: {d['components']['sizes'][:10]}{' ...' if len(d['components']['sizes']) > 10 else ''}",
        f"edges crossing obstacles: {d['p_obstacle']['blocked_count']}",
        f"failed pairs by reason: {d['navigation']['failure_reasons'] or 'none'}",
    ]
    if d["height"]["threshold"] is not None:
        notes.append(f"height threshold {d['height']['threshold']} m kept {d['height']['kept_vertices']} vertices")
    return notes


def _region_note(result) -> str:
    r = result.diagnostics.get("region", {})
    if not r:
        return ""
    which = "all regions" if r["setting"] == "all" else (
        "region " + ", ".join(str(i) for i in r["scored"]) if len(r["scored"]) <= 5 else f"{len(r['scored'])} regions")
    return (f"scored free space: {which} ({r['chosen']}), {r['share']:.0%} of the map's free space; "
            f"the map has {r['regions']} free region{'s' if r['regions'] != 1 else ''} of at least 0.25 m^2")


def _value(v) -> str:
    return f"{v:d}" if isinstance(v, int) else f"{v:.4f}"


def print_result(result) -> None:
    print_results([result], [Path(result.inputs.get("graph", "graph")).name])


def print_results(results: list, names: list[str]) -> None:
    """One table: a row per metric, a column per graph."""
    from rich.markup import escape
    from rich.table import Table

    names = [escape(n) for n in names]  # file names are text, not Rich markup ("[1]" would vanish)
    title = "topoeval: " + (names[0] if len(names) == 1 else f"{len(names)} graphs")
    table = Table(title=title)
    table.add_column("metric")
    for name in (["value"] if len(names) == 1 else names):
        table.add_column(name, justify="right")
    table.add_column("unit")
    table.add_column("better is")
    rows = [r.table() for r in results]
    for i, (label, _, unit, better) in enumerate(rows[0]):
        table.add_row(label, *(_value(r[i][1]) for r in rows), unit, better or "-")
    out.print(table)
    region = _region_note(results[0])
    if region:
        out.print(f"  {region}")
    for name, result in zip(names, results):
        if len(results) > 1:
            out.print(f"  {name}:")
        for n in _notes(result):
            out.print(f"  {'  ' if len(results) > 1 else ''}{n}")


def column_names(paths: list[Path]) -> list[str]:
    """A name per graph for the table and the result files: its file stem, with its position
    (1-based) appended when another graph has the same stem."""
    stems = [p.stem or p.name for p in paths]
    return [s if stems.count(s) == 1 else f"{s}-{i + 1}" for i, s in enumerate(stems)]


def register(app: typer.Typer) -> None:
    from ._common import help_option

    @app.command("eval", add_help_option=False)
    def eval_cmd(
        map: Path = opt.MAP,
        graph: list[Path] = GRAPHS,
        graph_format: Optional[str] = opt.GRAPH_FORMAT,
        graph_option: Optional[list[str]] = opt.GRAPH_OPTION,
        gt_traj: Optional[Path] = opt.GT,
        est_traj: Optional[list[Path]] = EST_MANY,
        config: Optional[Path] = opt.CONFIG,
        set_: Optional[list[str]] = opt.SET,
        region: Optional[str] = REGION,
        out_path: Optional[Path] = typer.Option(None, "--out", "-o", help="Write the result JSON here; with several "
                                                "graphs, a folder that gets one <graph name>.json per graph."),
        resolution: Optional[float] = opt.RESOLUTION,
        origin: Optional[str] = opt.ORIGIN,
        grey_as: str = opt.GREY,
        free_thresh: Optional[float] = opt.FREE_T,
        occupied_thresh: Optional[float] = opt.OCC_T,
        _help: bool = help_option(),
    ) -> None:
        """Evaluate graphs on a ground-truth map: every metric of the paper, with diagnostics.

        Several --graph options give one table with a column per graph; the ground truth (scored
        region, navigation pairs and their shortest paths) is computed once for all of them.

        Example: topoeval eval --map ex/map.yaml --graph ex/graph.json --gt-traj ex/gt.tum --est-traj ex/est.tum
        """
        from .._io import check_output_dir, check_output_file
        from ..errors import TopoevalError
        from ..metrics import build_ground_truth, evaluate
        from ..trajectory import read_tum

        graphs = list(graph)
        ests = list(est_traj or [])
        if len(ests) not in (0, 1, len(graphs)):
            raise TopoevalError(f"--est-traj given {len(ests)} times for {len(graphs)} graphs: give it once for all "
                                f"of them or once per --graph")
        overrides = list(set_ or [])
        if region is not None:
            given = [s.split("=", 1)[1].strip() for s in overrides if s.split("=", 1)[0].strip() == "region" and "=" in s]
            if given and any(g != region for g in given):
                raise TopoevalError(f"--region {region} and --set region={given[-1]} are the same setting; give one")
            overrides.append(f"region={region}")
        names = column_names(graphs)
        if out_path:  # before any work: a result that cannot be written is found out now
            if len(graphs) == 1:
                check_output_file(out_path, "result file")
            else:
                check_output_dir(out_path, "results folder")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                occ_map, g, gt, est, cfg, inputs = opt.load_inputs(
                    map, graphs[0], graph_format, gt_traj, ests[0] if ests else None, config, overrides, resolution,
                    origin, grey_as, free_thresh, occupied_thresh, graph_option)
                loaded = [(g, est, inputs)]
                for i, path in enumerate(graphs[1:], 1):
                    gi, options = opt.load_graph_input(path, graph_format, graph_option)
                    e_path = ests[i] if len(ests) > 1 else (ests[0] if ests else None)
                    ei = est if len(ests) <= 1 else read_tum(e_path)
                    loaded.append((gi, ei, {**inputs, "graph": str(path), "graph_options": options,
                                            "est_trajectory": str(e_path) if e_path else None}))
                with console.status("evaluating"):
                    truth = build_ground_truth(occ_map, cfg, gt) if len(loaded) > 1 else None
                    results = [evaluate(gi, occ_map, gt, ei, cfg, inputs=inp, ground_truth=truth)
                               for gi, ei, inp in loaded]
            finally:
                seen = set()
                for w in caught:
                    if str(w.message) not in seen:
                        seen.add(str(w.message))
                        typer.echo(f"warning: {w.message}", err=True)
        print_results(results, [Path(graphs[0]).name] if len(graphs) == 1 else names)
        if out_path:
            if len(graphs) == 1:
                results[0].save(out_path)
                out.print(f"result written to {out_path}")
            else:
                for name, result in zip(names, results):
                    result.save(Path(out_path) / f"{name}.json")
                out.print(f"{len(results)} results written to {out_path}/ ({', '.join(n + '.json' for n in names)})")
