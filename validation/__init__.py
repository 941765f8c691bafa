"""Validation: the thesis' figures and a literature benchmark reproduced, each with its error.

``run_cases(Settings(...))`` runs the cases of docs/validation.md and returns their figures
of merit (``CaseResult.merits``); ``write_report`` turns them into validation/report.md.
``tools/validate.py`` is the command; tests/test_validation.py asserts the same merits on a
lighter variant (``Settings(light=True)``).

A plain package of the checkout, not part of the installed engine_model (as scipy keeps
its benchmarks apart): it reads urdf/ and torques/ of the checkout it sits in
(``common.CHECKOUT``) and the thesis-method peer from ../shared/baseline beside it.
Import it with the checkout on sys.path (tools/validate.py, tests/test_validation.py do).
"""
from .cases import CASES, Workspace, run_cases
from .common import CaseResult, Figure, Merit, ReferenceUnavailable, Settings
from .report import write_report

__all__ = ["CASES", "Workspace", "run_cases", "CaseResult", "Figure", "Merit",
           "ReferenceUnavailable", "Settings", "write_report"]
