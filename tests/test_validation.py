"""The validation report's claims (docs/validation.md, validation/report.md), asserted.

Each case runs once per module in its light variant (``Settings(light=True)``: the
convergence study over 0.02 s instead of 0.1 s, the Kahraman-Singh sweeps on 12 points
instead of 82; everything else as in the report) and each test checks one claim through the
case's figures of merit, with the report's tolerances. The peer (the thesis' method) is
imported from ../shared/baseline; cases that need it are skipped without it.
"""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:       # the checkout: its validation/ package (not in the wheel)
    sys.path.insert(0, str(ROOT))
from validation import ReferenceUnavailable, Settings, Workspace  # noqa: E402
from validation import cases  # noqa: E402


@pytest.fixture(scope="module")
def ws():
    return Workspace(Settings(light=True, jobs=2))     # the K&S up and down sweeps in parallel


@pytest.fixture(scope="module")
def with_peer(ws):
    try:
        ws.peer
    except ReferenceUnavailable as exc:
        pytest.skip(str(exc))
    return ws


def passes(result, *keys):
    """Assert that the named merits (all of the case's when none are named) pass."""
    merits = [result.merit(k) for k in keys] if keys else result.merits
    bad = [f"{m.key}: {m.quantity}: {m.value:.3g} (tolerance {m.tolerance_text()})"
           for m in merits if not m.passed]
    assert not bad, "\n".join(bad)


# --- 1. free linear pair vs thesis Appendix A (Figs 2.9-2.12) -----------------------------
@pytest.fixture(scope="module")
def linear_free(ws):
    return cases.linear_free(ws)


def test_bearing_displacements_and_velocities_match_appendix_a(linear_free):
    passes(linear_free, "fig2.9", "fig2.10", "deflection")


def test_early_transient_matches_appendix_a(linear_free):
    passes(linear_free, "fig2.11", "fig2.12")


# --- 2. loaded pairs vs the thesis' method (Figs 2.14-2.17, 3.7-3.10) ---------------------
@pytest.fixture(scope="module")
def loaded_pairs(with_peer):
    return cases.loaded_pairs(with_peer)


def test_linear_pair_under_load_matches_the_thesis_method(loaded_pairs):
    passes(loaded_pairs, *(f"linear:{n}" for n in ("2.14", "2.15", "2.16", "2.17")))


def test_backlash_pair_under_load_matches_the_thesis_method(loaded_pairs):
    passes(loaded_pairs, *(f"backlash:{n}" for n in ("3.7", "3.8", "3.9", "3.10")))


# --- 3. idler system, base and T1 + 20 deg (Figs 3.13-3.18) -------------------------------
@pytest.fixture(scope="module")
def idler(with_peer):
    return cases.idler(with_peer)


@pytest.mark.parametrize("phase", ["0", "20"])
def test_idler_gear_speeds_match_the_thesis_method(idler, phase):
    passes(idler, f"{phase}:speeds")


@pytest.mark.parametrize("phase", ["0", "20"])
def test_idler_mesh_forces_match_by_integral_and_pointwise_measures(idler, phase):
    passes(idler, f"{phase}:mean_force", f"{phase}:rms_force", f"{phase}:pointwise_force")


@pytest.mark.parametrize("phase", ["0", "20"])
def test_idler_contact_changes_match_the_thesis_method(idler, phase):
    passes(idler, f"{phase}:contact_count", f"{phase}:contact_times")


# --- 4. convergence ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def convergence(with_peer):
    return cases.convergence(with_peer)


def test_error_falls_with_rtol_down_to_the_references_accuracy(convergence):
    passes(convergence, "slope", "factor", "plateau")


def test_contact_change_counts_and_times_are_stable_over_rtol(convergence):
    passes(convergence, "pair_counts", "event_times", "idler_counts")


# --- 5. Kahraman & Singh (1990) ---------------------------------------------------------------
@pytest.fixture(scope="module")
def kahraman_singh(ws):
    return cases.kahraman_singh(ws)


def test_model_file_maps_to_the_papers_parameters(kahraman_singh):
    passes(kahraman_singh, "mapping")


def test_frequency_response_matches_an_independent_solution(kahraman_singh):
    passes(kahraman_singh, "amplitude", "sensitive_amplitude", "regimes_agree", "linear")


def test_softening_jump_and_hysteresis_band(kahraman_singh):
    passes(kahraman_singh, "band_exists", "band_agrees", "jump_agrees", "softening")


def test_no_single_and_double_sided_impact_regimes_all_appear(kahraman_singh):
    passes(kahraman_singh, "three_regimes")


def test_contact_only_mesh_damper_variant_matches_its_ode(kahraman_singh):
    passes(kahraman_singh, "contact_only", "contact_only_regime")


# --- 6. energy balance ------------------------------------------------------------------------
def test_damped_runs_balance_work_and_energy(ws):
    result = cases.energy(ws)
    passes(result, "pair", "idler", "kahraman_singh")

