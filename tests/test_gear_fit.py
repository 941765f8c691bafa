"""Centre distance against gear data (issue 15), checked by an independent route.

Reference: the circumferential backlash on the operating pitch circle is what the pitch leaves
of the two tooth thicknesses there, j_wt = p_w - s_w1 - s_w2, with the tooth thickness at a
radius r (ISO 21771:2007, 5.4) s_r = 2 r (s / (2 r_ref) + inv(alpha) - inv(alpha_r)); the
backlash along the line of action is j_wt cos(alpha_w). The teeth are thinned so that the
nominal distance gives the nominal backlash; moving the centres then changes j by the route
here, which shares no formula with engine_model.gear_fit (that one uses
j(a) = j_0 + 2 (r_b1 + r_b2) (inv alpha_w(a) - inv alpha_w(a_0))).
"""
from __future__ import annotations

import math

import pytest

from engine_model.gear_fit import GearDisc, mesh_fit, tip_overlaps
from engine_model.gears import GearPair


def inv(a):
    return math.tan(a) - a


def backlash_by_thickness(z1, z2, m, alpha_deg, x1, x2, thinning, a):
    """j along the line of action at centre distance a, teeth thinned by `thinning` (each
    gear half of it, on the reference circle)."""
    alpha = math.radians(alpha_deg)
    r1, r2 = m * z1 / 2, m * z2 / 2
    s1 = math.pi * m / 2 + 2 * x1 * m * math.tan(alpha) - thinning / 2
    s2 = math.pi * m / 2 + 2 * x2 * m * math.tan(alpha) - thinning / 2
    alpha_w = math.acos((r1 + r2) * math.cos(alpha) / a)
    rw1, rw2 = r1 * math.cos(alpha) / math.cos(alpha_w), r2 * math.cos(alpha) / math.cos(alpha_w)
    sw1 = 2 * rw1 * (s1 / (2 * r1) + inv(alpha) - inv(alpha_w))
    sw2 = 2 * rw2 * (s2 / (2 * r2) + inv(alpha) - inv(alpha_w))
    pw = 2 * math.pi * rw1 / z1
    return (pw - sw1 - sw2) * math.cos(alpha_w)


def thinning_for(j0, z1, z2, m, alpha, x1, x2, a0):
    """The thinning that gives j0 at a0 (the reference is linear in the thinning)."""
    base = backlash_by_thickness(z1, z2, m, alpha, x1, x2, 0.0, a0)
    per = backlash_by_thickness(z1, z2, m, alpha, x1, x2, 1.0, a0) - base
    return (j0 - base) / per


@pytest.mark.parametrize("x1, x2", [(0.0, 0.0), (0.25, 0.4), (-0.2, 0.5)])
@pytest.mark.parametrize("da", [-40e-6, 15e-6, 120e-6])
def test_backlash_follows_the_centre_distance_by_the_involute_relation(x1, x2, da):
    z1, z2, m, alpha = 36, 60, 0.003, 20.0
    pair = GearPair(z1, z2, m, alpha, 0.025, x1, x2)
    a0 = pair.operating_center_distance
    j0 = 100e-6
    # the thinning that gives j0 at a0 (the reference is linear in the thinning)
    thinning = thinning_for(j0, z1, z2, m, alpha, x1, x2, a0)
    assert abs(backlash_by_thickness(z1, z2, m, alpha, x1, x2, thinning, a0) - j0) < 1e-15
    expected = backlash_by_thickness(z1, z2, m, alpha, x1, x2, thinning, a0 + da)
    fit = mesh_fit(pair, a0 + da, j0)
    # both are exact; they differ by the round-off of differences of O(0.1 m) numbers
    assert fit.backlash_operating == pytest.approx(expected, abs=1e-13)
    # and the linearisation 2 sin(alpha_w) da holds to second order in da
    assert fit.backlash_operating - j0 == pytest.approx(
        2 * math.sin(fit.operating_pressure_angle) * da, rel=5 * abs(da) / a0 + 1e-9)


def test_a_good_fit_has_no_problem_and_the_nominal_distance():
    pair = GearPair(36, 60, 0.003, 20.0, 0.025)
    fit = mesh_fit(pair, 0.144, 100e-6)
    assert fit.implied == pytest.approx(0.144, abs=1e-15)
    assert fit.problem() is None
    assert fit.backlash_operating == pytest.approx(100e-6, abs=1e-15)
    assert fit.contact_ratio == pytest.approx(pair.contact_ratio, rel=1e-12)


def test_each_impossible_layout_says_why():
    pair = GearPair(36, 60, 0.003, 20.0, 0.025)
    # 8 mm too far: the path of contact sqrt(ra1^2 - rb1^2) + sqrt(ra2^2 - rb2^2) - a sin(aw)
    # over the base pitch pi m cos(alpha), with the tips r + m, goes negative
    rb1, rb2 = 0.054 * math.cos(math.radians(20)), 0.09 * math.cos(math.radians(20))
    aw = math.acos((rb1 + rb2) / 0.152)
    eps = ((math.sqrt(0.057 ** 2 - rb1 ** 2) + math.sqrt(0.093 ** 2 - rb2 ** 2)
            - 0.152 * math.sin(aw)) / (math.pi * 0.003 * math.cos(math.radians(20))))
    assert mesh_fit(pair, 0.152, 100e-6).problem() == (
        "the frames put the centres 152 mm apart, the gear data imply 144 mm: the transverse "
        f"contact ratio would be {eps:.4f} (< 1)")
    assert mesh_fit(pair, 144.0, 100e-6).problem() == (
        "the frames put the centres 144000 mm apart, the gear data imply 144 mm: the positions "
        "look like millimetres (URDF lengths are in m)")
    assert mesh_fit(pair, 0.13, 100e-6).problem() == (
        "the frames put the centres 130 mm apart, the gear data imply 144 mm, inside the sum "
        "of the base radii (135.316 mm): the teeth cannot mesh")
    thin = thinning_for(100e-6, 36, 60, 0.003, 20.0, 0.0, 0.0, 0.144)
    for a in (0.1445, 0.1439):
        j = backlash_by_thickness(36, 60, 0.003, 20.0, 0.0, 0.0, thin, a) * 1e6
        assert mesh_fit(pair, a, 100e-6).problem() == (
            f"the frames put the centres {a * 1e3:g} mm apart, the gear data imply 144 mm: the "
            f"backlash would change from 100 to {j:.4g} um (more than half its value)")
    j = backlash_by_thickness(36, 60, 0.003, 20.0, 0.0, 0.0, thin, 0.1435) * 1e6
    assert mesh_fit(pair, 0.1435, 100e-6).problem() == (
        "the frames put the centres 143.5 mm apart, the gear data imply 144 mm: the teeth "
        f"interfere (backlash 100 um becomes {j:.4g} um)")


def test_tip_circles_of_gears_that_do_not_mesh_must_not_overlap():
    discs = [GearDisc("a", (0.0, 0.0), 0.0, 0.025, 0.057),
             GearDisc("b", (0.1, 0.0), 0.0, 0.025, 0.094),
             GearDisc("c", (0.1, 0.0), 0.04, 0.065, 0.094),     # another plane
             GearDisc("d", (0.0, 0.0), 0.02, 0.045, 0.005)]     # on a's shaft
    found = tip_overlaps(discs, meshing=set())
    assert [(a, b) for a, b, _ in found] == [("a", "b")]
    assert found[0][2] == pytest.approx(0.051)
    assert tip_overlaps(discs, meshing={frozenset("ab")}) == []


def test_the_rounding_of_printed_positions_keeps_the_nominal_backlash():
    """|a - a_0| <= ROUNDING_DISTANCE (1e-8 m: 9 printed digits on a train up to 1 m
    across are off by <= 2e-9 m) keeps j_0 bit for bit; beyond it the involute relation."""
    from engine_model.gear_fit import ROUNDING_DISTANCE
    pair = GearPair(36, 60, 0.003, 20.0, 0.025)
    a0 = pair.operating_center_distance
    for da in (4.3e-10, -ROUNDING_DISTANCE):
        assert mesh_fit(pair, a0 + da, 100e-6).backlash_operating == 100e-6
    fit = mesh_fit(pair, a0 + 3 * ROUNDING_DISTANCE, 100e-6)
    assert fit.backlash_operating - 100e-6 == pytest.approx(
        2 * math.sin(math.radians(20)) * 3 * ROUNDING_DISTANCE, rel=1e-6)
