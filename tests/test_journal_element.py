"""The <em:journal> element: a gear's two bearing joints coupled into a journal bearing
with clearance (engine_model/journal_bearing.py): what the reader accepts, prints and refuses.
Its dynamics: tests/test_journal_dynamics.py."""
from __future__ import annotations

import pytest

import engine_model as em
from engine_model.errors import ModelError

FILM = dict(viscosity=0.01, length=0.02, diameter=0.05, clearance=50e-6)
OMEGA = 300.0                # rad/s, the journal's speed (bushing fixed)


def journal_urdf(load: float, *, film: bool = True, journal: str | None = None,
                 contact_damping: float = 200.0, y0: float = -5e-6, vx0: float = 0.0,
                 x0: float = 0.0) -> str:
    """A 0.5 kg gear on x, y bearing joints, turned at OMEGA by a drive, in a bushing of
    50 um radial clearance, loaded by a steady force -load on y."""
    law = (f'law="short_bearing" viscosity="{FILM["viscosity"]}" length="{FILM["length"]}" '
           f'diameter="{FILM["diameter"]}"' if film else "")
    element = journal if journal is not None else (
        f'<em:journal joints="g_x g_y" clearance="{FILM["clearance"]}" {law} '
        f'contact_stiffness="1e9" contact_damping="{contact_damping}"/>')
    inertial = ('<inertial><origin xyz="0 0 0"/><mass value="{m}"/><inertia ixx="1e-4" '
                'iyy="1e-4" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>')
    return f"""<?xml version="1.0"?>
<robot name="journal" xmlns:em="urn:engine-model:gear-train:1">
  <link name="world"/>
  <link name="g_cx"/>
  <link name="g_cy"/>
  <link name="g">{inertial.format(m=0.5, i=2e-4)}</link>
  <joint name="g_x" type="prismatic"><parent link="world"/><child link="g_cx"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1e9" velocity="1e3"/></joint>
  <joint name="g_y" type="prismatic"><parent link="g_cx"/><child link="g_cy"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1e9" velocity="1e3"/></joint>
  <joint name="g_rot" type="continuous"><parent link="g_cy"/><child link="g"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/></joint>
  {element}
  <em:drive joint="g_rot" speed="{OMEGA}"/>
  <em:load name="W" joint="g_y" torque="{-load}"/>
  <em:initial joint="g_y" position="{y0}"/>
  <em:initial joint="g_x" position="{x0}" velocity="{vx0}"/>
</robot>
"""


def model(tmp_path, *args, **kwargs):
    path = tmp_path / "journal.urdf"
    path.write_text(journal_urdf(*args, **kwargs))
    return em.load_model(path)


@pytest.mark.parametrize("journal, message", [
    ('<em:journal joints="g_x" clearance="5e-5" contact_stiffness="1e9"/>',
     "journal on 'g_x': joints must name two prismatic joints (x y), got 1"),
    ('<em:journal joints="g_x g_rot" clearance="5e-5" contact_stiffness="1e9"/>',
     "journal on 'g_x g_rot': joint 'g_rot' is continuous, not prismatic"),
    ('<em:journal joints="g_x g_y" clearance="-5e-5" contact_stiffness="1e9"/>',
     "journal on 'g_x g_y': clearance must be > 0 m, got -5e-05"),
    ('<em:journal joints="g_x g_y" clearance="5e-5" contact_stiffness="1e9" law="ocvirk"/>',
     "journal on 'g_x g_y': law must be one of none, short_bearing, got 'ocvirk'"),
    ('<em:journal joints="g_x g_y" clearance="5e-5" contact_stiffness="1e9" '
     'law="short_bearing" viscosity="0" length="0.02" diameter="0.05"/>',
     "journal on 'g_x g_y': viscosity must be > 0 Pa s, got 0"),
    ('<em:journal joints="g_x g_y" clearance="5e-5" contact_stiffness="1e9" viscosity="0.01"/>',
     "journal on 'g_x g_y': viscosity needs law=\"short_bearing\""),
    ('<em:journal joints="g_x g_y" clearance="5e-5" contact_stiffness="1e9" '
     'law="short_bearing" viscosity="0.01" length="0.02" diameter="0.05" '
     'eccentricity_limit="1"/>',
     "journal on 'g_x g_y': eccentricity_limit must be > 0 and < 1 (the film is singular "
     "at e = c), got 1"),
    ('<em:journal joints="g_x g_y" clearance="5e-5" contact_stiffness="1e9" '
     'eccentricity_limit="0.9"/>',
     "journal on 'g_x g_y': eccentricity_limit needs law=\"short_bearing\""),
    ('<em:journal joints="g_x g_y" clearance="5e-5" contact_stifness="1e9"/>',
     "journal on 'g_x g_y': unknown attribute 'contact_stifness'; did you mean "
     "'contact_stiffness'?"),
])
def test_bad_journal_attributes(tmp_path, journal, message):
    text = journal_urdf(10.0, journal=journal)
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    line = next(n for n, t in enumerate(text.splitlines(), 1) if "<em:journal" in t)
    with pytest.raises(ModelError) as info:
        em.load_model(path)
    assert str(info.value) == f"{path}:{line}: {message}"


def test_check_prints_the_journal(tmp_path):
    text = model(tmp_path, 10.0).describe()
    assert ("journal g_x g_y: clearance 50 um, contact k = 1e+09 N/m, c = 200 N s/m, "
            "short-bearing film mu = 0.01 Pa s, L = 0.02 m, D = 0.05 m, held beyond eps 0.95, "
            "speed of g_rot") in text
