"""``compiled``: numba's njit with the project's options, or the plain function without numba.

The physics modules define their compiled twins with it, so that they import (and their
numpy reference forms work) where numba is not installed; the twins are then ordinary
Python functions of scalars with the same arithmetic.
"""
from __future__ import annotations

try:
    from numba import njit
except ImportError:          # numba is optional: the scipy backend does not need it
    njit = None


def compiled(inline: bool = False):
    """``@compiled()``: njit(cache=True, error_model="numpy"); ``inline=True`` inlines the
    function into its callers at numba IR level (no call, no reference counting of the
    arrays it is handed)."""
    def wrap(function):
        if njit is None:
            return function
        options = dict(cache=True, error_model="numpy")
        if inline:
            options["inline"] = "always"
        return njit(**options)(function)
    return wrap
