"""Tests of the meshcat viewer (engine_model.viewer, engine-model play), one claim each:
the gear geometry against the involute's own definition, the drawn teeth interleaving, a
compound gear on a fixed joint turning with its shaft, the exaggeration against the mesh
deflection, the scene's node names, the server's sockets (their own addresses), and the
exported and live pages as a real browser (Debian's chromium) draws them, judged by their
pixels."""
from __future__ import annotations

import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import engine_model as em
from engine_model.errors import EngineModelError
from engine_model.viewer import flashes, geometry, layout, motion, scene as scene_mod

ROOT = Path(__file__).resolve().parents[1]
IDLER = ROOT / "urdf" / "idler_6dof.urdf"
CHROMIUM = Path("/usr/bin/chromium")


# ------------------------------------------------------------------------------ fixtures

@pytest.fixture(scope="module")
def idler_run(tmp_path_factory):
    """A 0.1 s run of the thesis' gear1 - idler - gear3 train, saved and read back."""
    path = tmp_path_factory.mktemp("viewer") / "idler.h5"
    em.save_run(em.simulate(em.load_model(IDLER), t_end=0.1), path)
    return em.load_run(path)


@pytest.fixture(scope="module")
def idler_scene(idler_run):
    return scene_mod.build_scene(idler_run)


@pytest.fixture(scope="session")
def chromium():
    """Debian's chromium; installed with tools/install_chromium.sh when missing and
    installable (root with apt-get, as in CI), else the browser tests are skipped."""
    if not CHROMIUM.exists() and os.geteuid() == 0 and shutil.which("apt-get"):
        subprocess.run(["bash", str(ROOT / "tools" / "install_chromium.sh")],
                       capture_output=True, timeout=900)
    if not CHROMIUM.exists():
        pytest.skip("/usr/bin/chromium is missing and could not be installed (needs root and "
                    "apt-get: tools/install_chromium.sh)")
    return CHROMIUM


def screenshot(browser: Path, url: str, out: Path, size=(900, 620)) -> np.ndarray:
    """Headless chromium's picture of ``url`` as an (h, w, 3) uint8 array. Its exit code
    says nothing about WebGL (a failed context renders an empty page), so callers judge the
    pixels. The network is cut off (every host name fails), so a page that needed one would
    show nothing."""
    from PIL import Image
    with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
        subprocess.run([str(browser), "--headless", "--no-sandbox", "--disable-gpu",
                        "--enable-unsafe-swiftshader", "--disable-background-networking",
                        "--disable-component-update", "--disable-sync", "--no-first-run",
                        "--host-resolver-rules=MAP * ~NOTFOUND",
                        f"--user-data-dir={profile}", "--virtual-time-budget=1500",
                        f"--window-size={size[0]},{size[1]}", f"--screenshot={out}", url],
                       capture_output=True, timeout=90, check=False)
    assert out.is_file(), f"chromium wrote no screenshot of {url}"
    return np.asarray(Image.open(out).convert("RGB"))


def devtools_screenshot(browser: Path, url: str, out: Path, size=(900, 620),
                        ready: str = "window.emReady === true", timeout: float = 60.0
                        ) -> np.ndarray:
    """The picture of ``url`` taken through the DevTools protocol once the page's JavaScript
    says ``ready`` (and half a second more for rendering). For pages on a live websocket,
    where --virtual-time-budget is unreliable (chromium's virtual time waits for the network,
    and sometimes never resumes)."""
    import asyncio
    import base64
    import json

    from PIL import Image
    from tornado.ioloop import IOLoop
    from tornado.websocket import websocket_connect
    with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
        proc = subprocess.Popen([str(browser), "--headless", "--no-sandbox", "--disable-gpu",
                                 "--enable-unsafe-swiftshader", "--disable-background-networking",
                                 "--disable-component-update", "--disable-sync", "--no-first-run",
                                 f"--user-data-dir={profile}", "--remote-debugging-port=0",
                                 f"--window-size={size[0]},{size[1]}", "about:blank"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
        try:
            active = Path(profile) / "DevToolsActivePort"
            for _ in range(300):
                if active.is_file() and len(active.read_text().split()) >= 2:
                    break
                assert proc.poll() is None, "chromium exited"
                threading.Event().wait(0.1)
            port = int(active.read_text().split()[0])
            targets = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list",
                                                       timeout=10))
            page_ws = next(t["webSocketDebuggerUrl"] for t in targets if t["type"] == "page")

            async def drive():
                conn = await websocket_connect(page_ws)
                counter = 0

                async def call(method, **params):
                    nonlocal counter
                    counter += 1
                    await conn.write_message(json.dumps({"id": counter, "method": method,
                                                         "params": params}))
                    while True:
                        msg = json.loads(await conn.read_message())
                        if msg.get("id") == counter:
                            return msg.get("result", {})

                await call("Page.navigate", url=url)
                while True:
                    result = await call("Runtime.evaluate", expression=ready,
                                        returnByValue=True)
                    if result.get("result", {}).get("value") is True:
                        break
                    await asyncio.sleep(0.2)
                await asyncio.sleep(0.5)
                shot = await call("Page.captureScreenshot", format="png")
                conn.close()
                return base64.b64decode(shot["data"])

            out.write_bytes(IOLoop(make_current=False).run_sync(drive, timeout=timeout))
        finally:
            os.killpg(proc.pid, signal.SIGKILL)        # chromium and the helpers it started
            proc.wait(timeout=20)
    return np.asarray(Image.open(out).convert("RGB"))


def _hsv(img: np.ndarray) -> np.ndarray:
    from PIL import Image
    return np.asarray(Image.fromarray(img).convert("HSV")).astype(float)


def colour_fraction(img: np.ndarray, colour: int, hue_tol_deg=8.0, min_sat=0.35) -> float:
    """Fraction of pixels with the hue of ``colour`` (any shading), saturated."""
    from colorsys import rgb_to_hsv
    r, g, b = ((colour >> 16) & 255) / 255, ((colour >> 8) & 255) / 255, (colour & 255) / 255
    hue = rgb_to_hsv(r, g, b)[0] * 360
    hsv = _hsv(img)
    h, s, v = hsv[..., 0] * 360 / 255, hsv[..., 1] / 255, hsv[..., 2] / 255
    dh = np.abs((h - hue + 180) % 360 - 180)
    return float(np.mean((dh <= hue_tol_deg) & (s >= min_sat) & (v >= 0.2)))


def drawn_fraction(img: np.ndarray) -> float:
    """Fraction of pixels that are not the page's grey background (saturated, or dark)."""
    hsv = _hsv(img)
    return float(np.mean((hsv[..., 1] > 60) | (hsv[..., 2] < 120)))


# ------------------------------------------------------------------------------ the core

def test_importing_the_core_imports_no_viewer() -> None:
    code = ("import sys, pkgutil, importlib, engine_model\n"
            "for m in pkgutil.iter_modules(engine_model.__path__):\n"
            "    if m.name not in ('viewer',):\n"
            "        importlib.import_module('engine_model.' + m.name)\n"
            "bad = sorted(n for n in sys.modules if n.split('.')[0] in ('meshcat', 'tornado',"
            " 'zmq') or n.startswith('engine_model.viewer'))\n"
            "print(repr(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_the_play_command_module_imports_no_meshcat() -> None:
    code = ("import sys, engine_model.cli.play\n"
            "print(sorted(n for n in sys.modules if n.split('.')[0] == 'meshcat'))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"


# ------------------------------------------------------------------------------ geometry

FORM = geometry.ToothForm(teeth=30, module=3e-3, pressure_angle_deg=20.0, face_width=24e-3,
                          bore_radius=9e-3)


def _polar(outline):
    return np.hypot(outline[:, 0], outline[:, 1]), np.arctan2(outline[:, 1], outline[:, 0])


def test_tooth_thickness_on_the_pitch_circle_is_half_the_circular_pitch() -> None:
    outline = geometry.tooth_outline(FORM, flank_points=60)
    r, a = _polar(outline)
    rp = FORM.pitch_radius
    crossings = []
    for i in range(len(r)):
        j = (i + 1) % len(r)
        if (r[i] - rp) * (r[j] - rp) < 0:
            f = (rp - r[i]) / (r[j] - r[i])
            crossings.append(a[i] + f * ((a[j] - a[i] + np.pi) % (2 * np.pi) - np.pi))
    assert len(crossings) == 2 * FORM.teeth
    crossings = np.unwrap(np.array(crossings))
    thickness = rp * (crossings[1::2] - crossings[0::2])      # up the right flank, down the left
    assert thickness == pytest.approx(np.pi * FORM.module / 2, rel=2e-4)


def test_the_flank_is_the_involute_of_the_base_circle() -> None:
    """A taut string unwound from the base circle: the free length |P - T| from the flank
    point P to its tangent point T equals the arc r_b phi wound off since the involute's
    start on the base circle."""
    outline = geometry.tooth_outline(FORM, flank_points=12)
    rb = FORM.base_radius
    r, a = _polar(outline)
    start = max(rb, FORM.root_radius)
    # the right flank of tooth 0: the first run of increasing radii starting at the base circle
    first = int(np.flatnonzero(np.isclose(r, start, rtol=1e-12))[0])
    flank = outline[first:first + 12]
    origin_angle = math.atan2(flank[0, 1], flank[0, 0])
    for p in flank[1:]:
        rr = float(np.hypot(*p))
        free = math.sqrt(rr ** 2 - rb ** 2)
        # the right flank's string unwinds counter-clockwise: the string leaves the base
        # circle acos(r_b / r) ahead of P (the tangent from P is perpendicular to OT)
        tangent_angle = math.atan2(p[1], p[0]) + math.acos(rb / rr)
        wound_off = (tangent_angle - origin_angle) * rb
        assert free == pytest.approx(wound_off, rel=1e-9)


def test_tip_and_root_circles_are_one_and_one_and_a_quarter_modules_from_the_pitch_circle(
        ) -> None:
    r, _ = _polar(geometry.tooth_outline(FORM))
    assert r.max() == pytest.approx(FORM.pitch_radius + FORM.module, rel=1e-12)
    assert r.min() == pytest.approx(FORM.pitch_radius - 1.25 * FORM.module, rel=1e-12)


def test_gear_body_volume_is_face_area_times_width() -> None:
    """Two routes to one volume: the divergence theorem over the triangles (which needs the
    mesh closed and wound outwards) and the shoelace area of the face times the width."""
    outline = geometry.tooth_outline(FORM)
    vertices, faces = geometry.extrude_outline(outline, FORM.bore_radius, FORM.face_width)
    v = vertices.astype(float)[faces]
    volume = np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0

    def shoelace(p):
        return 0.5 * abs(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
    angle = np.arctan2(outline[:, 1], outline[:, 0])
    bore = FORM.bore_radius * np.column_stack([np.cos(angle), np.sin(angle)])
    expected = (shoelace(outline) - shoelace(bore)) * FORM.face_width
    assert volume == pytest.approx(expected, rel=1e-5)


# ------------------------------------------------------------------------------ the scene

def _outline_in_world(scene, gear, frame):
    pose = scene.poses[frame, scene.link_index(gear.link)] @ gear.in_link
    p = geometry.tooth_outline(gear.form)
    return (pose[:2, :2] @ p.T).T + pose[:2, 3]


def _overlap(a: np.ndarray, b: np.ndarray, centre: np.ndarray, half: float) -> float:
    """Share of the grid points near ``centre`` inside outline a that are inside b too."""
    from matplotlib.path import Path as MPath
    g = np.linspace(-half, half, 161)
    pts = np.array([[centre[0] + x, centre[1] + y] for x in g for y in g])
    in_a, in_b = MPath(a).contains_points(pts), MPath(b).contains_points(pts)
    return float((in_a & in_b).sum() / max(in_a.sum(), 1))


def assert_teeth_interleave(sc) -> None:
    """Tooth in gap at the start and, turning with the run (no exaggeration), at the end;
    turned by half a pitch the same teeth would overlap."""
    gears = {g.link: g for g in sc.gears}
    for mesh in sc.meshes:
        ga, gb = gears[mesh.gear_a], gears[mesh.gear_b]
        m = ga.form.module
        for frame in (0, sc.nframes - 1):
            a = _outline_in_world(sc, ga, frame)
            b = _outline_in_world(sc, gb, frame)
            ca = sc.poses[frame, sc.link_index(ga.link)][:2, 3]
            cb = sc.poses[frame, sc.link_index(gb.link)][:2, 3]
            pitch_point = ca + (cb - ca) * ga.form.pitch_radius / (
                ga.form.pitch_radius + gb.form.pitch_radius)
            assert _overlap(a, b, pitch_point, 2.5 * m) < 0.01, (mesh.name, frame)
        half_turn = np.pi / ga.form.teeth
        R = np.array([[np.cos(half_turn), -np.sin(half_turn)],
                      [np.sin(half_turn), np.cos(half_turn)]])
        a_wrong = ((a - ca) @ R.T) + ca
        assert _overlap(a_wrong, b, pitch_point, 2.5 * m) > 0.1


def test_drawn_teeth_interleave_in_every_mesh(idler_scene) -> None:
    assert_teeth_interleave(idler_scene)


# Base radii (m) and teeth of a two-stage train a - (c = d) - b, r_b in the ratio of the
# teeth in each mesh (one module per mesh); c and d are one shaft, d on a fixed joint.
COMPOUND = dict(a=(0.04, 20), c=(0.08, 40), d=(0.05, 25), b=(0.07, 35))
OMEGA_A = -100.0                                  # rad/s


def compound_urdf() -> str:
    """The two-stage train in one plane each (z = 0 and 0.03 m), lines of action along +y
    (perpendicular to the centre line at x: the base circles touch)."""
    (ra, za), (rc, zc), (rd, zd), (rb, zb) = (COMPOUND[k] for k in "acdb")

    def gear(name, teeth, rb, izz):
        return (f'<link name="{name}"><inertial><mass value="1"/><inertia ixx="{izz / 2}" '
                f'iyy="{izz / 2}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial>'
                f'<em:gear teeth="{teeth}" base_radius="{rb}"/></link>')

    def turning(name, xyz):
        return (f'<joint name="{name}_rot" type="continuous"><parent link="world"/>'
                f'<child link="{name}"/><origin xyz="{xyz}"/><axis xyz="0 0 1"/></joint>')
    omega_c = -ra / rc * OMEGA_A                  # rigid: r_a w_a + r_c w_c = 0
    omega_b = -rd / rb * omega_c                  #        r_d w_c + r_b w_b = 0
    return f"""<?xml version="1.0"?>
<robot name="compound" xmlns:em="urn:engine-model:gear-train:1"><link name="world"/>
  {gear("a", za, ra, 1e-3)}{turning("a", "0 0 0")}
  {gear("c", zc, rc, 5e-3)}{turning("c", f"{ra + rc!r} 0 0")}
  {gear("d", zd, rd, 2e-3)}<joint name="c_to_d" type="fixed"><parent link="c"/>
    <child link="d"/><origin xyz="0 0 0.03"/></joint>
  {gear("b", zb, rb, 3e-3)}{turning("b", f"{ra + rc + rd + rb!r} 0 0.03")}
  <em:mesh name="ac" gear_a="a" gear_b="c" stiffness="1e8" backlash="0" line_of_action="0 1 0"/>
  <em:mesh name="db" gear_a="d" gear_b="b" stiffness="1e8" backlash="0" line_of_action="0 1 0"/>
  <em:initial joint="a_rot" velocity="{OMEGA_A!r}"/>
  <em:initial joint="c_rot" velocity="{omega_c!r}"/>
  <em:initial joint="b_rot" velocity="{omega_b!r}"/>
</robot>
"""


def test_a_compound_gear_on_a_fixed_joint_is_drawn_turning_with_its_shaft(tree) -> None:
    """Gear d is fixed to c's shaft (Pinocchio merges them into one body): it is drawn on the
    joint c_rot and turned by its angle. The train starts undeflected at speeds compatible
    with both meshes, so it turns rigidly, q_c(t) = w_c t exactly (the state is the
    deviation from the nominal rotation, which stays 0); the drawn turn of d about its axis
    must be w_c t at every frame. Margin 1e-9 rad: round-off of angles of about 1 rad is
    1e-16, the integrator adds nothing to a zero deviation."""
    model = em.load_model(tree.write("compound.urdf", compound_urdf()))
    sc = scene_mod.build_scene(em.simulate(model, t_end=0.02), model)
    gears = {g.link: g for g in sc.gears}
    assert gears["d"].joint == "c_rot"
    assert {b.gear: b.link for b in sc.bearings}["d"] == "world"     # c's carrier
    omega_c = -COMPOUND["a"][0] / COMPOUND["c"][0] * OMEGA_A
    turned = {}
    for link in ("c", "d"):
        R = sc.poses[:, sc.link_index(link), :3, :3]
        relative = R @ R[0].T
        turned[link] = np.unwrap(np.arctan2(relative[:, 1, 0], relative[:, 0, 0]))
        assert np.abs(relative[:, 2, 2] - 1).max() < 1e-12           # about z only
    expected = omega_c * (sc.t - sc.t[0])
    assert expected[-1] > 0.5                                        # it turns
    np.testing.assert_allclose(turned["d"], expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(turned["c"], expected, rtol=0, atol=1e-9)
    assert_teeth_interleave(sc)      # and d keeps meshing with b, a stage in another plane


def test_exaggeration_multiplies_the_mesh_deflection_and_keeps_the_rigid_rotation(
        idler_run) -> None:
    from engine_model.system import build_system
    run = idler_run
    sys_ = build_system(em.load_model(IDLER))
    G = sys_.mesh_jacobian
    q, q0 = run.positions, run.positions[0]
    omega = run.parameters.joint_nominal_speed
    rot = np.array([u == "rad" for u in run.joint_units])
    w = np.where(rot, 1.0, 0.0)
    assert np.abs(G @ omega).max() < 1e-9 * np.abs(omega).max()
    shown = motion.shown_coordinates(q, q0, omega, rot, w, 30.0)
    d, d_shown = (q - q0) @ G.T, (shown - q0) @ G.T
    assert d_shown == pytest.approx(30.0 * d, abs=1e-12)
    # the rigid part (the train turning as a whole) is not exaggerated
    t = np.linspace(0.0, 0.1, 7)
    rigid = q0 + np.outer(t, omega)
    assert motion.shown_coordinates(rigid, q0, omega, rot, w, 30.0) == pytest.approx(rigid)
    assert motion.shown_coordinates(q, q0, omega, rot, w, 1.0) == pytest.approx(q, abs=1e-12)


def test_hermite_interpolation_is_exact_for_a_cubic() -> None:
    t = np.array([0.0, 0.3, 0.3, 0.7, 1.0])           # a repeated time, as at an event
    y = (t ** 3 - 2 * t)[:, None]
    dy = (3 * t ** 2 - 2)[:, None]
    tq = np.linspace(0, 1, 23)
    assert motion.hermite(t, y, dy, tq)[:, 0] == pytest.approx(tq ** 3 - 2 * tq, abs=1e-13)


def test_automatic_slowdown_shows_at_most_a_third_of_a_tooth_per_frame() -> None:
    # 450 teeth/s (30 teeth at 900 rpm) at 30 frames/s needs 45: the next 1-2-5 value is 50
    assert motion.auto_slowdown(450.0, 30) == 50.0
    assert motion.auto_slowdown(5.0, 30) == 1.0
    assert motion.auto_slowdown(90.0, 30) == 10.0     # exactly 1/3 tooth at 10


def test_a_flash_starts_at_its_impact_and_decays() -> None:
    t = np.array([0.9, 1.0, 1.1, 1.2])
    out = flashes.flash_intensity(t, np.array([1.0]), np.array([0.8]), decay=0.1)
    assert out == pytest.approx([0.0, 0.8, 0.8 * np.exp(-1), 0.8 * np.exp(-2)])
    assert flashes.flash_strength(np.array([0.0, 0.25, 1.0, 4.0]), 1.0) == pytest.approx(
        [0.2, 0.5, 1.0, 1.0])


def test_bad_window_and_factors_are_refused_with_their_name(idler_run) -> None:
    with pytest.raises(EngineModelError, match="window must be T0:T1"):
        scene_mod.build_scene(idler_run, window="0.1-0.2")
    with pytest.raises(EngineModelError, match="outside the run"):
        scene_mod.build_scene(idler_run, window=(5.0, 6.0))
    with pytest.raises(EngineModelError, match="exaggerate must be > 0"):
        scene_mod.build_scene(idler_run, exaggerate=0.0)
    with pytest.raises(EngineModelError, match="slowdown must be > 0"):
        scene_mod.build_scene(idler_run, slowdown=-1.0)


def test_the_scene_has_one_node_per_gear_link_named_after_it(idler_run) -> None:
    meshcat = em_viewer().import_meshcat()
    from engine_model.viewer.commands import RecordingWindow
    from engine_model.viewer.draw import draw_scene
    sc = scene_mod.build_scene(idler_run, window=(0.0, 0.01))
    window = RecordingWindow()
    draw_scene(meshcat.Visualizer(window=window), sc)
    paths = window.store.paths()
    gear_links = {g.link for g in em.load_model(IDLER).gears}
    nodes = {p.split("/")[3] for p in paths if p.startswith("/meshcat/train/")}
    assert gear_links <= nodes
    assert nodes - gear_links == {"gear1_carrier", "idler_carrier", "gear3_carrier"}
    for link in gear_links:
        assert f"/meshcat/train/{link}" in paths             # posed every frame
        assert f"/meshcat/train/{link}/gear" in paths        # its involute mesh


# ------------------------------------------------------------------------------ live server

def _listening_addresses(pid: int) -> list[str]:
    """Local addresses of the listening TCP sockets that process ``pid`` holds, from
    /proc/net/tcp{,6} matched to the socket inodes in /proc/<pid>/fd."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            m = re.match(r"socket:\[(\d+)\]", os.readlink(fd))
        except OSError:
            continue
        if m:
            inodes.add(m.group(1))
    found = []
    for table, v6 in (("/proc/net/tcp", False), ("/proc/net/tcp6", True)):
        if not Path(table).exists():
            continue
        for row in Path(table).read_text().splitlines()[1:]:
            cols = row.split()
            local, state, inode = cols[1], cols[3], cols[9]
            if state != "0A" or inode not in inodes:           # 0A: LISTEN
                continue
            host, port = local.split(":")
            raw = bytes.fromhex(host)
            if v6:
                import ipaddress
                words = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
                found.append(f"[{ipaddress.IPv6Address(words)}]:{int(port, 16)}")
            else:
                found.append(f"{'.'.join(str(b) for b in raw[::-1])}:{int(port, 16)}")
    return found


def test_live_viewer_listens_on_loopback_only_and_serves_the_scene(idler_run) -> None:
    from tornado.ioloop import IOLoop
    from tornado.websocket import websocket_connect
    import umsgpack

    with em_viewer().play(idler_run, window=(0.0, 0.02), port=0) as viewer:
        assert all(addr[0] == "127.0.0.1" for addr in viewer.addresses())
        listening = _listening_addresses(os.getpid())
        assert f"127.0.0.1:{viewer.server.port}" in listening
        assert all(a.startswith("127.0.0.1:") or a.startswith("[::1]:") for a in listening)
        page = urllib.request.urlopen(viewer.url, timeout=10).read().decode()
        assert "MeshCat.Viewer" in page and 'src="/static/main.min.js"' in page
        bad = urllib.request.Request(viewer.url, headers={"Host": f"example.com:{viewer.server.port}"})
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(bad, timeout=10)
        assert refused.value.code == 403

        async def receive():
            conn = await websocket_connect(f"ws://127.0.0.1:{viewer.server.port}/ws")
            messages = []
            while True:
                msg = await conn.read_message()
                messages.append(umsgpack.unpackb(msg))
                if messages[-1]["type"] == "set_animation":
                    conn.close()
                    return messages
        messages = IOLoop(make_current=False).run_sync(receive, timeout=20)
        objects = {m["path"] for m in messages if m["type"] == "set_object"}
        assert {"/meshcat/train/gear1/gear", "/meshcat/train/idler/gear",
                "/meshcat/train/gear3/gear"} <= objects
        assert viewer.wait_for_browser(timeout=1)


def em_viewer():
    import engine_model.viewer
    return engine_model.viewer


def _start_cli(args: list[str]):
    proc = subprocess.Popen([sys.executable, "-m", "engine_model.cli", "play", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    watchdog = threading.Timer(60, proc.kill)           # never hang the test run
    watchdog.daemon = True
    watchdog.start()
    lines = []
    for line in proc.stdout:
        lines.append(line)
        m = re.search(r"viewer at (http://127\.0\.0\.1:(\d+)/)", line)
        if m:
            watchdog.cancel()
            return proc, m.group(1), int(m.group(2)), lines
    proc.wait(timeout=10)
    raise AssertionError("engine-model play printed no URL:\n" + "".join(lines)
                         + proc.stderr.read())


def test_play_command_serves_on_loopback_and_the_page_shows_the_gears(
        idler_run, chromium, tmp_path) -> None:
    result = tmp_path / "run.h5"
    em.save_run(idler_run, result)
    proc, url, port, _ = _start_cli([str(result), "--port", "0", "--window", "0:0.05",
                                     "--exaggerate", "30"])
    try:
        listening = _listening_addresses(proc.pid)
        assert listening == [f"127.0.0.1:{port}"]
        img = devtools_screenshot(chromium, url + "#t=0.02&overlay=0&controls=0",
                                  tmp_path / "live.png")
        assert drawn_fraction(img) > 0.15
        for colour in layout.GEAR_COLOURS[:3]:
            assert colour_fraction(img, colour) > 0.02
    finally:
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    assert "stopped" in out


# ------------------------------------------------------------------------------ exported page

def test_exported_page_draws_turning_gears_and_flashes_offline(idler_run, chromium,
                                                               tmp_path) -> None:
    out = em_viewer().export_html(idler_run, tmp_path / "page.html", exaggerate=30)
    text = out.path.read_text()
    assert "<script src" not in text and "<link" not in text      # nothing to fetch
    sc = out.scene
    drive = sc.flash[:, :, 0].max(axis=1)
    lit = int(np.argmax(drive > 0.5))                 # a frame with a strong drive flash
    dark = int(np.flatnonzero(sc.flash.max(axis=(1, 2)) == 0)[-1])   # no flash at all
    assert drive[lit] > 0.5 and lit != dark
    pictures = {}
    for name, k in (("lit", lit), ("dark", dark)):
        t = sc.t[k] + 0.3 * (sc.t[1] - sc.t[0])      # inside frame k
        pictures[name] = screenshot(chromium, f"{out.path.as_uri()}#t={t:.9f}&overlay=0"
                                    f"&controls=0", tmp_path / f"{name}.png")
    for img in pictures.values():
        assert drawn_fraction(img) > 0.15                        # not blank
        for colour in layout.GEAR_COLOURS[:3]:               # gear1, idler, gear3
            assert colour_fraction(img, colour) > 0.02
    drive_colour = flashes.FLANK_COLOURS["drive"]
    assert colour_fraction(pictures["lit"], drive_colour, min_sat=0.6) > 2e-4
    assert colour_fraction(pictures["dark"], drive_colour, min_sat=0.6) < 2e-5
    changed = np.abs(pictures["lit"].astype(int) - pictures["dark"].astype(int)).max(axis=2) > 40
    assert changed.mean() > 0.005                                # the gears have turned


# ------------------------------------------------------------------------------ remedies

def _hermite_at(run, joint, t):
    """The run's samples of ``joint`` joined by cubic Hermite pieces, at t."""
    from scipy.interpolate import CubicHermiteSpline
    keep = np.r_[True, np.diff(run.t) > 0]
    return CubicHermiteSpline(run.t[keep], run.q(joint)[keep], run.v(joint)[keep])(t)


@pytest.fixture(scope="module")
def scissor_scene(tmp_path_factory):
    """The scissor pair of tests/test_spec_remedies.py, built from its spec, 0.02 s from the
    static state, drawn at its true motion (exaggerate 1)."""
    import test_spec_remedies as remedies
    model = remedies.built(tmp_path_factory.mktemp("scissor"))
    run = em.simulate(model, initial="static", t_end=0.02, rtol=1e-9)
    return run, scene_mod.build_scene(run, model, slowdown=2.0, fps=120)


def test_scissor_half_is_drawn_thin_in_front_of_its_gear_turning_by_its_twist(scissor_scene):
    """The half: 0.4 of fip's 20 mm face width, blue, no bearing of its own, its middle
    0.01 + 0.004 + 0.0005 m in front of fip's mid-plane (the model puts both in one plane),
    and turned against fip by the run's twist fip_scissor at each frame."""
    run, sc = scissor_scene
    gears = {g.link: g for g in sc.gears}
    half, main = gears["fip_half"], gears["fip"]
    assert half.form.face_width == pytest.approx(0.4 * 0.02, rel=1e-15)
    assert half.colour == layout.SCISSOR_COLOUR != main.colour
    assert "fip_half" not in {b.gear for b in sc.bearings}
    for k in (0, sc.nframes // 2, sc.nframes - 1):
        pose_main = sc.poses[k, sc.link_index("fip")] @ main.in_link
        pose_half = sc.poses[k, sc.link_index("fip_half")] @ half.in_link
        offset = pose_half[:3, 3] - pose_main[:3, 3]
        assert offset == pytest.approx(0.0145 * pose_main[:3, 2], abs=1e-12)
        turn = pose_main[:3, :3].T @ pose_half[:3, :3]
        twist = _hermite_at(run, "fip_scissor", sc.t[k])
        tooth_phase = math.atan2(*(main.in_link[:3, :3].T @ half.in_link[:3, 0])[[1, 0]])
        assert math.atan2(turn[1, 0], turn[0, 0]) == pytest.approx(
            math.remainder(twist + tooth_phase, 2 * math.pi), abs=1e-9)


def test_journal_is_drawn_as_its_clearance_circle_and_the_centre_path(tmp_path) -> None:
    """The journal model of tests/test_spec_remedies.py drawn over a run of its twin on
    bearing springs (the journal's own dynamics do not run yet; the joints are the same):
    the circle of S c about the bushing centre (0, 0.126) m on the idler's front face
    (0.0125 + 0.0003 m), S = max(X, 0.6 r_s / c) with r_s the drawn shaft radius; the path
    at frame k is that centre + S (x(t_k), y(t_k), 0) from the run's idler_x, idler_y."""
    import test_spec_remedies as remedies
    journal = remedies.built(tmp_path, remedies.IDLER.replace("JOURNAL", remedies.JOURNAL),
                             "journal.toml")
    springs = remedies.built(tmp_path, remedies.IDLER.replace("journal = JOURNAL", ""),
                             "springs.toml")
    run = em.simulate(springs, t_end=0.02)
    sc = scene_mod.build_scene(run, journal, exaggerate=10.0, slowdown=1.0, fps=240)
    (part,) = sc.journals
    shaft = {g.link: g for g in sc.gears}["idler"].shaft_radius
    scale = max(10.0, 0.6 * shaft / 50e-6)
    assert part.scale == pytest.approx(scale, rel=1e-15)
    centre = np.array([0.0, 0.126, 0.0128])
    assert part.centre == pytest.approx(centre, abs=1e-12)
    assert np.linalg.norm(part.ring() - centre, axis=1) == pytest.approx(scale * 50e-6,
                                                                         rel=1e-12)
    for k in range(sc.nframes):
        true = np.array([_hermite_at(run, "idler_x", sc.t[k]),
                         _hermite_at(run, "idler_y", sc.t[k]), 0.0])
        assert part.path[k] == pytest.approx(centre + scale * true, abs=1e-12)
    assert np.ptp(part.path[:, :2], axis=0).max() > 0         # the centre does move
    meshcat = em_viewer().import_meshcat()
    from engine_model.viewer.commands import RecordingWindow
    from engine_model.viewer.draw import draw_scene
    window = RecordingWindow()
    draw_scene(meshcat.Visualizer(window=window), sc)
    paths = window.store.paths()
    for node in ("ring", "path", "centre"):
        assert f"/meshcat/journals/idler/{node}" in paths


def test_exported_scissor_page_shows_the_blue_half(scissor_scene, chromium, tmp_path) -> None:
    """Headless chromium sees the half: its blue covers part of the picture (a gear face
    seen nearly head-on, 10 % of it would be drawn thin; 0.5 % is far from 0)."""
    run, _ = scissor_scene
    out = em_viewer().export_html(run, tmp_path / "scissor.html", slowdown=2.0)
    img = screenshot(chromium, f"{out.path.as_uri()}#t=0.01&overlay=0&controls=0",
                     tmp_path / "scissor.png")
    assert colour_fraction(img, layout.SCISSOR_COLOUR) > 0.005
    assert colour_fraction(img, layout.GEAR_COLOURS[0]) > 0.005          # the crank
