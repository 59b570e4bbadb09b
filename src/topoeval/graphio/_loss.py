"""Warnings of writers whose format cannot hold everything a graph has."""

from __future__ import annotations

import warnings

import numpy as np

from ..graph import TopoGraph


class LossWarning(UserWarning):
    """A graph written to a format that drops some of its content."""


def warn_dropped_times(graph: TopoGraph, path: object, fmt: str) -> None:
    """Warn when `graph` has anchor times that format `fmt` cannot hold."""
    n = int(np.sum(np.isfinite(graph.anchor_times)))
    if n:
        warnings.warn(f"{path}: {fmt} cannot hold anchor times; the {n} of {graph.num_vertices} vertices that have one "
                      f"lose it (a graph in the estimate frame then cannot be evaluated: write topoeval, node-link, "
                      f"graphml, csv or prism instead)", LossWarning, stacklevel=3)


def warn_dropped_attributes(graph: TopoGraph, path: object, fmt: str, kept: tuple[str, ...] = ()) -> None:
    """Warn when `graph` has vertex attributes (other than `kept`), edge attributes or edge weights that
    format `fmt` cannot hold."""
    vkeys = sorted({k for a in graph.vertex_attrs for k in a} - set(kept))
    ekeys = sorted({k for a in graph.edge_attrs for k in a})
    lost = [f"vertex attributes {', '.join(vkeys)}"] if vkeys else []
    lost += [f"edge attributes {', '.join(ekeys)}"] if ekeys else []
    if np.isfinite(graph.weights).any():
        lost.append("edge weights")
    if lost:
        warnings.warn(f"{path}: {fmt} cannot hold {'; '.join(lost)}: they are dropped (write topoeval, node-link, "
                      f"graphml or csv to keep them)", LossWarning, stacklevel=3)
