"""drape's exceptions. Every one is a `DrapeError` and also the built-in exception a Python user would
catch for that kind of mistake, so `except ValueError` keeps working around drape calls."""

from __future__ import annotations


class DrapeError(Exception):
    """The base of every error drape raises. The message is drape's own (the same text as in Rust and in
    the `drape` command line): what is wrong, where, and how to fix it."""


class MeshError(DrapeError, ValueError):
    """A mesh was rejected: drape-mesh's validation (index out of range, repeated vertex, degenerate
    triangle, non-manifold edge, ...), a generator's parameters, or an OBJ file's content."""


class SceneError(DrapeError, ValueError):
    """A scene (file or text) or a `Model`'s energy list was rejected: `FILE:LINE:COL: message`."""


class InputError(DrapeError, ValueError):
    """An argument of the wrong shape or length, a NaN or infinite entry, or an impossible value."""


class DtypeError(DrapeError, TypeError):
    """An array of a dtype drape cannot read as real numbers (object, complex, bool, strings)."""


class EvalError(DrapeError, ArithmeticError):
    """An energy or derivative could not be evaluated (a non-finite element, an inverted triangle)."""


class SolveError(DrapeError, RuntimeError):
    """A time step or a static solve failed (Newton, the linear solver, an explicit blow-up)."""


class FileError(DrapeError, OSError):
    """A file could not be read or written."""


__all__ = [
    "DrapeError",
    "MeshError",
    "SceneError",
    "InputError",
    "DtypeError",
    "EvalError",
    "SolveError",
    "FileError",
]
