"""The browser viewer's friction control: the pulling and releasing branches drawn around the frictionless shape."""

from __future__ import annotations

import socket

import numpy as np
import pytest

pytest.importorskip("viser")


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_friction_control_draws_both_branches():
    """mu > 0: the band's disks sit at the disk poses of vnlkit.solve's pulling branch (sliding from the
    frictionless length changes) and of the releasing one (every direction reversed), the main shape stays the
    frictionless one; the tip band is the distance between the two branch tips; mu = 0 hides the band."""
    import vnlkit
    from vnlkit import _mesh
    from vnlkit.view import Viewer

    T = np.array([2.5, 2, 1.5, 1, 1, 2.5, 2, 1.5])
    v = Viewer("paper-6", T, port=_free_port())
    try:
        assert v.friction.value == 0.0 and v.state["band"] is None and not v._band
        v.friction.value = 0.1  # the slider's callback re-solves
        free = vnlkit.solve("paper-6", T)
        np.testing.assert_allclose(v.state["joint_angles_rad"], free.joint_angles, rtol=0, atol=1e-15)
        pull = vnlkit.solve("paper-6", T, friction=0.1)
        rel = vnlkit.solve("paper-6", T, friction=0.1, sliding=-pull.sliding)
        band = v.state["band"]
        assert band["sliding"] == pull.sliding.tolist() and band["friction"] == 0.1
        for name, ref in (("pulling", pull), ("releasing", rel)):
            np.testing.assert_allclose(band[name]["joint_angles_rad"], ref.joint_angles, rtol=0, atol=1e-12)
            handles, tip = v._band[name]
            poses = _mesh.disk_apex_poses(vnlkit.load("paper-6"), ref.joint_angles)
            for i, h in enumerate(handles, start=1):
                np.testing.assert_allclose(np.asarray(h.position, float), poses[i, :3, 3], rtol=0, atol=1e-12)
                assert h.visible
            np.testing.assert_allclose(np.asarray(tip.position, float), ref.tip_pose[:3, 3], rtol=0, atol=1e-12)
        # the branches lie on either side of the frictionless shape (pulling bends less, releasing more)
        assert np.all(np.abs(pull.joint_angles) <= np.abs(free.joint_angles) + 1e-12)
        assert np.all(np.abs(rel.joint_angles) >= np.abs(free.joint_angles) - 1e-12)
        width = np.linalg.norm(pull.tip_pose[:3, 3] - rel.tip_pose[:3, 3]) * 1e3
        assert band["tip_band_mm"] == pytest.approx(width, rel=1e-12) and width > 1.0
        assert f"tip band {width:.3f} mm" in v.band_readout.content
        v.friction.value = 0.0
        assert v.state["band"] is None and "off" in v.band_readout.content
        assert not any(h.visible for hs, tip in v._band.values() for h in hs + [tip])
    finally:
        v.stop()


def test_file_friction_is_the_default_and_the_main_shape_stays_frictionless():
    import vnlkit
    from vnlkit.view import Viewer

    m = vnlkit.load("paper-1").replace(tendon_friction=[0.05, 0.2])
    v = Viewer(m, [2.0, 1.0], port=_free_port())
    try:
        assert v.friction.value == pytest.approx(0.2)  # the file's largest, for every tendon
        np.testing.assert_allclose(v.state["joint_angles_rad"], vnlkit.solve("paper-1", [2.0, 1.0]).joint_angles,
                                   rtol=0, atol=1e-15)
        ref = vnlkit.solve("paper-1", [2.0, 1.0], friction=0.2)
        np.testing.assert_allclose(v.state["band"]["pulling"]["joint_angles_rad"], ref.joint_angles, atol=1e-12)
        v.sliders[0].value = 0.0
        v.sliders[1].value = 0.0  # slack: the main solve says so, the band keeps its last state
        assert "cannot solve" in v.readout.content
    finally:
        v.stop()
