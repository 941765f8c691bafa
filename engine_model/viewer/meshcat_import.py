"""The viewer's one way to import meshcat (the ``viewer`` extra), with a clear error where it
is missing; importing this module imports no meshcat."""
from __future__ import annotations

import warnings

from ..errors import EngineModelError


def import_meshcat():
    """meshcat, with its animation and geometry modules; an EngineModelError naming the
    extra to install where it is missing. (meshcat's package imports its zmq server, whose
    pyzmq DeprecationWarning is not ours to show.)"""
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="zmq.eventloop.ioloop is deprecated",
                                    category=DeprecationWarning)
            import meshcat
            import meshcat.animation
            import meshcat.geometry
    except ImportError:
        raise EngineModelError("the viewer needs meshcat: pip install 'engine-model[viewer]'"
                               ) from None
    return meshcat
