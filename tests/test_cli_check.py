"""``engine-model check``'s mass-matrix line: whether M depends on the configuration and
which loop runs the model, against what the loops do with it (a short run of each)."""
from __future__ import annotations

import re
import warnings

from click.testing import CliRunner

from engine_model.cli import main
from engine_model.compiled import integrate_compiled
from engine_model.integrate import SolverSettings
from engine_model.loader import load_model
from engine_model.system import build_system
from test_absorber_compiled import absorbed_pair

from conftest import URDF


def check_line(path, start: str) -> str:
    result = CliRunner().invoke(main, ["check", str(path)])
    assert result.exit_code == 0, result.output
    lines = [line.strip() for line in result.output.splitlines() if line.strip().startswith(start)]
    assert len(lines) == 1, result.output
    return lines[0]


def backend_of(path) -> str:
    """What the compiled backend ran for 0.1 ms of the model (run.stats['backend'])."""
    with warnings.catch_warnings():       # gears in one mesh only: said, and fine here
        warnings.simplefilter("ignore")
        sys_ = build_system(load_model(path))
    return integrate_compiled(sys_, 0.0, 1e-4, SolverSettings()).stats["backend"]


def test_a_pair_without_pendulums_has_a_constant_mass_matrix():
    assert check_line(URDF / "gear_pair_backlash.urdf", "mass matrix") == "mass matrix constant"


def test_an_absorber_model_is_configuration_dependent_and_runs_compiled(tree):
    """The pendulums' angles enter only the block of the gear that carries them: its
    bearings, its rotation and the three pivots (the subtree of g2), one planar tree."""
    path = absorbed_pair(tree)
    assert check_line(path, "mass matrix") == (
        "mass matrix configuration-dependent in 1 planar block (g2_x, g2_y, g2_rot, "
        "g2_pendulum1_pivot, g2_pendulum2_pivot, g2_pendulum3_pivot): the compiled backend "
        "runs the model, solving the block per right-hand side")
    assert check_line(path, "nominal speeds").startswith(
        "nominal speeds (rad/s): g1_rot -100, g2_rot 50, g2_pendulum1_pivot 0")
    assert backend_of(path) == "compiled"


def test_a_varying_block_that_is_not_planar_is_said_to_run_on_scipy(tree):
    """test_absorber_compiled's tilted pivot (without the <em:absorber> element, which would
    refuse it): the line names the joint and the scipy path, as the run's backend does."""
    path = absorbed_pair(tree)
    text = path.read_text()
    start = text.index('<joint name="g2_pendulum2_pivot"')
    end = text.index("</joint>", start)
    tilted = text[start:end].replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0.6 0.8"/>')
    path.write_text(re.sub(r"<em:absorber[^>]*/>", "", text[:start] + tilted + text[end:]))
    note = ("joint 'g2_pendulum2_pivot': its axis is not normal to the plane of the rotations "
            "of its varying mass block (not planar)")
    assert check_line(path, "mass matrix") == (
        f"mass matrix configuration-dependent, not in planar blocks ({note}): the compiled "
        f"backend hands the run to scipy")
    backend = backend_of(path)
    assert backend.startswith("scipy") and backend.endswith(f": {note})")
