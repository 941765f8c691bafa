"""The physics layer: every force law, table evaluation and event guard, written once.

Each module holds a function's numpy reference form (flat arrays, one entry per element,
any batch shape: what the scipy path, the outputs and the rattle metrics call) and, next to
it, its compiled twin ``<name>_jit`` (scalars of one element: what engine_model/compiled
calls from its loop). tests/test_physics_parity.py checks each pair against each other.

- contact.py: contact-element laws (states, spring-damper and elastobacklash forces,
  energy, dissipated power, stiffness variation, cam lift, event guards);
- tables.py: periodic cubic splines (value, slope, mean) and the cubic Hermite extremes
  of the graze check;
- loads.py: load torques (constant, table, harmonics) and prescribed drive motion.
"""
