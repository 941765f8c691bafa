"""The compiled backend: integrate.py's hybrid integrator in a numba-compiled loop.

    from engine_model.compiled import integrate_compiled
    traj = integrate_compiled(sys, 0.0, 0.2, SolverSettings())    # same Trajectory

or ``em.simulate(model, t_end, backend="compiled")``. scipy's solve_ivp machinery spends
tens of microseconds of Python per step; here the DOP853 steps, the event location and the
recording all run compiled, and the scipy path stays the reference that tests compare
against (docs/performance.md). Needs numba (the ``fast`` extra); compiled code is cached
in ``__pycache__`` so that only the first process on a machine compiles.

Modules, each importing only the ones before it: layout.py (the packed model's buffers,
status codes), pack.py (System -> those buffers), dynamics.py (kinematics, right-hand
side), dop853.py (the stepper, dense output), events.py (guards, graze check, event
location), kernels.py (the loop, recording), integrator.py (the Python wrapper: settings,
messages, Trajectory).
"""
from __future__ import annotations

from .integrator import integrate_compiled

__all__ = ["integrate_compiled"]
