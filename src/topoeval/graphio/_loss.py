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
