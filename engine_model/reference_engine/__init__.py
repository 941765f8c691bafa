"""The open reference engine: a 12.7 l inline-six's timing gear train with its camshaft,
valvetrain, FIP, accessories and crank speed fluctuation, as a library.

Its source is the train specification urdf/timing_train_i6.toml: ``spec`` reads it and holds
what only the table generators need (with sources); ``crank_train``, ``fip_pump`` and
``valvetrain`` the physical models, ``layout`` and ``geometry`` the gear placement, backlash
and stiffnesses, ``tables`` the load and lift tables, ``engine_urdf`` (with ``statics``) the
model file's writer, which builds any train spec with a camshaft (``engine_model.spec`` calls
it), ``valvetrain_urdf`` a test model of valve groups alone, ``files`` the files written into a
project folder, ``markdown`` the parameter tables of docs/timing-train.md.
``tools/make_timing_train.py`` is the command that writes urdf/timing_train_i6.urdf and
torques/; docs/timing-train.md explains every value.

The names below are imported on first use, so that the general pieces (``layout``,
``valvetrain``) that ``engine_model.spec`` uses load without reading the engine's spec.
"""
import importlib

_WHERE = {"build_urdf": "build", "MODEL": "files", "out_of_date": "files", "outputs": "files",
          "write_outputs": "files", "backlash_iso_tr_10064": "layout", "place_gear": "layout",
          "urdf_text": "files", "valve_group_model": "valvetrain_urdf"}

__all__ = list(_WHERE)


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
