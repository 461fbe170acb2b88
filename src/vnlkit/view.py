"""An interactive 3D viewer in the browser (optional extra ``viz``; viser is imported only here).

``vnlkit view SOURCE`` serves the manipulator with one slider per tendon
tension, gravity and tip-force controls, and live readouts of the joint
angles, the tip pose and the tip stiffness.  Every change re-solves the
equilibrium (the coupled solver when loads are on) and moves the disks.
"""

from __future__ import annotations

import math

import numpy as np

from . import _mesh
from ._io import load
from ._statics import solve

__all__ = ["Viewer", "serve"]


def _wxyz(R):
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


class Viewer:
    """A viser scene of a manipulator, re-solved on every GUI change.

    Parameters
    ----------
    manipulator : Manipulator or str
    tensions : array_like, optional
        N, the sliders' starting values (default 1 N each).
    port, host : int, str
        Where the server listens.
    max_tension : float
        N, the sliders' upper end.
    """

    def __init__(self, manipulator, tensions=None, *, port: int = 8080, host: str = "127.0.0.1",
                 max_tension: float = 5.0):
        import viser

        self.m = m = load(manipulator)
        T0 = np.ones(m.n_tendons) if tensions is None else np.asarray(tensions, float)
        self.server = server = viser.ViserServer(host=host, port=port, verbose=False)
        self.url = f"http://{host}:{server.get_port()}"
        length = m.straight_length
        cam = server.initial_camera
        cam.up = (0.0, 0.0, 1.0)
        cam.position = (1.1 * length, -1.1 * length, 0.9 * length)
        cam.look_at = (0.0, 0.0, 0.45 * length)
        cam.near = 0.001 * length
        scale = 1.0  # metres in the scene
        self._disks = []
        for i in range(m.n_disks):
            v, f = _mesh.disk_mesh(m, i, around=48, rings=4)
            colour = (150, 150, 150) if i == 0 else (90, 160, 230) if i % 2 else (120, 190, 250)
            self._disks.append(server.scene.add_mesh_simple(f"/disk{i}", v * scale, f, color=colour, opacity=0.8,
                                                            side="double"))
        self._tendons = [None] * m.n_tendons
        self._tip = server.scene.add_frame("/tip", axes_length=0.012, axes_radius=0.0006)
        server.scene.add_grid("/ground", width=0.2, height=0.2, cell_size=0.01)
        gui = server.gui
        with gui.add_folder("Tensions (N)"):
            self.sliders = [gui.add_slider(f"T{j} (tau {math.degrees(m.tendon_angles[j]):.0f} deg)", 0.0,
                                           float(max_tension), 0.01, float(T0[j])) for j in range(m.n_tendons)]
        base = m.loads
        with gui.add_folder("Loads"):
            self.gravity = gui.add_vector3("gravity (m/s^2)", tuple(base.gravity) if base else (0.0, 0.0, 0.0),
                                           step=0.01)
            self.tip_force = gui.add_vector3("tip force (N)", tuple(base.tip_force) if base else (0.0, 0.0, 0.0),
                                             step=0.001)
        self.readout = gui.add_markdown("")
        self.state = {}
        for h in self.sliders + [self.gravity, self.tip_force]:
            h.on_update(lambda _event: self.update())
        self.update()

    def tensions(self) -> np.ndarray:
        return np.array([s.value for s in self.sliders], float)

    def update(self):
        """Solve for the GUI's current tensions and loads and move the scene."""
        from ._loads import Loads
        from ._stiffness import compliance_directions, tip_compliance

        m = self.m
        T = self.tensions()
        loads = Loads(gravity=tuple(self.gravity.value), tip_force=tuple(self.tip_force.value))
        try:
            res = solve(m, T, loads=loads)
        except ValueError as e:  # a slack joint, a failed loaded solve: say so, keep the last shape
            self.readout.content = f"**cannot solve:** {e}"
            self.state = {"error": str(e), "tensions": T.tolist()}
            return
        poses = _mesh.disk_apex_poses(m, res.joint_angles)
        with self.server.atomic():
            for i, h in enumerate(self._disks):
                h.position = poses[i, :3, 3]
                h.wxyz = _wxyz(poses[i, :3, :3])
            for j, path in enumerate(_mesh.tendon_paths(m, res.joint_angles)):
                seg = np.stack([path[:-1], path[1:]], axis=1)
                colour = np.array([220, 40, 40]) if j % 2 == 0 else np.array([40, 90, 220])
                self._tendons[j] = self.server.scene.add_line_segments(f"/tendon{j}", seg, colour, thickness=0.0004)
            self._tip.position = res.tip_pose[:3, 3]
            self._tip.wxyz = _wxyz(res.tip_pose[:3, :3])
        C = tip_compliance(m, T, loads=loads)
        d = compliance_directions(C)
        nonzero = d.compliances[d.compliances > 0]
        stiff = (f"{1 / nonzero[0]:.4g} N/m (stiffest) .. {1 / nonzero[-1]:.4g} N/m (softest)"
                 if nonzero.size else "rigid")
        p = res.tip_pose[:3, 3] * 1e3
        bend = math.degrees(math.acos(max(-1.0, min(1.0, res.tip_pose[2, 2]))))
        angles = ", ".join(f"{math.degrees(a) + 0.0:.3f}".replace("-0.000", "0.000") for a in res.joint_angles)
        extra = ""
        if res.method == "loaded":
            extra = (f"\n\nNewton: {int(res.iterations)} iterations, residual {float(res.residual):.1e} N m, "
                     f"{'stable' if bool(res.stable) else '**unstable**'}")
        self.readout.content = (f"**joint angles (deg):** {angles}\n\n**tip (mm):** x {p[0]:.3f}, y {p[1]:.3f}, "
                                f"z {p[2]:.3f}; axis {bend:.2f} deg from z\n\n**tip stiffness:** {stiff}{extra}")
        self.state = {"tensions": T.tolist(), "joint_angles_rad": res.joint_angles.tolist(),
                      "tip_position_mm": p.tolist()}

    def stop(self):
        self.server.stop()


def serve(manipulator, tensions=None, *, port: int = 8080, host: str = "127.0.0.1", max_tension: float = 5.0):
    """Start a :class:`Viewer`, print its URL and serve until interrupted."""
    import time

    v = Viewer(manipulator, tensions, port=port, host=host, max_tension=max_tension)
    print(f"vnlkit viewer for {v.m.name or 'manipulator'}: {v.url}  (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        v.stop()
