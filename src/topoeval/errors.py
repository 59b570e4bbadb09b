"""The package's one base exception.

Every error a user can cause (a missing file, a malformed map, a graph with NaN positions) is a
`TopoevalError`; the CLI prints its message on one line and exits with code 1.
"""


class TopoevalError(Exception):
    """Base class for every error topoeval raises on bad input."""


class FormatError(TopoevalError):
    """A file exists but its content is not what its format requires."""


class InputError(TopoevalError):
    """Inputs are well-formed but inconsistent with each other (e.g. vertices outside the map)."""
