"""The browser viewer: the scene reacts to its controls, in Python and end to end in headless Chromium."""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip("viser")


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_viewer_updates_on_its_controls():
    from vnlkit.view import Viewer

    v = Viewer("paper-1", [1.0, 1.0], port=_free_port())
    try:
        assert np.allclose(v.state["joint_angles_rad"], 0.0)
        v.sliders[0].value = 2.0
        v.update()
        # paper-1 at (2, 1) N by hand: -2 atan(3.5 / (3 sqrt(6^2 - 3.5^2))) = -26.9259 deg (4 dp: 1e-6 rad)
        assert v.state["joint_angles_rad"][0] == pytest.approx(np.radians(-26.9259), abs=1e-5)
        v.tip_force.value = (0.0, 0.0, -0.01)
        v.update()
        assert "Newton" in v.readout.content and "tip stiffness" in v.readout.content
        v.sliders[0].value = 0.0
        v.sliders[1].value = 0.0
        v.update()
        assert "cannot solve" in v.readout.content  # slack joints: said, not a crash
    finally:
        v.stop()


def test_viewer_draws_the_real_faces():
    """A manipulator with unequal circles, ellipses and a profile (tests/test_faces.py's mixed()): the scene's
    disk meshes are the display meshes of those faces, posed at vnlkit's disk apex frames."""
    from test_faces import mixed

    import vnlkit
    from vnlkit import _mesh
    from vnlkit.view import Viewer

    m = mixed()
    T = [3.0, 0.3, 0.3, 0.3, 0.3, 0.3, 3.0, 0.3]
    v = Viewer(m, T, port=_free_port())
    try:
        phi = vnlkit.solve(m, T).joint_angles
        np.testing.assert_allclose(v.state["joint_angles_rad"], phi, rtol=0, atol=1e-15)
        poses = _mesh.disk_apex_poses(m, phi)
        for i, h in enumerate(v._disks):
            verts, faces = _mesh.disk_mesh(m, i, around=48, rings=4)
            np.testing.assert_allclose(np.asarray(h.vertices, float), verts, rtol=0, atol=1e-9)  # float32 in viser
            np.testing.assert_array_equal(np.asarray(h.faces), faces)
            np.testing.assert_allclose(np.asarray(h.position, float), poses[i, :3, 3], rtol=0, atol=1e-12)
    finally:
        v.stop()


def test_viewer_inverse_mode_solves_tensions_for_tip():
    """The inverse handler's tensions are vnlkit.tensions_for_tip's for the same target and bounds; the sliders
    and the drawn shape follow them; a target out of reach is said to be."""
    import vnlkit
    from vnlkit.view import Viewer

    v = Viewer("paper-6", port=_free_port())
    try:
        v.inverse_mode.value = True  # the checkbox's callback adds the draggable target at the tip
        assert v.target is not None
        np.testing.assert_allclose(np.asarray(v.target.position, float), [0, 0, 0.12], rtol=0, atol=1e-12)
        target = np.array([0.02, -0.01, 0.113])
        v._drag(target)  # what the target's on_update calls with its position
        ref = vnlkit.tensions_for_tip("paper-6", target, min_tension=v.min_tension, max_tension=v.max_tension,
                                      starts=v.inverse_starts)
        assert ref.reachable
        np.testing.assert_allclose(v.state["inverse"]["tensions"], ref.tensions, rtol=1e-12, atol=0)
        np.testing.assert_allclose(v.tensions(), ref.tensions, rtol=1e-12, atol=0)  # the sliders show them
        assert v.state["inverse"]["reachable"] is True and "reached" in v.inverse_readout.content
        np.testing.assert_allclose(v.state["joint_angles_rad"], ref.joint_angles, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.array(v.state["tip_position_mm"]) * 1e-3, target, rtol=0, atol=1e-9)
        far = np.array([0.2, 0.0, 0.1])  # 0.2 m off axis: beyond a 0.12 m arm
        v._drag(far)
        assert v.state["inverse"]["reachable"] is False and "not reachable" in v.inverse_readout.content
        assert v.state["inverse"]["position_error_m"] > 0.08
        v.inverse_mode.value = False
        assert v.target is None
    finally:
        v.stop()


def test_viewer_stiffness_ellipsoid_is_the_compliance_eigendecomposition():
    """The drawn ellipsoid: centre the tip, axes the eigenvectors of tip_compliance's 3x3 force block, semi-axes
    F times its eigenvalues (1e-9 relative); doubling every tension halves them (C is proportional to 1/T)."""
    from scipy.spatial.transform import Rotation

    import vnlkit
    from vnlkit.view import Viewer

    T = np.array([1.5, 1, 1, 1, 1, 1, 1, 1.2])
    v = Viewer("paper-6", T, port=_free_port())
    try:
        F = v.ellipsoid_force.value
        C = vnlkit.tip_compliance("paper-6", T)[:3, :3]
        w, V = np.linalg.eigh(C)
        # the default F: the 1-2-5 number nearest the force whose softest displacement is 0.5 * 0.12 m
        f = 0.5 * 0.12 / w[2]
        assert F in (0.02, 0.05, 0.1) and f / 1.6 < F < 1.6 * f
        ell = v.state["ellipsoid"]
        semi, axes = np.array(ell["semi_axes_m"]), np.array(ell["axes"])
        assert w[0] > 1e-3 * w[2]  # bent: three compliant directions (straight, the axial one is rigid)
        np.testing.assert_allclose(semi, F * w, rtol=1e-9, atol=1e-9 * F * w[2])
        np.testing.assert_allclose(np.abs(V.T @ axes), np.eye(3), rtol=0, atol=1e-9)  # same axes up to sign
        pose = vnlkit.solve("paper-6", T).tip_pose
        h = v._ellipsoid
        np.testing.assert_allclose(np.asarray(h.position, float), pose[:3, 3], rtol=0, atol=1e-12)
        R = Rotation.from_quat(np.roll(np.asarray(h.wxyz, float), -1)).as_matrix()
        np.testing.assert_allclose(R, axes, rtol=0, atol=1e-9)
        drawn = np.array(h._impl.props.scale)  # viser keeps the icosphere's scale in its props
        np.testing.assert_allclose(drawn, np.maximum(semi, 0.01 * semi.max()), rtol=1e-6)  # float32 in viser
        for s in v.sliders:
            s.value = 2 * s.value
        np.testing.assert_allclose(v.state["ellipsoid"]["semi_axes_m"], semi / 2, rtol=1e-9, atol=1e-12)
        assert f"ellipsoid (F = {F:.4g} N)" in v.readout.content
    finally:
        v.stop()


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
HIDE_RENDERER_NAME = """(() => { for (const C of [WebGLRenderingContext, WebGL2RenderingContext]) {
  const get = C.prototype.getExtension;
  C.prototype.getExtension = function (name) { return name === "WEBGL_debug_renderer_info" ? null : get.call(this, name); };
} })();"""


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on this machine (scripts/test installs it as root)")
def test_viewer_end_to_end_in_headless_chromium():
    sync_api = pytest.importorskip("playwright.sync_api")
    port = _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "vnlkit.cli", "view", "paper-6", "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        url = None
        deadline = time.time() + 60
        while time.time() < deadline and url is None:
            line = proc.stdout.readline()
            m = re.search(r"vnlkit viewer for .*: (http://\S+)", line)
            url = m.group(1) if m else None
        assert url == f"http://127.0.0.1:{port}"
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=[
                "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
                "--disable-component-update", "--disable-sync"])
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            # Without a GPU every Chromium WebGL backend is SwiftShader (--use-angle=swiftshader, --use-gl=angle and
            # --enable-unsafe-swiftshader all report "ANGLE (Google, Vulkan 1.3.0 (SwiftShader Device ...))"), and
            # viser's client puts up a "Software WebGL rendering detected" notice when the renderer name says so.
            # The page is not told the renderer name (the WEBGL_debug_renderer_info extension is withheld, which
            # browsers may do anyway), so the client skips that check; the rendering itself is unchanged.
            page.add_init_script(HIDE_RENDERER_NAME)
            console = []
            page.on("console", lambda msg: console.append(msg.text))
            page.goto(url)
            readout = page.locator("text=joint angles").first.locator("xpath=..")
            readout.wait_for(timeout=30_000)
            assert any("WebGL support: true" in c for c in console)  # WebGL works, in software
            before = readout.inner_text()
            sliders = page.get_by_role("slider")
            assert sliders.count() == 8 + 1  # a tension slider per tendon, then the friction coefficient
            thumb = sliders.first
            assert float(thumb.get_attribute("aria-valuenow")) == pytest.approx(1.0)
            thumb.focus()
            for _ in range(20):
                page.keyboard.press("ArrowRight")
            page.wait_for_function("(before) => !document.body.innerText.includes(before)", arg=before,
                                   timeout=15_000)
            assert float(thumb.get_attribute("aria-valuenow")) == pytest.approx(1.2)
            after = readout.inner_text()
            angles = [float(x) for x in re.search(r"joint angles \(deg\):\s*([-\d.,\s]+)", after).group(1)
                      .replace("\n", " ").split(",") if x.strip()]
            import vnlkit

            ref = np.degrees(vnlkit.solve("paper-6", [1.2, 1, 1, 1, 1, 1, 1, 1]).joint_angles)
            np.testing.assert_allclose(angles, ref, atol=1e-3)
            # inverse mode through the page: ticking it puts the draggable target at the tip (dragging it is
            # test_viewer_inverse_mode_solves_tensions_for_tip's, through the handler the target calls)
            page.get_by_label("drag a tip target").check()
            page.get_by_text("drag the target").wait_for(timeout=15_000)
            assert page.get_by_text("Software WebGL").count() == 0
            page.wait_for_timeout(500)  # let the last frame render
            if os.environ.get("VNLKIT_SCREENSHOT"):
                page.screenshot(path=os.environ["VNLKIT_SCREENSHOT"])
            browser.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_viewer_displacement_mode():
    """A slider per actuator (mm): the mode solves vnlkit.solve_displacements, sets the tension sliders to the solved
    tensions and names the slack tendons; a slack joint is said, not drawn; without stiffnesses there is no mode."""
    import vnlkit
    from vnlkit.view import Viewer

    m = vnlkit.load("paper-2").replace(tendon_stiffnesses=[2e3] * 4, tendon_pretensions=[1.0] * 4)
    D = np.array([1.0, -1.0, -1.0, -1.0]) * 1e-3
    v = Viewer(m, port=_free_port(), displacements=D)
    try:
        ref = vnlkit.solve_displacements(m, D)
        np.testing.assert_allclose(v.state["joint_angles_rad"], ref.joint_angles, rtol=0, atol=1e-15)
        np.testing.assert_allclose(v.state["tensions"], ref.tensions, rtol=1e-15)
        assert v.state["slack"] == [False, True, False, True] and "slack tendons:** 1, 3" in v.displacement_readout.content
        assert "motors held" in v.readout.content
        v.displacement_sliders[1].value = 0.25  # mm
        ref = vnlkit.solve_displacements(m, [1e-3, 0.25e-3, -1e-3, -1e-3])
        np.testing.assert_allclose(v.state["joint_angles_rad"], ref.joint_angles, rtol=0, atol=1e-15)
        for s in v.displacement_sliders:
            s.value = -2.0
        assert "cannot solve" in v.readout.content and "slack" in v.readout.content
        v.displacement_mode.value = False  # back to tensions: the tension sliders drive it again
        assert v.state["tensions"] == [s.value for s in v.sliders]
    finally:
        v.stop()
    v = Viewer("paper-2", port=_free_port())
    try:
        assert v.displacement_mode is None and v.displacement_sliders == []
    finally:
        v.stop()
