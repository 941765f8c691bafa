"""The open reference engine: a 12.7 l inline-six's timing gear train with its camshaft,
valvetrain, FIP, accessories and crank speed fluctuation, as a library.

``spec`` holds every number (with its source), ``crank_train``, ``fip_pump`` and
``valvetrain`` the physical models, ``layout`` and ``geometry`` the gear placement, backlash
and stiffnesses, ``tables`` the load and lift tables, ``urdf`` (with ``urdf_parts``,
``valvetrain_urdf`` and ``statics``) the model file, ``files`` the files written into a
project folder, ``markdown`` the parameter tables of docs/timing-train.md.
``tools/make_timing_train.py`` is the command that writes urdf/timing_train_i6.urdf and
torques/; docs/timing-train.md explains every value.
"""
from .files import MODEL, out_of_date, outputs, write_outputs
from .layout import backlash_iso_tr_10064, place_gear
from .urdf import urdf_text
from .valvetrain_urdf import valve_group_model

__all__ = ["MODEL", "out_of_date", "outputs", "write_outputs", "backlash_iso_tr_10064",
           "place_gear", "urdf_text", "valve_group_model"]
