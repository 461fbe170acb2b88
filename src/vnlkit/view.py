"""An interactive 3D viewer in the browser (optional extra ``viz``; viser is imported only here).

``vnlkit view SOURCE`` serves the manipulator with one slider per tendon
tension, gravity and tip-force controls, and live readouts of the joint
angles, the tip pose and the tip stiffness.  Every change re-solves the
equilibrium (the coupled solver when loads are on) and moves the disks.

A *displacement mode* (when every tendon has a stiffness: elastic tendons,
docs/model.md section 7) adds a slider per actuator in mm; with it on, every
change solves :func:`vnlkit.solve_displacements`, the tension sliders show the
solved tensions, slack tendons are named, and the stiffness ellipsoid is the
one with the motors held still (``J H^-1 J^T``, ``H`` the elastic potential's
Hessian).

An *inverse mode* adds a draggable tip target: every move solves
:func:`vnlkit.tensions_for_tip` for it, sets the sliders to the tensions
found and says whether the target was reached.  The *stiffness ellipsoid*
at the tip is the set of tip displacements ``C f`` under every tip force
``f`` of a chosen magnitude ``F`` (``C`` the translational 3x3 block of
:func:`vnlkit.tip_compliance`): principal axes the eigenvectors of ``C``,
semi-axes ``F`` times its eigenvalues.

A *friction* control sets one capstan coefficient ``mu`` for every tendon
(default: the file's largest); while it is above zero the two sliding branches
at the sliders' tensions are drawn faintly around the frictionless shape: the
*pulling* branch (every tendon sliding the way its frictionless length change
says, ``vnlkit.solve(..., friction=mu)``) and the *releasing* one (every
direction reversed), the band a shape can be held in by friction at those
tensions (docs/model.md, section 8).
"""

from __future__ import annotations

import math
import threading

import numpy as np

from . import _kinematics as kin
from . import _mesh
from ._io import load
from ._solve import solve

__all__ = ["Viewer", "serve"]


def _stiffness_text(C):
    """The readout's tip stiffness range from the compliance ``C`` (its principal directions)."""
    from ._stiffness import compliance_directions

    d = compliance_directions(C)
    nonzero = d.compliances[d.compliances > 0]
    return (f"{1 / nonzero[0]:.4g} N/m (stiffest) .. {1 / nonzero[-1]:.4g} N/m (softest)"
            if nonzero.size else "rigid")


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
        N, the sliders' upper end (also the inverse mode's upper bound).
    min_tension : float
        N, the inverse mode's lower bound on every tension.
    inverse_starts : int
        Starting points :func:`vnlkit.tensions_for_tip` tries per target (few, to follow a drag).
    displacements : array_like, optional
        m, start in displacement mode at these actuator displacements (needs every tendon's stiffness).
    max_displacement : float
        m, the displacement sliders' range ``+/-``.
    """

    def __init__(self, manipulator, tensions=None, *, port: int = 8080, host: str = "127.0.0.1",
                 max_tension: float = 5.0, min_tension: float = 0.5, inverse_starts: int = 4,
                 displacements=None, max_displacement: float = 2e-3):
        import viser

        self.m = m = load(manipulator)
        # the main shape is the frictionless one; the file's friction is the friction control's default
        self._file_friction = None if m.tendon_friction is None else float(np.max(m.tendon_friction))
        if m.tendon_friction is not None:
            self.m = m = m.replace(tendon_friction=None)
        self.max_tension, self.min_tension, self.inverse_starts = float(max_tension), float(min_tension), \
            int(inverse_starts)
        T0 = np.ones(m.n_tendons) if tensions is None else np.asarray(tensions, float)
        self.server = server = viser.ViserServer(host=host, port=port, verbose=False)
        self.url = f"http://{host}:{server.get_port()}"
        length = m.straight_length
        cam = server.initial_camera
        cam.up = (0.0, 0.0, 1.0)
        cam.position = (1.2 * length, -1.2 * length, 1.6 * length)  # above the tip: its ellipsoid shows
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
        with gui.add_folder("Inverse"):
            self.inverse_mode = gui.add_checkbox("drag a tip target", False)
            self.inverse_readout = gui.add_markdown("off: the sliders set the tensions")
        with gui.add_folder("Stiffness ellipsoid"):
            self.show_ellipsoid = gui.add_checkbox("show at the tip", True)
            self.ellipsoid_force = gui.add_number("force F (N)", _nice_force(m, T0), min=1e-6, step=1e-3)
            gui.add_markdown("tip displacements under all tip forces of size F: semi-axes F x eigenvalues "
                             "of C[:3, :3] (a zero one drawn at 1%)")
        self._add_friction_gui()
        self._add_displacement_controls(displacements, max_displacement)
        self.readout = gui.add_markdown("")
        self.state = {}
        self.target = None
        self._ellipsoid = None
        self._quiet = False  # set while the inverse mode writes the sliders
        self._pending = None
        self._busy = threading.Lock()
        for h in self.sliders + [self.gravity, self.tip_force, self.show_ellipsoid, self.ellipsoid_force]:
            h.on_update(lambda _event: None if self._quiet else self.update())
        self.inverse_mode.on_update(lambda _event: self._toggle_inverse())
        self.friction.on_update(lambda _event: None if self._quiet else self.update())
        self.update()

    def tensions(self) -> np.ndarray:
        return np.array([s.value for s in self.sliders], float)

    def loads(self):
        """The GUI's loads, or None when gravity and tip force are both zero."""
        from ._loads import Loads

        g, f = tuple(self.gravity.value), tuple(self.tip_force.value)
        return Loads(gravity=g, tip_force=f) if any(g) or any(f) else None

    def _toggle_inverse(self):
        if self.inverse_mode.value and self.target is None:
            tip = self.state.get("tip_position_mm")
            start = np.asarray(tip, float) * 1e-3 if tip is not None else np.array([0, 0, self.m.straight_length])
            self.target = self.server.scene.add_transform_controls(
                "/target", scale=0.25 * self.m.straight_length, disable_rotations=True, position=start)
            self.target.on_update(lambda _event: self._drag(np.array(self.target.position, float)))
            self.inverse_readout.content = "drag the target: the tensions follow"
        elif not self.inverse_mode.value and self.target is not None:
            self.target.remove()
            self.target = None
            self.inverse_readout.content = "off: the sliders set the tensions"

    def _drag(self, position):
        """Coalesce drag events: solve the latest target, drop the ones passed while busy."""
        self._pending = position
        while self._pending is not None:
            if not self._busy.acquire(blocking=False):
                return  # the running solve picks the new target up when it is done
            try:
                p, self._pending = self._pending, None
                if p is not None:
                    self.inverse(p)
            finally:
                self._busy.release()

    def inverse(self, position):
        """Tensions for a tip target (the inverse mode's handler): solve, set the sliders, move the scene.

        Parameters
        ----------
        position : array_like, shape (3,)
            m, world frame.

        Returns
        -------
        TipSolution or None
            :func:`vnlkit.tensions_for_tip` with this viewer's bounds and loads (None if it raised).
        """
        from ._inverse import tensions_for_tip

        p = np.asarray(position, float)
        try:
            sol = tensions_for_tip(self.m, p, min_tension=self.min_tension, max_tension=self.max_tension,
                                   loads=self.loads(), starts=self.inverse_starts)
        except ValueError as e:
            self.inverse_readout.content = f"**cannot solve:** {e}"
            self.state["inverse"] = {"target_m": p.tolist(), "error": str(e)}
            return None
        self._quiet = True
        try:
            for s, t in zip(self.sliders, sol.tensions):
                s.value = float(t)
        finally:
            self._quiet = False
        self.update()
        q = p * 1e3
        verdict = "reached" if sol.reachable else f"**not reachable**: nearest {sol.position_error * 1e3:.3f} mm away"
        self.inverse_readout.content = (f"**target (mm):** x {q[0]:.3f}, y {q[1]:.3f}, z {q[2]:.3f}: {verdict}\n\n"
                                        f"**tensions (N):** " + ", ".join(f"{t:.3f}" for t in sol.tensions))
        self.state["inverse"] = {"target_m": p.tolist(), "tensions": sol.tensions.tolist(),
                                 "reachable": sol.reachable, "position_error_m": sol.position_error}
        return sol

    def _draw_ellipsoid(self, C, centre):
        from ._stiffness import compliance_directions

        d = compliance_directions(C)
        F = float(self.ellipsoid_force.value)
        semi = F * d.compliances  # m, ascending
        V = d.directions.copy()
        if np.linalg.det(V) < 0:
            V[:, 0] = -V[:, 0]
        self.state["ellipsoid"] = {"force_N": F, "semi_axes_m": semi.tolist(), "axes": V.tolist(),
                                   "centre_m": np.asarray(centre).tolist()}
        visible = bool(self.show_ellipsoid.value) and semi.max() > 0
        drawn = np.maximum(semi, 0.01 * semi.max()) if semi.max() > 0 else np.ones(3)
        self._ellipsoid = self.server.scene.add_icosphere(
            "/tip_ellipsoid", radius=1.0, color=(250, 170, 40), subdivisions=3, scale=tuple(float(x) for x in drawn),
            opacity=0.5, wxyz=_wxyz(V), position=np.asarray(centre, float), visible=visible, cast_shadow=False,
            receive_shadow=False)

    def update(self):
        """Solve for the GUI's current tensions and loads and move the scene."""
        from ._stiffness import tip_compliance

        if self.displacement_mode is not None and self.displacement_mode.value:
            return self._update_displacements()
        m = self.m
        T = self.tensions()
        loads = self.loads()
        try:
            res = solve(m, T, loads=loads)
        except ValueError as e:  # a slack joint, a failed loaded solve: say so, keep the last shape
            self.readout.content = f"**cannot solve:** {e}"
            self.state = {**self.state, "error": str(e), "tensions": T.tolist()}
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
            self._draw_ellipsoid(C, res.tip_pose[:3, 3])
        stiff = _stiffness_text(C)
        p = res.tip_pose[:3, 3] * 1e3
        bend = math.degrees(math.acos(max(-1.0, min(1.0, res.tip_pose[2, 2]))))
        angles = ", ".join(f"{math.degrees(a) + 0.0:.3f}".replace("-0.000", "0.000") for a in res.joint_angles)
        extra = ""
        ell = self.state.get("ellipsoid", {})
        ell_text = (f"\n\n**ellipsoid (F = {ell['force_N']:.4g} N):** semi-axes "
                    + ", ".join(f"{1e3 * a:.3g}" for a in ell["semi_axes_m"]) + " mm") if ell else ""
        if res.method == "loaded":
            extra = (f"\n\nNewton: {int(res.iterations)} iterations, residual {float(res.residual):.1e} N m, "
                     f"{'stable' if bool(res.stable) else '**unstable**'}")
        self.readout.content = (f"**joint angles (deg):** {angles}\n\n**tip (mm):** x {p[0]:.3f}, y {p[1]:.3f}, "
                                f"z {p[2]:.3f}; axis {bend:.2f} deg from z\n\n**tip stiffness:** {stiff}{ell_text}{extra}")
        self.state.pop("error", None)
        self.state = {**self.state, "tensions": T.tolist(), "joint_angles_rad": res.joint_angles.tolist(),
                      "tip_position_mm": p.tolist()}
        self._update_band(T, loads, res)

    # ------------------------------------------------------------------------------------ friction band
    BAND_COLOURS = {"pulling": (235, 120, 30), "releasing": (110, 80, 210)}

    def _add_friction_gui(self):
        """The friction folder: a coefficient slider and the band's readout; the band's meshes are made lazily."""
        gui = self.server.gui
        mu0 = self._file_friction or 0.0
        with gui.add_folder("Friction"):
            self.friction = gui.add_slider("mu (every tendon)", 0.0, max(1.0, mu0), 0.01, mu0)
            gui.add_markdown("above 0: the **pulling** (orange) and **releasing** (purple) sliding branches at these "
                             "tensions, drawn faintly around the frictionless shape")
            self.band_readout = gui.add_markdown("off (mu = 0)")
        self._band = {}
        self._band_lines = {}

    def _band_meshes(self, name):
        if name not in self._band:
            colour = self.BAND_COLOURS[name]
            handles = []
            for i in range(1, self.m.n_disks):  # the base does not move
                v, f = _mesh.disk_mesh(self.m, i, around=32, rings=3)
                handles.append(self.server.scene.add_mesh_simple(f"/band/{name}/disk{i}", v, f, color=colour,
                                                                 opacity=0.3, side="double", cast_shadow=False,
                                                                 receive_shadow=False))
            tip = self.server.scene.add_icosphere(f"/band/{name}/tip", radius=0.012 * self.m.straight_length,
                                                  color=colour, opacity=0.8, cast_shadow=False, receive_shadow=False)
            self._band[name] = (handles, tip)
        return self._band[name]

    def _show_band(self, visible: bool):
        for handles, tip in self._band.values():
            for h in handles + [tip]:
                h.visible = visible
        for h in self._band_lines.values():
            h.visible = visible

    def _update_band(self, T, loads, res):
        """Solve and draw the two sliding branches at ``T`` (``res``: the frictionless equilibrium)."""
        mu = float(self.friction.value)
        if mu <= 0:
            self._show_band(False)
            self.state["band"] = None
            self.band_readout.content = "off (mu = 0)"
            return
        m = self.m
        try:
            pull = solve(m, T, loads=loads, friction=mu)
            rel = solve(m, T, loads=loads, friction=mu, sliding=-pull.sliding)
        except ValueError as e:
            self._show_band(False)
            self.state["band"] = {"friction": mu, "error": str(e)}
            self.band_readout.content = f"**band: cannot solve:** {e}"
            return
        band = {"friction": mu, "sliding": pull.sliding.tolist()}
        with self.server.atomic():
            for name, r in (("pulling", pull), ("releasing", rel)):
                handles, tip = self._band_meshes(name)
                poses = _mesh.disk_apex_poses(m, r.joint_angles)
                for i, h in enumerate(handles, start=1):
                    h.position = poses[i, :3, 3]
                    h.wxyz = _wxyz(poses[i, :3, :3])
                    h.visible = True
                tip.position = r.tip_pose[:3, 3]
                tip.visible = True
                # the branch's backbone (disk apexes to the tip): a line stays visible through the disks
                pts = np.concatenate([poses[:, :3, 3], r.tip_pose[None, :3, 3]])
                self._band_lines[name] = self.server.scene.add_line_segments(
                    f"/band/{name}/backbone", np.stack([pts[:-1], pts[1:]], axis=1), self.BAND_COLOURS[name],
                    thickness=3.0, thickness_units="screen")
                band[name] = {"joint_angles_rad": r.joint_angles.tolist(),
                              "tip_position_mm": (r.tip_pose[:3, 3] * 1e3).tolist()}
        p0, p1 = list((np.asarray(band[k]["tip_position_mm"]) for k in ("pulling", "releasing")))
        here = res.tip_pose[:3, 3] * 1e3
        band["tip_band_mm"] = float(np.linalg.norm(p0 - p1))
        self.state["band"] = band
        fmt = ", ".join
        self.band_readout.content = (
            f"**mu = {mu:g}**: tip band {band['tip_band_mm']:.3f} mm wide\n\n"
            f"pulling tip (mm): {fmt(f'{v:.3f}' for v in p0)} ({np.linalg.norm(p0 - here):.3f} from frictionless)\n\n"
            f"releasing tip (mm): {fmt(f'{v:.3f}' for v in p1)} ({np.linalg.norm(p1 - here):.3f} from frictionless)")

    def stop(self):
        self.server.stop()

    # ------------------------------------------------------------------------------------------ displacement mode
    def _add_displacement_controls(self, displacements, max_displacement):
        """A folder with the mode's checkbox and a slider per actuator (mm), when every tendon has a stiffness."""
        from ._actuation import _elastic

        m, gui = self.m, self.server.gui
        self.displacement_mode, self.displacement_sliders = None, []
        try:
            _elastic(m)
        except ValueError:
            if displacements is not None:
                raise
            return  # no stiffnesses: no displacement mode
        lim = float(max_displacement) * 1e3
        D = np.zeros(m.n_tendons) if displacements is None else np.asarray(displacements, float) * 1e3
        with gui.add_folder("Displacements (mm)"):
            self.displacement_mode = gui.add_checkbox("displacement mode (motors)", displacements is not None)
            self.displacement_sliders = [gui.add_slider(f"d{j} (+ = pulled in)", -lim, lim, 0.001, float(D[j]))
                                         for j in range(m.n_tendons)]
            self.displacement_readout = gui.add_markdown("off: the tension sliders set the tensions")
        for h in self.displacement_sliders + [self.displacement_mode]:
            h.on_update(lambda _event: None if self._quiet else self.update())

    def displacements(self) -> np.ndarray:
        """m, the displacement sliders' values."""
        return np.array([s.value for s in self.displacement_sliders], float) * 1e-3

    def _update_displacements(self):
        """Displacement mode: solve :func:`vnlkit.solve_displacements`, set the tension sliders, move the scene."""
        from ._actuation import solve_displacements

        m = self.m
        D = self.displacements()
        loads = self.loads()
        try:
            res = solve_displacements(m, D, loads=loads)
        except ValueError as e:
            res, why = None, str(e)
        else:
            why = "; ".join(msg for _, msg in res.errors()) if not bool(res.valid) else None
        if why is not None:  # a slack joint, a failed solve: say so, keep the last shape
            self.readout.content = f"**cannot solve:** {why}"
            self.displacement_readout.content = "displacements (mm): " + ", ".join(f"{v:.3f}" for v in D * 1e3)
            self.state = {**self.state, "error": why, "displacements": D.tolist()}
            return
        phi, T = res.joint_angles, res.tensions
        self._quiet = True
        try:
            for s, t in zip(self.sliders, T):
                s.value = float(min(t, s.max))
        finally:
            self._quiet = False
        poses = _mesh.disk_apex_poses(m, phi)
        H = res.tendon_stiffness_matrix  # the joint stiffness with the motors held still
        J = kin.tip_jacobian(m, phi)
        C = J @ np.linalg.solve(H, J.T)
        with self.server.atomic():
            for i, h in enumerate(self._disks):
                h.position = poses[i, :3, 3]
                h.wxyz = _wxyz(poses[i, :3, :3])
            for j, path in enumerate(_mesh.tendon_paths(m, phi)):
                seg = np.stack([path[:-1], path[1:]], axis=1)
                colour = (np.array([160, 160, 160]) if res.slack[j] else
                          np.array([220, 40, 40]) if j % 2 == 0 else np.array([40, 90, 220]))
                self._tendons[j] = self.server.scene.add_line_segments(f"/tendon{j}", seg, colour, thickness=0.0004)
            self._tip.position = res.tip_pose[:3, 3]
            self._tip.wxyz = _wxyz(res.tip_pose[:3, :3])
            self._draw_ellipsoid(C, res.tip_pose[:3, 3])
        stiff = _stiffness_text(C)
        p = res.tip_pose[:3, 3] * 1e3
        angles = ", ".join(f"{math.degrees(a) + 0.0:.3f}".replace("-0.000", "0.000") for a in phi)
        slack = ", ".join(str(j) for j in np.flatnonzero(res.slack)) or "none"
        self.displacement_readout.content = (f"**tensions (N):** " + ", ".join(f"{t:.3f}" for t in T)
                                             + f"\n\n**slack tendons:** {slack}")
        self.readout.content = (f"**joint angles (deg):** {angles}\n\n**tip (mm):** x {p[0]:.3f}, y {p[1]:.3f}, "
                                f"z {p[2]:.3f}\n\n**tip stiffness, motors held:** {stiff}\n\nNewton: "
                                f"{int(res.iterations)} iterations, residual {float(res.residual):.1e} N m, "
                                f"{'stable' if bool(res.stable) else '**unstable**'}")
        self.state.pop("error", None)
        self.state = {**self.state, "displacements": D.tolist(), "tensions": T.tolist(),
                      "slack": res.slack.tolist(), "joint_angles_rad": phi.tolist(), "tip_position_mm": p.tolist()}


def _nice_force(m, T):
    """N: the 1-2-5 force nearest (in ratio) the one whose softest tip displacement is half the straight length."""
    from ._stiffness import tip_compliance

    try:
        c = float(np.linalg.eigvalsh(tip_compliance(m, T, None)[:3, :3]).max())
    except ValueError:
        c = float("nan")
    if not np.isfinite(c) or c <= 0:
        return 0.01
    f = 0.5 * m.straight_length / c
    e = 10.0 ** math.floor(math.log10(f))
    return float(min((k * e for k in (1, 2, 5, 10)), key=lambda x: abs(math.log(x / f))))


def serve(manipulator, tensions=None, *, port: int = 8080, host: str = "127.0.0.1", max_tension: float = 5.0,
          **displacement_mode):
    """Start a :class:`Viewer`, print its URL and serve until interrupted (``displacements``, ``max_displacement``:
    the displacement mode's, m)."""
    import time

    v = Viewer(manipulator, tensions, port=port, host=host, max_tension=max_tension, **displacement_mode)
    print(f"vnlkit viewer for {v.m.name or 'manipulator'}: {v.url}  (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        v.stop()
