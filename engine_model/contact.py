"""Old import path of the contact-element laws, now in engine_model.physics.contact.

Kept for importers (integrate.py, system.py, tools/) until the lead moves them; the old
"mesh" names are aliases of the contact-element ones.
"""
from __future__ import annotations

from .physics.contact import (ELASTOBACKLASH, LAW_CODES, LAW_NAMES, THESIS,  # noqa: F401
                              contact_dissipated_power, contact_force,
                              contact_potential_energy, contact_state, guards, select_flank,
                              spring_force)

mesh_force = contact_force
mesh_potential_energy = contact_potential_energy
mesh_dissipated_power = contact_dissipated_power
