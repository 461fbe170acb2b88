"""The ``vnlkit`` command line: one sub-command per job, ``--json`` wherever it prints numbers.

Files and flags use mm and degrees only where the name says so; JSON output
carries the unit in every key.  Bad input exits with code 2 and one line
``error: ...`` on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys

import numpy as np

from ._errors import VnlkitError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        raise _UsageError(message)


class _UsageError(Exception):
    pass


def _floats(text: str, flag: str, count: int | None = None) -> list[float]:
    parts = [p.strip() for p in text.split(",")]
    try:
        vals = [float(p) for p in parts]  # an empty field ("1,,2") is an error too
    except ValueError:
        raise _UsageError(f"{flag}: expected comma-separated numbers, got {text!r}") from None
    if count is not None and len(vals) != count:
        raise _UsageError(f"{flag}: expected {count} numbers, got {len(vals)} ({text!r})")
    bad = [v for v in vals if not math.isfinite(v)]
    if bad:
        raise _UsageError(f"{flag}: every value must be finite, got {text!r}")
    return vals


def _loads_from_args(m, args):
    """The file's loads, overridden flag by flag."""
    from ._loads import Loads

    base = m.loads or Loads()
    if getattr(args, "no_loads", False):
        given = [f for f in ("gravity", "tip_force", "tip_moment") if getattr(args, f, None) is not None]
        if given:
            raise _UsageError(f"--no-loads contradicts --{given[0].replace('_', '-')}: give one or the other")
        base = Loads()
    kw = dict(gravity=base.gravity, tip_force=base.tip_force, tip_moment=base.tip_moment,
              point_forces=base.point_forces)
    if getattr(args, "gravity", None) is not None:
        kw["gravity"] = _floats(args.gravity, "--gravity", 3)
    if getattr(args, "tip_force", None) is not None:
        kw["tip_force"] = _floats(args.tip_force, "--tip-force", 3)
    if getattr(args, "tip_moment", None) is not None:
        kw["tip_moment"] = _floats(args.tip_moment, "--tip-moment", 3)
    return Loads(**kw)


def _tensions(m, text: str, flag: str = "--tensions") -> np.ndarray:
    return _per_tendon(m, text, flag, "tensions")


def _rpy_deg(R):
    """Roll-pitch-yaw (x-y-z extrinsic, i.e. R = Rz(yaw) Ry(pitch) Rx(roll)) in degrees.

    Closed form (no scipy import: it would double the command's start-up); at pitch +-90 deg the roll is
    taken as 0, as scipy's ``Rotation.as_euler("xyz")`` does.
    """
    R = np.asarray(R, float)
    cp = math.hypot(R[0, 0], R[1, 0])
    pitch = math.atan2(-R[2, 0], cp)
    if cp > 1e-12:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:
        roll = 0.0
        yaw = math.atan2(-R[0, 1], R[1, 1])
    return np.degrees([roll, pitch, yaw])


def _rotvec(R):
    """Rotation vector (axis x angle, rad) of a rotation matrix, through its unit quaternion (stable near pi)."""
    R = np.asarray(R, float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    cand = [tr, R[0, 0], R[1, 1], R[2, 2]]
    i = int(np.argmax(cand))
    if i == 0:
        w = math.sqrt(1.0 + tr) / 2
        v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (4 * w)
    else:
        a, b, c = (i - 1), i % 3, (i + 1) % 3
        q = np.zeros(3)
        q[a] = math.sqrt(max(1.0 + R[a, a] - R[b, b] - R[c, c], 0.0)) / 2
        q[b] = (R[b, a] + R[a, b]) / (4 * q[a])
        q[c] = (R[c, a] + R[a, c]) / (4 * q[a])
        w = (R[c, b] - R[b, c]) / (4 * q[a])
        v = q
    if w < 0:
        w, v = -w, -v
    s = float(np.linalg.norm(v))
    return np.zeros(3) if s == 0 else v * (2 * math.atan2(s, w) / s)


def _result_json(m, T, res) -> dict:
    R = res.tip_pose[:3, :3]
    # a flagged row holds NaN (docs/conventions.md): no rotation to convert
    rotvec = _rotvec(R) if bool(res.valid) else np.full(3, np.nan)
    out = {
        "manipulator": m.name,
        "tensions_N": T.tolist(),
        "joint_angles_deg": np.degrees(res.joint_angles).tolist(),
        "joint_angles_rad": res.joint_angles.tolist(),
        "tip_pose": res.tip_pose.tolist(),
        "tip_position_mm": (res.tip_pose[:3, 3] * 1e3).tolist(),
        "tip_rotation_vector_rad": rotvec.tolist(),
        "tip_rpy_deg": (_rpy_deg(R) if bool(res.valid) else np.full(3, np.nan)).tolist(),
        "contact_forces_N": res.contact_forces.tolist(),
        "contact_moments_Nm": res.contact_moments.tolist(),
        "contact_frame": "disk k's paper frame: origin at mid-length, z along the axis, x along joint k's rolling axis",
        "tendon_length_changes_mm": (res.tendon_length_changes * 1e3).tolist(),
        "in_contact_range": res.in_contact_range.tolist(),
        "status": int(res.status),
        "valid": bool(res.valid),
        "stable": bool(res.stable),
        "min_stiffness_eigenvalue_Nm_per_rad": float(res.min_eigenvalue),
        "method": res.method,
    }
    from ._feasibility import colliding_disks

    def num(v):  # JSON has no inf / NaN: null
        return float(v) if np.isfinite(v) else None

    out.update({
        "clearance_mm": num(res.clearance * 1e3),
        "self_collision": bool(res.collides),
        "colliding_disks": list(colliding_disks(res)),
        "contact_normal_forces_N": [num(v) for v in res.contact_normal_forces],
        "contact_tangential_forces_N": [num(v) for v in res.contact_tangential_forces],
        "contact_separates": [bool(v) for v in res.contact_separates],
        "required_contact_friction": [num(v) for v in res.required_contact_friction],
        "feasible": bool(res.feasible),
    })
    if res.friction is not None:
        out.update(friction=res.friction.tolist(), sliding=res.sliding.tolist(),
                   span_tensions_N=res.span_tensions.tolist())
    if res.method == "loaded":
        out.update(converged=bool(res.converged), iterations=int(res.iterations),
                   residual_Nm=float(res.residual))
        L = res.loads
        out["loads"] = {"gravity_m_s2": list(L.gravity), "tip_force_N": list(L.tip_force),
                        "tip_moment_Nm": list(L.tip_moment)}

    def finite(v):  # strict JSON: a flagged row's NaN (and an infinite value) becomes null
        if isinstance(v, float):
            return v if math.isfinite(v) else None
        if isinstance(v, list):
            return [finite(x) for x in v]
        if isinstance(v, dict):
            return {k: finite(x) for k, x in v.items()}
        return v

    return finite(out)


JSON_SCHEMA_VERSION = 1


def _print_json(args, doc) -> None:
    """Print one JSON object: ``schema`` (``vnlkit.COMMAND``), ``schema_version``, ``vnlkit_version`` first,
    then the command's keys, each with its unit in its name (docs/json.md).  Strict JSON: NaN and infinite
    values are ``null``, and ``-0.0`` is written ``0.0``."""
    from . import __version__

    def clean(v):
        if isinstance(v, (float, np.floating)):
            v = float(v)
            return None if not math.isfinite(v) else (0.0 if v == 0 else v)
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, dict):
            return {("tip_pose_m" if k == "tip_pose" else k): clean(x) for k, x in v.items()}
        if isinstance(v, np.ndarray):
            return clean(v.tolist())
        if isinstance(v, (np.integer, np.bool_)):
            return v.item()
        return v

    head = {"schema": f"vnlkit.{args.command}", "schema_version": JSON_SCHEMA_VERSION, "vnlkit_version": __version__}
    print(json.dumps({**head, **clean(doc)}, indent=2, allow_nan=False))


def _f(v: float, digits: int) -> str:
    """Fixed-point text without a "-0.00"."""
    s = f"{v:.{digits}f}"
    return f"{0.0:.{digits}f}" if float(s) == 0 else s


def _table(headers, rows, aligns=None) -> str:
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    lines = []
    for q, r in enumerate(cells):
        lines.append("  ".join(c.rjust(w) for c, w in zip(r, widths)).rstrip())
        if q == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _print_result(m, T, res):
    print(f"{m.name or 'manipulator'}: {m.n_disks} disks, {m.n_joints} joints, {m.n_tendons} tendons")
    print("tensions (N): " + ", ".join(f"{t:g}" for t in T))
    if res.method == "loaded":
        L = res.loads
        print(f"loads: gravity {list(L.gravity)} m/s^2, tip force {list(L.tip_force)} N, tip moment "
              f"{list(L.tip_moment)} N m; Newton: {int(res.iterations)} iterations, residual "
              f"{float(res.residual):.2e} N m")
    if res.friction is not None:
        print("friction: " + ", ".join(f"{x:g}" for x in res.friction) + "; sliding (+1 toward the actuator): "
              + ", ".join(f"{int(x):+d}" for x in res.sliding))
        for j in range(m.n_tendons):
            e = int(m.tendon_end_disks[j])
            print(f"  tendon {j}: span tensions (N) joint 1 .. {e}: "
                  + " ".join(f"{t:.4g}" for t in res.span_tensions[j, :e]))
    rows = []
    normal, mu = res.contact_normal_forces, res.required_contact_friction
    for k in range(m.n_joints):
        rows.append([k + 1, f"{math.degrees(m.joint_orientations[k]):.1f}", _f(math.degrees(res.joint_angles[k]), 4),
                     f"{math.degrees(m.contact_range[k]):.1f}",
                     f"{np.linalg.norm(res.contact_forces[k]):.4f}", f"{np.linalg.norm(res.contact_moments[k]) * 1e3:.4f}",
                     _f(normal[k], 4), "lift-off" if normal[k] < 0 else ("-" if not np.isfinite(mu[k]) else f"{mu[k]:.4f}")])
    print(_table(["joint", "theta (deg)", "angle (deg)", "range +/- (deg)", "|contact force| (N)",
                  "|contact moment| (N mm)", "normal force (N)", "friction needed"], rows))
    if not bool(res.valid):  # a flagged row holds NaN: say why instead of printing a pose
        print("warning: " + "; ".join(msg for _, msg in res.errors()))
        return
    p = res.tip_pose[:3, 3] * 1e3
    R = res.tip_pose[:3, :3]
    bend = math.degrees(math.acos(max(-1.0, min(1.0, R[2, 2]))))
    print(f"tip position (mm): x {_f(p[0], 4)}  y {_f(p[1], 4)}  z {_f(p[2], 4)}")
    rpy = _rpy_deg(R)
    print(f"tip orientation: roll {rpy[0]:.4f}  pitch {rpy[1]:.4f}  yaw {rpy[2]:.4f} deg "
          f"(R = Rz(yaw) Ry(pitch) Rx(roll)); tip axis {bend:.4f} deg from world z")
    for row in R:
        print("  [" + "  ".join(f"{v: .6f}" for v in row) + "]")
    print(f"clearance between non-adjacent disks (mm): {res.clearance * 1e3:.4f}")
    if bool(res.collides):
        from ._feasibility import colliding_disks

        print(f"warning: self-collision: disks {', '.join(map(str, colliding_disks(res)))} overlap a non-adjacent "
              f"disk (clearance {res.clearance * 1e3:.4f} mm)")
    if res.contact_separates.any():
        ks = ", ".join(str(k + 1) for k in np.flatnonzero(res.contact_separates))
        print(f"warning: contact separation at joint(s) {ks}: the contact force would pull the disks apart "
              f"(negative normal force)")
    if not bool(res.stable):
        print(f"warning: unstable equilibrium (smallest stiffness eigenvalue {float(res.min_eigenvalue):.3g} N m/rad)")


def cmd_solve(args):
    from ._io import load
    from ._solve import solve

    m = load(args.source)
    if args.displacements_mm is not None:
        return _solve_displacements(m, args)
    if args.stiffness_N_per_mm is not None or args.pretension_N is not None:
        raise _UsageError("--stiffness-N-per-mm and --pretension-N apply only with --displacements-mm")
    T = _tensions(m, args.tensions)
    loads = _loads_from_args(m, args)
    friction, sliding = _friction_args(m, args)
    # one state: the numpy path (same numbers to 1e-12) starts in a fraction of numba's import time
    res = solve(m, T, loads=loads, method=args.method, kernel="numpy", friction=friction, sliding=sliding)
    if args.json:
        _print_json(args, _result_json(m, T, res))
    else:
        _print_result(m, T, res)
    return 0


def _friction_flag(m, text):
    """``--friction``: one coefficient (a float) or one per tendon (an array), each >= 0."""
    mu = _floats(text, "--friction")
    if len(mu) not in (1, m.n_tendons):
        raise _UsageError(f"--friction: give one coefficient or {m.n_tendons} (one per tendon), got {len(mu)} "
                          f"({text!r})")
    if any(v < 0 for v in mu):
        raise _UsageError(f"--friction: coefficients must be >= 0, got {text!r}")
    return mu[0] if len(mu) == 1 else np.array(mu)


def _friction_args(m, args):
    """``(friction, sliding)`` from ``--friction`` and ``--sliding`` (None where not given), checked."""
    friction = None if args.friction is None else _friction_flag(m, args.friction)
    sliding = None
    if args.sliding is not None:
        sliding = _floats(args.sliding, "--sliding", m.n_tendons)
        if any(v not in (1.0, -1.0) for v in sliding):
            raise _UsageError(f"--sliding: each tendon +1 (toward its actuator) or -1 (away), got {args.sliding!r}")
    return friction, sliding


def _solve_displacements(m, args):
    """``solve --displacements-mm``: elastic tendons driven by actuator displacements (docs/model.md, section 7)."""
    from ._actuation import solve_displacements

    D = _per_tendon(m, args.displacements_mm, "--displacements-mm", "displacements") * 1e-3
    k, T0 = _elastic_args(m, args)
    loads = _loads_from_args(m, args)
    friction, sliding = _friction_args(m, args)
    res = solve_displacements(m, D, loads=loads, stiffnesses=k, pretensions=T0, friction=friction, sliding=sliding)
    T = res.tensions
    extra = {"displacements_mm": (D * 1e3).tolist(), "slack": res.slack.tolist(),
             "tendon_stiffnesses_N_per_mm": (res.stiffnesses * 1e-3).tolist(),
             "pretensions_N": res.pretensions.tolist(), "converged": bool(res.converged),
             "iterations": int(res.iterations), "residual_Nm": float(res.residual)}
    if res.loads is not None:
        L = res.loads
        extra["loads"] = {"gravity_m_s2": list(L.gravity), "tip_force_N": list(L.tip_force),
                          "tip_moment_Nm": list(L.tip_moment)}
    if not res.valid:  # e.g. a slack joint: undefined angles are null, never numbers
        def clean(v):
            if isinstance(v, list):
                return [clean(x) for x in v]
            return None if isinstance(v, float) and not math.isfinite(v) else v

        phi = res.joint_angles
        out = {"manipulator": m.name, "tensions_N": clean(T.tolist()), "joint_angles_deg": clean(np.degrees(phi).tolist()),
               "joint_angles_rad": clean(phi.tolist()), "status": int(res.status), "valid": False,
               "error": "; ".join(msg for _, msg in res.errors()), "method": res.method, **extra}
        if args.json:
            _print_json(args, out)
        else:
            print(f"{m.name or 'manipulator'}: {m.n_disks} disks, {m.n_joints} joints, {m.n_tendons} tendons")
            print("displacements (mm): " + ", ".join(f"{v:g}" for v in D * 1e3))
            print("tensions (N): " + ", ".join("undefined" if not np.isfinite(t) else f"{t:g}" for t in T)
                  + "; slack: " + (", ".join(str(j) for j in np.flatnonzero(res.slack)) or "none"))
            print("joint angles (deg): " + ", ".join("undefined" if not np.isfinite(a) else _f(math.degrees(a), 4)
                                                    for a in phi))
            print("warning: " + out["error"])
        return 0
    if args.json:
        out = _result_json(m, T, res)
        out.update(extra)
        _print_json(args, out)
        return 0
    print("displacements (mm): " + ", ".join(f"{v:g}" for v in D * 1e3) + "; slack tendons: "
          + (", ".join(str(j) for j in np.flatnonzero(res.slack)) or "none")
          + f"; Newton: {int(res.iterations)} iterations, residual {float(res.residual):.2e} N m")
    _print_result(m, T, res)
    return 0


def cmd_show(args):
    from ._io import load

    m = load(args.source)
    masses, source = m.masses, m.mass_note
    if args.json:
        _print_json(args, {
            "name": m.name, "n_disks": m.n_disks, "n_joints": m.n_joints, "n_tendons": m.n_tendons,
            "straight_length_mm": m.straight_length * 1e3,
            "disks": [{"length_mm": L * 1e3, "radius_mm": c * 1e3, "mass_g": w * 1e3}
                      for L, c, w in zip(m.disk_lengths, m.disk_radii, masses)],
            "mass_source": source,
            "joints": [{"orientation_deg": math.degrees(t),
                        "curve_radius_mm": r * 1e3 if js.equal_circles else None,
                        "lower_face": js.lower.mapping(), "upper_face": js.upper.mapping(),
                        "contact_range_deg": math.degrees(b)}
                       for t, r, b, js in zip(m.joint_orientations, m.curve_radii, m.contact_range,
                                              m.joint_shapes)],
            "tendons": [{"angle_deg": math.degrees(t), "offset_mm": d * 1e3, "end_disk": int(e),
                         "joints_crossed": list(range(1, int(e) + 1)),
                         **({} if m.tendon_friction is None else {"friction": float(m.tendon_friction[j])})}
                        for j, (t, d, e) in enumerate(zip(m.tendon_angles, m.tendon_offsets, m.tendon_end_disks))],
        })
        return 0
    print(f"{m.name or args.source}: {m.n_disks} disks (base = disk 0, fixed), {m.n_joints} rolling joints, "
          f"{m.n_tendons} tendons; straight length {m.straight_length * 1e3:g} mm")
    print()
    print(_table(["disk", "length (mm)", "radius (mm)", "mass (g)"],
                 [[i, f"{m.disk_lengths[i] * 1e3:g}", f"{m.disk_radii[i] * 1e3:g}", f"{masses[i] * 1e3:.4g}"]
                  for i in range(m.n_disks)]))
    print(f"masses: {source}")
    for note in m.geometry_notes():
        print(f"note: {note}")
    print()
    def faces(k):
        js = m.joint_shapes[k]
        if js.equal_circles:
            return f"{m.curve_radii[k] * 1e3:g}"
        return f"{js.lower.describe()} / {js.upper.describe()}"

    header = "curve radius (mm)" if m.equal_circles else "faces (mm): lower / upper"
    print(_table(["joint", "between disks", "theta (deg)", header, "contact range +/- (deg)", "tendons"],
                 [[k + 1, f"{k}/{k + 1}", f"{math.degrees(m.joint_orientations[k]):g}",
                   faces(k), f"{math.degrees(m.contact_range[k]):.2f}",
                   ",".join(str(j) for j in np.flatnonzero(m.crossing[:, k]))] for k in range(m.n_joints)]))
    if m.equal_circles:
        print("contact range: |phi| <= 2 asin(min(1, c/r)), c the smaller disk radius at the joint")
    else:
        print("contact range: where the rolling contact (equal arcs from the two apexes) reaches either disk's rim")
    print()
    mu = m.tendon_friction
    print(_table(["tendon", "angle (deg)", "offset (mm)", "knotted on disk", "crosses joints"]
                 + ([] if mu is None else ["friction"]),
                 [[j, f"{math.degrees(m.tendon_angles[j]):g}", f"{m.tendon_offsets[j] * 1e3:g}",
                   int(m.tendon_end_disks[j]), f"1-{int(m.tendon_end_disks[j])}"]
                  + ([] if mu is None else [f"{mu[j]:g}"]) for j in range(m.n_tendons)]))
    if m.loads is not None:
        L = m.loads
        print()
        print(f"loads (file): gravity {list(L.gravity)} m/s^2, tip force {list(L.tip_force)} N, "
              f"tip moment {list(L.tip_moment)} N m, {len(L.point_forces)} point forces")
    return 0


def cmd_reproduce(args):
    from ._io import load
    from ._paper import TABLE_II, paper_cases
    from ._solve import solve

    report = {"manipulators": []}
    failures = 0
    lengths = {"paper-1": 120.0, "paper-2": 120.0, "paper-3": 120.0, "paper-4": 108.0, "paper-5": 108.0,
               "paper-6": 120.0}
    lines = []
    for name in lengths:
        m = load(name)
        cases = paper_cases(name)
        T = np.array([c.tensions for c in cases])
        res = solve(m, T)
        rec = solve(m, T, method="recursion")
        straight = float(solve(m, np.ones(m.n_tendons)).tip_pose[2, 3]) * 1e3
        agree = float(np.max(np.abs(res.joint_angles - rec.joint_angles)))
        lines.append(f"{name}: {m.n_joints} joints, {m.n_tendons} tendons; straight length {straight:.6f} mm "
                     f"(paper: {lengths[name]:g} mm)")
        ok_len = abs(straight - lengths[name]) < 1e-9
        failures += not ok_len
        rows = []
        for c, phi, pose in zip(cases, res.joint_angles, res.tip_pose):
            p = pose[:3, 3] * 1e3
            rows.append([c.case, ",".join(f"{t:g}" for t in c.tensions)] + [_f(v, 2) for v in np.degrees(phi)]
                        + [_f(p[0], 2), _f(p[1], 2), _f(p[2], 2), f"{c.adams_angle_error_deg}/{c.adams_tip_error_mm}"])
        headers = ["case", "tensions (N)"] + [str(k) for k in range(1, m.n_joints + 1)] + \
                  ["tip x (mm)", "y", "z", "Adams dev. (deg/mm)"]
        lines.append("joint angles (deg), Table II layout:")
        lines.append(_table(headers, rows))
        lines.append(f"closed form vs recursion: max |difference| {agree:.1e} rad")
        failures += not agree < 1e-12
        check = None
        if name in TABLE_II:
            dev = float(np.max(np.abs(np.degrees(res.joint_angles[-1]) - np.array(TABLE_II[name]))))
            check = dev
            ok = dev <= 0.005 + 1e-9
            failures += not ok
            lines.append(f"Table II row {name[-1]} (last case): max deviation {dev:.4f} deg "
                         f"{'PASS' if ok else 'FAIL'} (printed to 0.01 deg)")
        lines.append("")
        report["manipulators"].append({
            "name": name, "straight_length_mm": straight, "paper_length_mm": lengths[name],
            "closed_form_vs_recursion_rad": agree, "table_ii_max_deviation_deg": check,
            "cases": [{"case": c.case, "tensions_N": list(c.tensions),
                       "joint_angles_deg": np.degrees(phi).tolist(), "tip_position_mm": (pose[:3, 3] * 1e3).tolist(),
                       "adams_angle_error_deg": c.adams_angle_error_deg, "adams_tip_error_mm": c.adams_tip_error_mm}
                      for c, phi, pose in zip(cases, res.joint_angles, res.tip_pose)]})
    summary = "all checks passed" if not failures else f"{failures} check(s) FAILED"
    report["failures"] = failures
    if args.json:
        _print_json(args, report)
    else:
        print("Reproducing Huang et al., 'A Static Model for a Stiffness-Adjustable Snake-Like Robot' "
              "(Tables I and II)\n")
        print("\n".join(lines))
        print(summary)
    if getattr(args, "plots", None):
        from .viz import reproduce_plots

        for path in reproduce_plots(args.plots):
            print(f"wrote {path}")
    return 0 if not failures else 1


def _matrix_lines(M, fmt="{: .4e}") -> list[str]:
    return ["  [" + "  ".join(fmt.format(v) for v in row) + "]" for row in M]


def cmd_stiffness(args):
    from ._io import load
    from ._stiffness import compliance_directions, joint_stiffness, tip_compliance

    m = load(args.source)
    T = _tensions(m, args.tensions)
    loads = _loads_from_args(m, args)
    K = joint_stiffness(m, T, loads=loads)
    C = tip_compliance(m, T, loads=loads)
    dirs = compliance_directions(C)
    if args.json:
        _print_json(args, {
            "tensions_N": T.tolist(), "joint_stiffness_Nm_per_rad": K.tolist(),
            "tip_compliance": C.tolist(),
            "tip_compliance_units": "rows/cols [force N (3); moment N m (3)] -> [displacement m (3); rotation rad (3)]",
            "translational_compliances_m_per_N": dirs.compliances.tolist(),
            "translational_directions": dirs.directions.T.tolist(),
            "stiffest_direction": dirs.stiffest.tolist(), "softest_direction": dirs.softest.tolist(),
            "rigid_directions": dirs.rigid.T.tolist()})
        return 0
    print(f"{m.name or args.source}: tensions (N) " + ", ".join(f"{t:g}" for t in T))
    print("joint stiffness K (N m/rad), the potential's Hessian:")
    if np.allclose(K, np.diag(np.diag(K)), atol=1e-15):
        print("  diagonal (joints decouple without loads): " + ", ".join(f"{v:.6g}" for v in np.diag(K)))
    else:
        print("\n".join(_matrix_lines(K)))
    print("tip compliance C, [force N; moment N m] -> [displacement m; rotation rad], world frame:")
    print("\n".join(_matrix_lines(C)))
    print("principal directions of the tip's force -> displacement compliance (world frame):")
    for lam, v in zip(dirs.compliances, dirs.directions.T):
        tag = "rigid" if lam == 0 else f"{lam * 1e3:.6g} mm/N  (stiffness {1 / lam:.6g} N/m)"
        print(f"  [{v[0]: .4f} {v[1]: .4f} {v[2]: .4f}]  {tag}")
    print(f"stiffest compliant direction: {np.round(dirs.stiffest, 4).tolist()}; softest: "
          f"{np.round(dirs.softest, 4).tolist()}")
    if dirs.rigid.shape[1]:
        print("directions no tension can stiffen or soften (carried by the rigid contacts, rigid in this model): "
              + "; ".join(str(np.round(v, 4).tolist()) for v in dirs.rigid.T))
    else:
        print("directions no tension can stiffen: none -- every tip direction is compliant, and scaling "
              "every tension by s divides the compliance by s")
    return 0


def cmd_inverse(args):
    from ._inverse import tensions_for_angles, tensions_for_tip
    from ._io import load
    from ._solve import solve

    m = load(args.source)
    loads = _loads_from_args(m, args)
    if (args.angles_deg is None) == (args.tip_mm is None):
        raise _UsageError("give exactly one of --angles-deg and --tip-mm")
    if args.displacements or args.stiffness_N_per_mm is not None or args.pretension_N is not None:
        return _inverse_displacements(m, args, loads)
    if args.min_tension < 0:
        raise _UsageError(f"--min-tension: must be >= 0, got {args.min_tension:g}")
    out = {}
    if args.angles_deg is not None:
        phi = np.radians(_floats(args.angles_deg, "--angles-deg", m.n_joints))
        stiff = None if args.stiffness is None else _floats(args.stiffness, "--stiffness")
        if stiff is not None and len(stiff) not in (1, m.n_joints):
            raise _UsageError(f"--stiffness: give 1 or {m.n_joints} values, got {len(stiff)}")
        T = tensions_for_angles(m, phi, min_tension=args.min_tension, stiffness=stiff, loads=loads)
        res = solve(m, T, loads=loads)
        out = {"tensions_N": T.tolist(), "joint_angles_deg": np.degrees(res.joint_angles).tolist(),
               "max_angle_error_rad": float(np.abs(res.joint_angles - phi).max()),
               "tip_position_mm": (res.tip_pose[:3, 3] * 1e3).tolist()}
    else:
        p = np.array(_floats(args.tip_mm, "--tip-mm", 3)) * 1e-3
        R = None
        if args.rpy_deg is not None:
            from scipy.spatial.transform import Rotation

            R = Rotation.from_euler("xyz", _floats(args.rpy_deg, "--rpy-deg", 3), degrees=True).as_matrix()
        sol = tensions_for_tip(m, p, R, min_tension=args.min_tension, loads=loads)
        out = {"tensions_N": sol.tensions.tolist(), "joint_angles_deg": np.degrees(sol.joint_angles).tolist(),
               "tip_position_mm": (sol.tip_pose[:3, 3] * 1e3).tolist(), "tip_pose": sol.tip_pose.tolist(),
               "position_error_mm": sol.position_error * 1e3, "orientation_error_deg": np.degrees(sol.orientation_error),
               "reachable": sol.reachable, "forward_solves": sol.nfev}
        if not sol.reachable:  # the same exit as for angles the layout cannot hold: 2, one line
            raise _UsageError(
                f"the tip target ({', '.join(f'{v:g}' for v in p * 1e3)}) mm is not reachable with this tendon layout "
                f"and every tension >= {args.min_tension:g} N; nearest reachable tip position (mm): "
                f"[{', '.join(f'{v:.4f}' for v in out['tip_position_mm'])}] (error {out['position_error_mm']:.4g} mm"
                f", {out['orientation_error_deg']:.4g} deg) with tensions (N) "
                f"[{', '.join(f'{t:.6g}' for t in out['tensions_N'])}]")
    if args.json:
        _print_json(args, out)
    else:
        print(f"{m.name or args.source}: tensions (N) " + ", ".join(f"{t:.6g}" for t in out["tensions_N"]))
        print("joint angles (deg): " + ", ".join(_f(v, 4) for v in out["joint_angles_deg"]))
        print("tip position (mm): " + ", ".join(_f(v, 4) for v in out["tip_position_mm"]))
        if "max_angle_error_rad" in out:
            print(f"forward check: max joint-angle error {out['max_angle_error_rad']:.2e} rad")
        else:
            print(f"position error {out['position_error_mm']:.3e} mm, orientation error "
                  f"{out['orientation_error_deg']:.3e} deg, reachable: {out['reachable']}")
    return 0


def cmd_estimate(args):
    from ._inverse import estimate_tip_force
    from ._io import load

    m = load(args.source)
    T = _tensions(m, args.tensions)
    phi = np.radians(_floats(args.angles_deg, "--angles-deg", m.n_joints))
    loads = _loads_from_args(m, args)
    est = estimate_tip_force(m, T, phi, moment=not args.force_only, loads=loads)
    out = {"tip_force_N": est.force.tolist(), "tip_moment_Nm": None if est.moment is None else est.moment.tolist(),
           "covariance": est.covariance.tolist(), "unobservable_directions": est.unobservable.T.tolist(),
           "residual_Nm": est.residual}
    if args.json:
        _print_json(args, out)
        return 0
    print("tip force (N, world): " + ", ".join(f"{v:.6g}" for v in est.force))
    if est.moment is not None:
        print("tip moment (N m, world): " + ", ".join(f"{v:.6g}" for v in est.moment))
    if est.unobservable.shape[1]:
        print("unobservable wrench directions (make no joint moment): "
              + "; ".join(str(np.round(v, 4).tolist()) for v in est.unobservable.T))
    print(f"joint-moment residual {est.residual:.3e} N m")
    return 0


def cmd_export_mjcf(args):
    from ._io import load
    from .sim import export_mjcf

    m = load(args.source)
    if args.actuation == "displacement" or args.stiffness_N_per_mm is not None or args.pretension_N is not None:
        return _export_mjcf_displacements(m, args)
    export_mjcf(m, args.output, _loads_from_args(m, args), meshes=args.meshes, contacts=args.contacts)
    print(f"wrote {args.output}: {m.n_disks} bodies, {2 * m.n_joints} hinges coupled in {m.n_joints} pairs, "
          f"{m.n_tendons} tendons with motors T0..T{m.n_tendons - 1} (ctrl = tension, N), site 'tip', "
          f"sensors t*_length, T*_tension, tip_pos, tip_quat, keyframe 'straight'"
          + _mesh_note(args))
    return 0


def _mesh_note(args) -> str:
    """The export message's tail for ``--meshes`` / ``--contacts``."""
    return ("; mesh geoms, contacts between non-adjacent disks" if args.contacts
            else "; mesh geoms" if args.meshes else "")


def cmd_export_urdf(args):
    from ._io import load
    from .sim import export_urdf

    m = load(args.source)
    export_urdf(m, args.output)
    print(f"wrote {args.output}: {m.n_disks} disk links, {m.n_joints} rolling joints as revolute + mimic pairs")
    return 0


def cmd_export_ros(args):
    from ._io import load
    from .ros import export_ros

    m = load(args.source)
    if not args.hole_mm > 0:
        raise _UsageError(f"--hole-mm: must be positive, got {args.hole_mm:g}")
    info = export_ros(m, args.output, package_name=args.package_name, hole_diameter=args.hole_mm * 1e-3,
                      overwrite=args.overwrite, maintainer=args.maintainer, email=args.email, license=args.license)
    print(f"wrote {args.output}: ROS 2 package {info['package']} ({len(info['files'])} files), {info['links']} "
          f"links with inertials ({info['mass_kg'] * 1e3:.6g} g), {m.n_joints} rolling joints as "
          f"j{{k}}a + j{{k}}b (mimic), q(j{{k}}a) + q(j{{k}}b) = phi_k")
    print(f"  colcon build --packages-select {info['package']} && ros2 launch {info['package']} display.launch.py")
    return 0


def cmd_validate(args):
    from ._io import load, builtin_names
    from ._paper import paper_cases
    from .sim import SETTLE_SPEED, SETTLE_WINDOW, validate_against_mujoco

    if args.displacements_mm is not None or args.stiffness_N_per_mm is not None or args.pretension_N is not None:
        return _validate_displacements(args)
    jobs = []
    if args.source is None:
        for name in builtin_names():
            m = load(name)
            for c in paper_cases(name):
                jobs.append((m, c.case, np.array(c.tensions), (c.adams_angle_error_deg, c.adams_tip_error_mm)))
    else:
        if args.tensions is None:
            raise _UsageError("with SOURCE, give --tensions")
        m = load(args.source)
        jobs.append((m, 1, _tensions(m, args.tensions), None))
    from ._loads import is_zero

    if not args.sim_time > 0:
        raise _UsageError(f"--sim-time must be > 0 s, got {args.sim_time:g}")
    rows, report, worst_a, worst_t = [], [], 0.0, 0.0
    loaded, unsettled = False, []
    for m, case, T, adams in jobs:
        loads = _loads_from_args(m, args)
        loaded = loaded or not is_zero(loads)
        dphi, dtip, ours, theirs = validate_against_mujoco(m, T, loads, method=args.method, sim_time=args.sim_time)
        if not theirs.settled:
            unsettled.append(f"{m.name} case {case}")
        worst_a, worst_t = max(worst_a, math.degrees(dphi)), max(worst_t, dtip * 1e3)
        rows.append([m.name, case, ",".join(f"{t:g}" for t in T), f"{math.degrees(dphi):.2e}", f"{dtip * 1e3:.2e}",
                     f"{theirs.residual:.1e}" + ("" if theirs.settled else " (not settled)"),
                     "" if adams is None else f"{adams[0]} / {adams[1]}"])
        report.append({"manipulator": m.name, "case": case, "tensions_N": T.tolist(),
                       "max_joint_angle_deviation_deg": math.degrees(dphi), "tip_deviation_mm": dtip * 1e3,
                       "mujoco_residual": theirs.residual, "settled": theirs.settled,
                       "adams_angle_error_deg": None if adams is None else adams[0],
                       "adams_tip_error_mm": None if adams is None else adams[1]})
    target_a = 0.01 if loaded else 0.001
    ok = worst_a <= target_a and (loaded or worst_t <= 0.001) and not unsettled
    if args.method == "simulate":
        rest = (f"max |qvel| <= {SETTLE_SPEED:g} rad/s over the last {min(SETTLE_WINDOW, args.sim_time):g} s "
                f"of {args.sim_time:g} s")
    else:
        rest = "MuJoCo's generalised-force residual <= 1e-9 N m"
    if args.json:
        _print_json(args, {"method": args.method, "cases": report, "max_angle_deviation_deg": worst_a,
                          "max_tip_deviation_mm": worst_t, "settled": not unsettled,
                          "settled_criterion": rest, "pass": ok})
    else:
        print(f"vnlkit vs MuJoCo ({'static solve on generalised forces' if args.method == 'static' else 'damped simulation to rest'})"
              + (" with loads" if loaded else ""))
        print(_table(["manipulator", "case", "tensions (N)", "max angle dev. (deg)", "tip dev. (mm)",
                      "MuJoCo residual", "paper's Adams dev. (deg / mm)"], rows))
        print(f"worst: {worst_a:.2e} deg, {worst_t:.2e} mm; target <= {target_a} deg"
              + ("" if loaded else " and <= 0.001 mm") + f": {'PASS' if ok else 'FAIL'}")
        if unsettled:
            print(f"FAIL: MuJoCo did not settle ({rest}) in {len(unsettled)} case(s): " + ", ".join(unsettled))
    return 0 if ok else 1


def _check_sweep_args(args):
    """The checks every sweep shares: one of --random/--grid, chunk size, where it runs."""
    if (args.random is None) == (args.grid is None):
        raise _UsageError("give exactly one of --random N and --grid K")
    if args.chunk < 1:
        raise _UsageError(f"--chunk: must be >= 1, got {args.chunk}")
    if args.dask is not None and args.workers is not None:
        raise _UsageError("give --dask ADDRESS or --workers N, not both")
    if args.workers is not None and args.workers < 1:
        raise _UsageError(f"--workers: must be >= 1, got {args.workers}")
    if args.random is not None and args.random < 1:
        raise _UsageError(f"--random: must be >= 1, got {args.random}")


def cmd_sweep(args):
    from ._io import load
    from .sweep import grid_spec, random_spec, sweep

    m = load(args.source)
    if args.friction is not None:  # the coefficients become the swept manipulator's (its TOML in the metadata)
        mu, _ = _friction_args(m, argparse.Namespace(friction=args.friction, sliding=None))
        m = m.replace(tendon_friction=np.broadcast_to(np.asarray(mu, dtype=float), (m.n_tendons,)).copy())
    if args.displacement_range is not None or args.tension_range is None:
        return _sweep_displacements(m, args)
    lo, hi = _floats(args.tension_range, "--tension-range", 2)
    _check_sweep_args(args)
    if args.random is not None:
        spec = random_spec(args.random, lo, hi, chunk=args.chunk, seed=args.seed)
    else:
        if args.grid < 1:
            raise _UsageError(f"--grid: must be >= 1, got {args.grid}")
        spec = grid_spec(m.n_tendons, args.grid, lo, hi, chunk=args.chunk)
    if args.overwrite and args.resume:
        raise _UsageError("give --overwrite or --resume, not both")
    info = sweep(m, spec, args.output, dask_address=args.dask, workers=args.workers,
                 progress=not args.no_progress and sys.stderr.isatty(), overwrite=args.overwrite,
                 resume=args.resume, command=_sweep_command(args))
    if info.get("already_complete"):
        print(f"{info['path']}: already complete ({info['rows']} rows); nothing to resume")
        return 0
    resumed = f" ({info['resumed_chunks']} resumed)" if info["resumed_chunks"] else ""
    print(f"wrote {info['rows']} rows ({info['invalid_rows']} flagged invalid) in {info['chunks']} chunks{resumed} "
          f"to {info['path']}" + (f" ({len(info['files'])} partition files)" if len(info["files"]) > 1 or
                                  args.dask or args.workers else ""))
    return 0


def _sweep_command(args) -> str:
    """The sweep's command line with every parameter spelled out (recorded in the dataset's metadata)."""
    import shlex

    what = ["--random", str(args.random)] if args.random is not None else ["--grid", str(args.grid)]
    words = ["vnlkit", "sweep", args.source, *what, "--tension-range", args.tension_range, "--chunk",
             str(args.chunk)] + (["--seed", str(args.seed)] if args.random is not None else [])
    words += ["-o", args.output] + (["--dask", args.dask] if args.dask else []) + \
        (["--workers", str(args.workers)] if args.workers else [])
    return shlex.join(words)


def cmd_plot(args):
    from ._io import load
    from .viz import save_shape

    m = load(args.source)
    T = np.array([_tensions(m, t) for t in args.tensions])
    path = save_shape(m, T, args.output, loads=_loads_from_args(m, args), angles=args.angles)
    print(f"wrote {path}")
    return 0


def cmd_view(args):
    from ._io import load
    from .view import serve

    m = load(args.source)
    if args.displacements_mm is not None or args.stiffness_N_per_mm is not None or args.pretension_N is not None:
        return _view_displacements(m, args)
    T = None if args.tensions is None else _tensions(m, args.tensions)
    if not 0 < args.port < 65536:
        raise _UsageError(f"--port: must be in 1..65535, got {args.port}")
    if not (math.isfinite(args.max_tension) and args.max_tension > 0):
        raise _UsageError(f"--max-tension: must be positive, got {args.max_tension:g}")
    serve(m, T, port=args.port, host=args.host, max_tension=args.max_tension)
    return 0


def cmd_cad(args):
    from ._io import load
    from .cad import write_disks

    m = load(args.source)
    if not args.hole_mm > 0:
        raise _UsageError(f"--hole-mm: must be positive, got {args.hole_mm:g}")
    report = write_disks(m, args.output, hole_diameter=args.hole_mm * 1e-3)
    for r in report:
        print(f"wrote {args.output}/{r['file']}: disks {r['disks']}, watertight {r['watertight']}, "
              f"{r['volume_mm3']:.2f} mm^3, extents {', '.join(f'{x:.3f}' for x in r['extents_mm'])} mm")
    print(f"wrote {args.output}/disks.json")
    return 0


def cmd_convert(args):
    from ._io import load, save

    m = load(args.source)
    if args.no_loads or args.gravity is not None or args.tip_force is not None or args.tip_moment is not None:
        loads = _loads_from_args(m, args)  # (refuses --no-loads with a load flag)
        m = m.replace(loads=None if args.no_loads else loads)  # --no-loads: written without a [loads] table
    save(m, args.output)
    print(f"wrote {args.output} (explicit form: {m.n_disks} [[disks]], {m.n_joints} [[joints]], "
          f"{m.n_tendons} [[tendons]])")
    return 0


def _load_flags(s):
    s.add_argument("--gravity", help="gx,gy,gz in m/s^2 (world frame); overrides the file's [loads]")
    s.add_argument("--tip-force", help="fx,fy,fz in N at the tip origin (world frame)")
    s.add_argument("--tip-moment", help="mx,my,mz in N m (world frame)")
    s.add_argument("--no-loads", action="store_true", help="ignore the file's [loads] table (no external loads)")


def _build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="vnlkit", description="Statics of tendon-driven rolling-joint (VNL) manipulators. "
                "SOURCE is a TOML file or a built-in name (paper-1 .. paper-6).")
    from . import __version__

    p.add_argument("--version", action="version", version=f"vnlkit {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    s = sub.add_parser("solve", help="static equilibrium under tensions (and loads)")
    s.add_argument("source", metavar="SOURCE")
    given = s.add_mutually_exclusive_group(required=True)
    given.add_argument("--tensions", help="comma-separated, N, in the file's tendon order")
    given.add_argument("--displacements-mm", metavar="D", help="comma-separated actuator displacements, mm (+ = "
                       "pulled in): elastic tendons, see docs/model.md section 7")
    s.add_argument("--stiffness-N-per-mm", metavar="K", help="with --displacements-mm: every tendon's stiffness, "
                   "comma-separated (default: the file's stiffness_N_per_mm)")
    s.add_argument("--pretension-N", metavar="T0", help="with --displacements-mm: every tendon's pretension, "
                   "comma-separated (default: the file's pretension_N, else 0)")
    _load_flags(s)
    s.add_argument("--method", default="auto", choices=["auto", "closed_form", "recursion", "loaded"])
    s.add_argument("--friction", metavar="MU", help="capstan coefficient at the hole edges: one, or one per tendon "
                                                     "(comma-separated; overrides the file's)")
    s.add_argument("--sliding", help="with friction: per tendon +1 (moving toward its actuator) or -1 (away); "
                                     "default from each tendon's frictionless length change")
    s.add_argument("--json", action="store_true", help="one JSON object (SI, units in the keys)")
    s.set_defaults(func=cmd_solve)
    s = sub.add_parser("show", help="describe a manipulator: disks, joints, tendons, contact ranges")
    s.add_argument("source", metavar="SOURCE")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_show)
    s = sub.add_parser("convert", help="write a manipulator (file or built-in) in the explicit TOML form")
    s.add_argument("source", metavar="SOURCE")
    s.add_argument("-o", "--output", required=True, metavar="FILE")
    _load_flags(s)
    s.set_defaults(func=cmd_convert)
    s = sub.add_parser("reproduce", help="the paper's validation: Table I cases, Table II, straight lengths")
    s.add_argument("--json", action="store_true")
    s.add_argument("--plots", metavar="DIR", help="also write a figure per manipulator (needs the viz extra)")
    s.set_defaults(func=cmd_reproduce)
    s = sub.add_parser("stiffness", help="joint stiffness, tip compliance and its principal directions")
    s.add_argument("source", metavar="SOURCE")
    s.add_argument("--tensions", required=True, help="comma-separated, N")
    _load_flags(s)
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_stiffness)
    s = sub.add_parser("inverse", help="tensions for wanted joint angles or a tip position")
    s.add_argument("source", metavar="SOURCE")
    s.add_argument("--angles-deg", help="one angle per joint, deg")
    s.add_argument("--stiffness", help="with --angles-deg: wanted joint stiffness, N m/rad (1 or n values)")
    s.add_argument("--tip-mm", help="x,y,z of the tip, mm, world frame")
    s.add_argument("--rpy-deg", help="with --tip-mm: wanted tip roll,pitch,yaw in deg (R = Rz Ry Rx)")
    s.add_argument("--min-tension", type=float, default=0.1, help="N (default 0.1)")
    _load_flags(s)
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_inverse)
    s = sub.add_parser("estimate", help="tip force (and moment) from a measured shape and known tensions")
    s.add_argument("source", metavar="SOURCE")
    s.add_argument("--tensions", required=True, help="comma-separated, N")
    s.add_argument("--angles-deg", required=True, help="measured joint angles, deg")
    s.add_argument("--force-only", action="store_true", help="estimate no tip moment")
    _load_flags(s)
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_estimate)
    s = sub.add_parser("export-mjcf", help="write a MuJoCo MJCF model (needs the sim extra to run it)")
    s.add_argument("source", metavar="SOURCE")
    s.add_argument("-o", "--output", required=True, metavar="FILE")
    s.add_argument("--gravity", help="gx,gy,gz in m/s^2; overrides the file's [loads]")
    s.add_argument("--meshes", action="store_true", help="disk geoms as meshes of the curved disks")
    s.add_argument("--contacts", action="store_true",
                   help="mesh geoms with collisions between non-adjacent disks (implies --meshes)")
    s.set_defaults(func=cmd_export_mjcf)
    s = sub.add_parser("export-urdf", help="write a URDF robot (revolute + mimic pairs) for ROS tools")
    s.add_argument("source", metavar="SOURCE")
    s.add_argument("-o", "--output", required=True, metavar="FILE")
    s.set_defaults(func=cmd_export_urdf)
    s = sub.add_parser("export-ros", help="write a ROS 2 description package: URDF, disk meshes, RViz display "
                       "launch (needs the cad extra)")
    s.add_argument("source", metavar="SOURCE")
    s.add_argument("-o", "--output", required=True, metavar="DIR")
    s.add_argument("--package-name", help="default: the manipulator's name + _description (paper_6_description)")
    s.add_argument("--hole-mm", type=float, default=0.8, help="tendon hole diameter of the meshes, mm (default 0.8)")
    s.add_argument("--overwrite", action="store_true", help="replace an existing non-empty DIR")
    s.add_argument("--maintainer", default="vnlkit", help="package.xml maintainer (default vnlkit)")
    s.add_argument("--email", default="vnlkit@localhost", help="package.xml maintainer e-mail")
    s.add_argument("--license", default="MIT", help="package.xml license (default MIT)")
    s.set_defaults(func=cmd_export_ros)
    s = sub.add_parser("validate", help="vnlkit vs MuJoCo on every paper case (or a given file and tensions)")
    s.add_argument("source", metavar="SOURCE", nargs="?")
    s.add_argument("--tensions", help="comma-separated, N (with SOURCE)")
    _load_flags(s)
    s.add_argument("--method", default="static", choices=["static", "simulate"],
                   help="static: solve MuJoCo's generalised forces; simulate: damped simulation to rest, "
                        "FAIL unless it settles")
    s.add_argument("--sim-time", type=float, default=10.0, metavar="S",
                   help="simulated seconds for --method simulate (default 10)")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_validate)
    s = sub.add_parser("sweep", help="a dataset of tensions (or displacements), joint angles and tip poses (Parquet)")
    s.add_argument("source", metavar="SOURCE")
    s.add_argument("--random", type=int, metavar="N", help="N rows of uniform random tensions")
    s.add_argument("--grid", type=int, metavar="K", help="a full grid, K levels per tendon (K^n_tendons rows)")
    s.add_argument("--tension-range", metavar="LO,HI", help="N (or --displacement-range)")
    s.add_argument("-o", "--output", required=True, metavar="PATH",
                   help="a .parquet file; with --dask/--workers a directory of partitions")
    s.add_argument("--chunk", type=int, default=100_000, help="rows per chunk (default 100000)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--dask", metavar="ADDRESS", help="run the chunks on this Dask scheduler (tcp://host:port)")
    s.add_argument("--workers", type=int, metavar="N", help="start a local Dask cluster of N workers")
    s.add_argument("--overwrite", action="store_true",
                   help="replace an existing dataset (only once the new one is complete)")
    s.add_argument("--resume", action="store_true",
                   help="continue an interrupted sweep from its completed chunks (same parameters)")
    s.add_argument("--no-progress", action="store_true")
    s.add_argument("--friction", metavar="MU", help="capstan coefficient at the hole edges: one, or one per tendon "
                   "(overrides the file's; each row on its monotone-loading branch; recorded in the dataset)")
    s.set_defaults(func=cmd_sweep)
    s = sub.add_parser("plot", help="a 3D figure of the equilibrium shape (PNG, SVG or PDF; needs the viz extra)")
    s.add_argument("source", metavar="SOURCE")
    s.add_argument("--tensions", action="append", required=True,
                   help="comma-separated, N; repeat to overlay several states")
    s.add_argument("-o", "--output", required=True, metavar="FILE")
    s.add_argument("--angles", action="store_true", help="add a bar chart of the joint angles")
    _load_flags(s)
    s.set_defaults(func=cmd_plot)
    s = sub.add_parser("view", help="an interactive 3D viewer in the browser (needs the viz extra)")
    s.add_argument("source", metavar="SOURCE")
    s.add_argument("--tensions", help="starting tensions, N")
    s.add_argument("--port", type=int, default=8080)
    s.add_argument("--host", default="127.0.0.1")
    s.add_argument("--max-tension", type=float, default=5.0, help="N, the sliders' upper end")
    s.set_defaults(func=cmd_view)
    s = sub.add_parser("cad", help="one watertight STL per distinct disk (needs the cad extra)")
    s.add_argument("source", metavar="SOURCE")
    s.add_argument("-o", "--output", required=True, metavar="DIR")
    s.add_argument("--hole-mm", type=float, default=0.8, help="tendon hole diameter, mm (default 0.8)")
    s.set_defaults(func=cmd_cad)
    for extra in _EXTRA_COMMANDS:
        extra(sub)
    _describe(p, sub)
    return p


# per command: (the extra it needs or "", a description, an example) -- shown by `vnlkit COMMAND --help`
_HELP = {
    "solve": ("", "Static equilibrium of SOURCE under tendon tensions (N, in the file's tendon order), with the "
              "file's [loads] or the load flags: joint angles, contact loads, tip pose, stability.",
              "vnlkit solve paper-1 --tensions 2,1 --json"),
    "show": ("", "Describe a manipulator: disks, joints (faces, contact ranges), tendons, masses, notes.",
             "vnlkit show paper-6"),
    "convert": ("", "Write SOURCE in the explicit TOML form, exact (load -> save -> load is identical).",
                "vnlkit convert paper-6 -o paper6.toml"),
    "reproduce": ("", "The paper's validation: Table II rows 1-3, the straight lengths, closed form vs "
                  "recursion on every Table I case. Exits 1 when a check fails.", "vnlkit reproduce"),
    "stiffness": ("", "Joint stiffness (the potential's Hessian), tip compliance and its principal directions at "
                  "the equilibrium.", "vnlkit stiffness paper-6 --tensions 2.5,2,1.5,1,1,2.5,2,1.5"),
    "inverse": ("", "Tensions that hold wanted joint angles or put the tip at a position (and orientation), "
                "every tension >= --min-tension; with --displacements also the actuator displacements (elastic "
                "tendons).", "vnlkit inverse paper-6 --tip-mm 30,-30,100"),
    "estimate": ("", "Tip force (and moment) from a measured shape and the known tensions, with its "
                 "covariance and the directions it cannot see.",
                 "vnlkit estimate paper-1 --tensions 1,1 --angles-deg=-5,-5,-5,-5,-5,-5,-5,-5,-5"),
    "export-mjcf": ("", "A MuJoCo MJCF model: exact rolling joints, spatial tendons, a motor per tendon "
                    "(ctrl = tension, N; --actuation displacement: elastic tension-only actuators, ctrl = "
                    "displacement, m), sensors, a keyframe. Running it needs the sim extra.",
                    "vnlkit export-mjcf paper-6 -o paper6.xml"),
    "export-urdf": ("", "A URDF robot for ROS tools: revolute + mimic pairs (q = phi/2 per hinge), inertials.",
                    "vnlkit export-urdf paper-6 -o paper6.urdf"),
    "export-ros": ("ros", "A ROS 2 description package: package.xml, CMakeLists.txt, urdf/, meshes/, launch/, rviz/.",
                   "vnlkit export-ros paper-6 -o paper6_description"),
    "validate": ("sim", "vnlkit against MuJoCo on every Table I case (or SOURCE and tensions, or SOURCE and "
                 "--displacements-mm with elastic tendons, slack included): a static solve on "
                 "MuJoCo's generalised forces, or a damped simulation to rest.",
                 "vnlkit validate --gravity 0,0,-9.81 --method simulate"),
    "sweep": ("data", "A Parquet dataset of tensions (or, with --displacement-range, actuator displacements, "
              "solved tensions and slack), joint angles and tip poses (random or grid), in chunks; "
              "--workers/--dask need the dist extra.",
              "vnlkit sweep paper-6 --random 100000 --tension-range 0.2,3 -o data.parquet"),
    "plot": ("viz", "A 3D figure of equilibrium shapes (PNG, SVG or PDF), optionally with joint-angle bars.",
             "vnlkit plot paper-6 --tensions 2.5,2,1.5,1,1,2.5,2,1.5 --angles -o shape.png"),
    "view": ("viz", "An interactive 3D viewer in the browser: a slider per tension (and per actuator displacement "
             "when the tendons have stiffnesses), load controls, live readouts.",
             "vnlkit view paper-6 --port 8080"),
    "cad": ("cad", "One watertight STL per distinct disk (mm), with tendon holes, and disks.json.",
            "vnlkit cad paper-6 -o disks/ --hole-mm 0.8"),
}


def _describe(p, sub) -> None:
    """Descriptions and examples on every sub-command; the top-level help lists which extra each needs."""
    lines = []
    for name, sp in sub.choices.items():
        extra, text, example = _HELP.get(name, ("", None, None))
        if text is None:
            continue
        needs = f" Needs the {extra} extra: pip install 'vnlkit[{extra}]'." if extra else ""
        sp.description = text + needs
        sp.epilog = f"example:\n  {example}"
        sp.formatter_class = argparse.RawDescriptionHelpFormatter
        lines.append(f"  {name:<12} {'[' + extra + ']' if extra else 'core'}")
    p.epilog = ("extras each command needs (pip install 'vnlkit[EXTRA]', or 'vnlkit[all]'):\n" + "\n".join(lines)
                + "\nexample:\n  vnlkit solve paper-1 --tensions 2,1")
    p.formatter_class = argparse.RawDescriptionHelpFormatter


_EXTRA_COMMANDS: list = []


# ---------------------------------------------------------------------------------------------- displacement actuation
# (issue 10: elastic tendons driven by actuator displacements; docs/model.md section 7).  Kept together here: the
# flags are added to the existing sub-commands by _displacement_flags (through _EXTRA_COMMANDS), and each command
# hands over to its _..._displacements function when they are given.
def _displacement_flags(sub) -> None:
    elastic = [("--stiffness-N-per-mm", "K", "every tendon's stiffness, comma-separated (default: the file's "
                "stiffness_N_per_mm)"),
               ("--pretension-N", "T0", "every tendon's pretension, comma-separated (default: the file's "
                "pretension_N, else 0)")]

    def add_elastic(s, when):
        for flag, metavar, text in elastic:
            s.add_argument(flag, metavar=metavar, help=f"{when}: {text}")

    s = sub.choices["inverse"]
    s.add_argument("--displacements", action="store_true",
                   help="also the actuator displacements (mm) that hold the shape: elastic tendons")
    add_elastic(s, "with --displacements")
    s = sub.choices["validate"]
    s.add_argument("--displacements-mm", metavar="D", help="with SOURCE: actuator displacements, mm (+ = pulled in): "
                   "vnlkit.solve_displacements against the MJCF's elastic tension-only actuators")
    add_elastic(s, "with --displacements-mm")
    s = sub.choices["sweep"]
    s.add_argument("--displacement-range", metavar="LO,HI", help="mm: a motor-space dataset of actuator "
                   "displacements (elastic tendons; instead of --tension-range)")
    add_elastic(s, "with --displacement-range")
    s = sub.choices["export-mjcf"]
    s.add_argument("--actuation", choices=["tension", "displacement"], default="tension",
                   help="tension: a motor per tendon, ctrl = tension (N); displacement: elastic tension-only "
                        "actuators, ctrl = displacement (m)")
    add_elastic(s, "with --actuation displacement")
    s = sub.choices["view"]
    s.add_argument("--displacements-mm", metavar="D", help="start in displacement mode at these actuator "
                   "displacements, mm (elastic tendons)")
    s.add_argument("--max-displacement-mm", type=float, default=2.0,
                   help="mm, the displacement sliders' range +/- (default 2)")
    add_elastic(s, "displacement mode")


_EXTRA_COMMANDS.append(_displacement_flags)


def _per_tendon(m, text, flag, what) -> np.ndarray:
    vals = _floats(text, flag)
    if len(vals) != m.n_tendons:
        raise _UsageError(f"{flag}: {m.name or 'the manipulator'} has {m.n_tendons} tendons, got {len(vals)} "
                          f"{what} ({text!r})")
    return np.array(vals)


def _elastic_args(m, args):
    """``(stiffnesses N/m or None, pretensions N or None)`` from ``--stiffness-N-per-mm`` / ``--pretension-N``."""
    k = None if args.stiffness_N_per_mm is None else _per_tendon(
        m, args.stiffness_N_per_mm, "--stiffness-N-per-mm", "stiffnesses") * 1e3
    T0 = None if args.pretension_N is None else _per_tendon(m, args.pretension_N, "--pretension-N", "pretensions")
    if k is not None and not np.all(k > 0):
        raise _UsageError(f"--stiffness-N-per-mm: every stiffness must be positive, got {args.stiffness_N_per_mm!r}")
    if T0 is not None and not np.all(T0 >= 0):
        raise _UsageError(f"--pretension-N: every pretension must be >= 0, got {args.pretension_N!r}")
    return k, T0


def _elastic_manipulator(m, args):
    """The manipulator with the command line's stiffnesses and pretensions (checked: every tendon has a k)."""
    from ._actuation import _elastic

    k, T0 = _elastic_args(m, args)
    if k is not None:
        m = m.replace(tendon_stiffnesses=k)
    if T0 is not None:
        m = m.replace(tendon_pretensions=T0)
    _elastic(m)
    return m


def _inverse_displacements(m, args, loads):
    """``inverse --displacements``: the actuator displacements (and tensions) that hold the wanted shape."""
    from ._actuation import displacements_for_angles, displacements_for_tip, solve_displacements

    if not args.displacements:
        raise _UsageError("--stiffness-N-per-mm and --pretension-N apply only with --displacements")
    if args.min_tension < 0:
        raise _UsageError(f"--min-tension: must be >= 0, got {args.min_tension:g}")
    if args.stiffness is not None:
        raise _UsageError("--stiffness (a wanted joint stiffness) does not apply with --displacements")
    k, T0 = _elastic_args(m, args)
    if args.angles_deg is not None:
        phi = np.radians(_floats(args.angles_deg, "--angles-deg", m.n_joints))
        sol = displacements_for_angles(m, phi, min_tension=args.min_tension, loads=loads, stiffnesses=k,
                                       pretensions=T0)
    else:
        p = np.array(_floats(args.tip_mm, "--tip-mm", 3)) * 1e-3
        R = None
        if args.rpy_deg is not None:
            from scipy.spatial.transform import Rotation

            R = Rotation.from_euler("xyz", _floats(args.rpy_deg, "--rpy-deg", 3), degrees=True).as_matrix()
        sol = displacements_for_tip(m, p, R, min_tension=args.min_tension, loads=loads, stiffnesses=k,
                                    pretensions=T0)
        if not sol.reachable:
            raise _UsageError(
                f"the tip target ({', '.join(f'{v:g}' for v in p * 1e3)}) mm is not reachable with this tendon layout "
                f"and every tension >= {args.min_tension:g} N; nearest reachable tip position (mm): "
                f"[{', '.join(f'{v:.4f}' for v in sol.tip_pose[:3, 3] * 1e3)}] (error {sol.position_error * 1e3:.4g} mm)")
    back = solve_displacements(m, sol.displacements, loads=loads, stiffnesses=k, pretensions=T0)
    out = {"displacements_mm": (sol.displacements * 1e3).tolist(), "tensions_N": sol.tensions.tolist(),
           "joint_angles_deg": np.degrees(sol.joint_angles).tolist(),
           "tip_position_mm": (sol.tip_pose[:3, 3] * 1e3).tolist(),
           "tendon_stiffnesses_N_per_mm": (back.stiffnesses * 1e-3).tolist(), "pretensions_N": back.pretensions.tolist(),
           "forward_max_angle_error_rad": float(np.abs(back.joint_angles - sol.joint_angles).max())}
    if args.tip_mm is not None:
        out.update(tip_pose=sol.tip_pose.tolist(), position_error_mm=sol.position_error * 1e3,
                   orientation_error_deg=float(np.degrees(sol.orientation_error)), reachable=bool(sol.reachable))
    if args.json:
        _print_json(args, out)
        return 0
    print(f"{m.name or args.source}: displacements (mm) " + ", ".join(f"{v:.6g}" for v in out["displacements_mm"])
          + " (+ = pulled in)")
    print("tensions (N): " + ", ".join(f"{t:.6g}" for t in out["tensions_N"]))
    print("joint angles (deg): " + ", ".join(_f(v, 4) for v in out["joint_angles_deg"]))
    print("tip position (mm): " + ", ".join(_f(v, 4) for v in out["tip_position_mm"]))
    if args.tip_mm is not None:
        print(f"position error {out['position_error_mm']:.3e} mm, orientation error "
              f"{out['orientation_error_deg']:.3e} deg, reachable: {out['reachable']}")
    print(f"forward check (solve_displacements): max joint-angle error {out['forward_max_angle_error_rad']:.2e} rad")
    return 0


def _sweep_displacements(m, args):
    """``sweep --displacement-range LO,HI`` (mm): a motor-space dataset."""
    from .sweep import grid_spec, random_spec, sweep

    if args.tension_range is not None:
        raise _UsageError("give --tension-range or --displacement-range, not both")
    if args.displacement_range is None:
        raise _UsageError("give --tension-range LO,HI (N) or --displacement-range LO,HI (mm)")
    lo, hi = _floats(args.displacement_range, "--displacement-range", 2)
    if not lo <= hi:
        raise _UsageError(f"--displacement-range: expected LO <= HI, got {args.displacement_range!r}")
    m = _elastic_manipulator(m, args)
    _check_sweep_args(args)
    if args.random is not None:
        spec = random_spec(args.random, lo * 1e-3, hi * 1e-3, chunk=args.chunk, seed=args.seed,
                           quantity="displacement")
    else:
        if args.grid < 1:
            raise _UsageError(f"--grid: must be >= 1, got {args.grid}")
        spec = grid_spec(m.n_tendons, args.grid, lo * 1e-3, hi * 1e-3, chunk=args.chunk, quantity="displacement")
    if args.overwrite and args.resume:
        raise _UsageError("give --overwrite or --resume, not both")
    import shlex

    what = ["--random", str(args.random)] if args.random is not None else ["--grid", str(args.grid)]
    words = ["vnlkit", "sweep", args.source, *what, "--displacement-range", args.displacement_range]
    words += [w for flag, v in (("--stiffness-N-per-mm", args.stiffness_N_per_mm), ("--pretension-N", args.pretension_N))
              if v is not None for w in (flag, v)]
    words += ["--chunk", str(args.chunk)] + (["--seed", str(args.seed)] if args.random is not None else [])
    words += ["-o", args.output] + (["--dask", args.dask] if args.dask else []) + \
        (["--workers", str(args.workers)] if args.workers else [])
    info = sweep(m, spec, args.output, dask_address=args.dask, workers=args.workers,
                 progress=not args.no_progress and sys.stderr.isatty(), overwrite=args.overwrite,
                 resume=args.resume, command=shlex.join(words))
    if info.get("already_complete"):
        print(f"{info['path']}: already complete ({info['rows']} rows); nothing to resume")
        return 0
    resumed = f" ({info['resumed_chunks']} resumed)" if info["resumed_chunks"] else ""
    print(f"wrote {info['rows']} rows of actuator displacements ({info['invalid_rows']} flagged invalid) in "
          f"{info['chunks']} chunks{resumed} to {info['path']}"
          + (f" ({len(info['files'])} partition files)" if len(info["files"]) > 1 or args.dask or args.workers else ""))
    return 0


def _export_mjcf_displacements(m, args):
    """``export-mjcf --actuation displacement``: elastic tension-only actuators, ctrl = displacement (m)."""
    from .sim import export_mjcf

    if args.actuation != "displacement":
        raise _UsageError("--stiffness-N-per-mm and --pretension-N apply only with --actuation displacement")
    k, T0 = _elastic_args(m, args)
    export_mjcf(m, args.output, _loads_from_args(m, args), meshes=args.meshes, contacts=args.contacts,
                actuation="displacement", stiffnesses=k, pretensions=T0)
    print(f"wrote {args.output}: {m.n_disks} bodies, {2 * m.n_joints} hinges coupled in {m.n_joints} pairs, "
          f"{m.n_tendons} elastic tension-only tendons with actuators D0..D{m.n_tendons - 1} (ctrl = displacement, "
          f"m, + = pulled in), site 'tip', sensors t*_length, T*_tension, tip_pos, tip_quat, keyframe 'straight'"
          + _mesh_note(args))
    return 0


def _validate_displacements(args):
    """``validate SOURCE --displacements-mm ...``: vnlkit.solve_displacements against MuJoCo, slack included."""
    from ._io import load
    from ._loads import is_zero
    from .sim import SETTLE_SPEED, SETTLE_WINDOW, validate_against_mujoco

    if args.source is None:
        raise _UsageError("--displacements-mm needs SOURCE (a manipulator with tendon stiffnesses)")
    if args.displacements_mm is None:
        raise _UsageError("--stiffness-N-per-mm and --pretension-N apply only with --displacements-mm")
    if args.tensions is not None:
        raise _UsageError("give --tensions or --displacements-mm, not both")
    if not args.sim_time > 0:
        raise _UsageError(f"--sim-time must be > 0 s, got {args.sim_time:g}")
    m = load(args.source)
    D = _per_tendon(m, args.displacements_mm, "--displacements-mm", "displacements") * 1e-3
    k, T0 = _elastic_args(m, args)
    loads = _loads_from_args(m, args)
    loaded = not is_zero(loads)
    dphi, dtip, ours, theirs = validate_against_mujoco(m, None, loads, method=args.method, sim_time=args.sim_time,
                                                       displacements=D, stiffnesses=k, pretensions=T0)
    T_ours, T_mj = np.asarray(ours.tensions, float), np.asarray(theirs.tensions, float)
    dT = float(np.nanmax(np.abs(T_ours - T_mj))) if np.isfinite(T_ours).any() else math.nan
    scale = max(1.0, float(np.nanmax(np.abs(T_mj))))
    slack_mj = (T_mj <= 0).tolist()
    defined = np.isfinite(ours.joint_angles)
    target_a = 0.01 if loaded else 0.001
    ok = (math.isfinite(dphi) and dphi <= math.radians(target_a) and math.isfinite(dT) and dT <= 1e-6 * scale
          and ours.slack.tolist() == slack_mj and theirs.settled
          and (not defined.all() or (loaded or dtip * 1e3 <= 0.001)))
    if args.method == "simulate":
        rest = (f"max |qvel| <= {SETTLE_SPEED:g} rad/s over the last {min(SETTLE_WINDOW, args.sim_time):g} s "
                f"of {args.sim_time:g} s")
    else:
        rest = "MuJoCo's generalised-force residual <= 1e-9 N m"
    doc = {"method": args.method, "manipulator": m.name, "displacements_mm": (D * 1e3).tolist(),
           "tendon_stiffnesses_N_per_mm": (ours.stiffnesses * 1e-3).tolist(), "pretensions_N": ours.pretensions.tolist(),
           "status": int(ours.status), "defined_joints": defined.tolist(),
           "joint_angles_deg": np.degrees(ours.joint_angles).tolist(),
           "mujoco_joint_angles_deg": np.degrees(theirs.joint_angles).tolist(),
           "tensions_N": T_ours.tolist(), "mujoco_tensions_N": T_mj.tolist(),
           "slack": ours.slack.tolist(), "mujoco_slack": slack_mj,
           "max_angle_deviation_deg": math.degrees(dphi), "tip_deviation_mm": dtip * 1e3,
           "max_tension_deviation_N": dT, "mujoco_residual": theirs.residual, "settled": bool(theirs.settled),
           "settled_criterion": rest, "pass": ok}
    if args.json:
        _print_json(args, doc)
        return 0 if ok else 1

    def num(v, fmt):
        return "undefined" if not math.isfinite(v) else format(v, fmt)

    print(f"vnlkit.solve_displacements vs MuJoCo (elastic tension-only actuators; "
          f"{'static solve on generalised forces' if args.method == 'static' else 'damped simulation to rest'})"
          + (" with loads" if loaded else ""))
    print(f"{m.name or args.source}: displacements (mm) " + ", ".join(f"{v:g}" for v in D * 1e3) + "; stiffness (N/mm) "
          + ", ".join(f"{v:g}" for v in ours.stiffnesses * 1e-3) + "; pretension (N) "
          + ", ".join(f"{v:g}" for v in ours.pretensions))
    rows = [[j, num(T_ours[j], ".9g"), num(T_mj[j], ".9g"), "yes" if ours.slack[j] else "no",
             "yes" if slack_mj[j] else "no"] for j in range(m.n_tendons)]
    print(_table(["tendon", "vnlkit tension (N)", "MuJoCo tension (N)", "vnlkit slack", "MuJoCo slack"], rows))
    if not defined.all():
        print("joints " + ", ".join(str(i + 1) for i in np.flatnonzero(~defined)) + " undefined in vnlkit (every "
              "crossing tendon slack): not compared")
    print(f"max angle dev. {num(math.degrees(dphi), '.2e')} deg, tip dev. {num(dtip * 1e3, '.2e')} mm, max tension "
          f"dev. {num(dT, '.2e')} N, MuJoCo residual {theirs.residual:.1e}" + ("" if theirs.settled else " (not settled)"))
    print(f"target <= {target_a} deg" + ("" if loaded else " and <= 0.001 mm") + ", tensions to 1e-6 relative, the "
          f"same slack tendons: {'PASS' if ok else 'FAIL'}")
    return 0 if ok else 1


def _view_displacements(m, args):
    """``view --displacements-mm ...``: start the viewer in displacement mode."""
    from .view import serve

    m = _elastic_manipulator(m, args)
    D = None if args.displacements_mm is None else _per_tendon(m, args.displacements_mm, "--displacements-mm",
                                                               "displacements") * 1e-3
    if not (math.isfinite(args.max_displacement_mm) and args.max_displacement_mm > 0):
        raise _UsageError(f"--max-displacement-mm: must be positive, got {args.max_displacement_mm:g}")
    if D is not None and np.abs(D).max() * 1e3 > args.max_displacement_mm:
        raise _UsageError(f"--displacements-mm: every value must be within +/- --max-displacement-mm "
                          f"({args.max_displacement_mm:g}), got {args.displacements_mm!r}")
    if not 0 < args.port < 65536:
        raise _UsageError(f"--port: must be in 1..65535, got {args.port}")
    if not (math.isfinite(args.max_tension) and args.max_tension > 0):
        raise _UsageError(f"--max-tension: must be positive, got {args.max_tension:g}")
    T = None if args.tensions is None else _tensions(m, args.tensions)
    serve(m, T, port=args.port, host=args.host, max_tension=args.max_tension, displacements=D,
          max_displacement=args.max_displacement_mm * 1e-3)
    return 0

_NUMERIC_FLAGS = ("--tensions", "--gravity", "--tip-force", "--tip-moment", "--angles-deg", "--tip-mm",
                  "--tension-range", "--rpy-deg", "--sliding", "--displacements-mm", "--displacement-range")


def _join_negative(argv):
    """Let ``--tensions -1,2`` mean ``--tensions=-1,2`` (argparse would take ``-1,2`` for a flag)."""
    out, i = [], 0
    while i < len(argv):
        a = argv[i]
        if a in _NUMERIC_FLAGS and i + 1 < len(argv) and re.match(r"^-[\d.]", argv[i + 1]):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


# ------------------------------------------------------------------------------------------- hysteresis
def _hysteresis_parser(sub):
    s = sub.add_parser("hysteresis", help="a load-unload cycle of one tendon's tension with friction: tip and "
                       "joint angles on both branches (-o needs the viz extra)")
    s.add_argument("source", metavar="SOURCE")
    s.add_argument("--tendon", required=True, metavar="J", help="the tendon to cycle (0 .. n_tendons-1, the file's "
                   "order)")
    s.add_argument("--range", required=True, metavar="LO,HI", dest="tension_range_N",
                   help="tendon J's actuator tension goes LO -> HI -> LO, N (0 <= LO < HI)")
    s.add_argument("--tensions", metavar="T", help="the other tendons' tensions, N: one value for all of them, or "
                   "n_tendons-1 comma-separated in the file's order skipping J (default: LO each, so the cycle "
                   "starts from equal tensions)")
    s.add_argument("--friction", metavar="MU", help="capstan coefficient at the hole edges: one, or one per tendon "
                   "(default: the file's; none is frictionless)")
    s.add_argument("--steps", default="21", metavar="N", help="tensions per branch, LO to HI inclusive (default 21)")
    s.add_argument("-o", "--output", metavar="FILE", help="write the figure (PNG, SVG or PDF)")
    _load_flags(s)
    s.add_argument("--json", action="store_true", help="one JSON object (units in the keys, docs/json.md)")
    s.set_defaults(func=cmd_hysteresis)


def _hysteresis_args(m, args):
    """The checked inputs of ``vnlkit hysteresis``: ``(J, lo, hi, others (n_tendons,), friction, steps)``."""
    nt = m.n_tendons
    name = m.name or "the manipulator"
    try:
        J = int(args.tendon)
    except ValueError:
        raise _UsageError(f"--tendon: expected a tendon number 0..{nt - 1}, got {args.tendon!r}") from None
    if not 0 <= J < nt:
        raise _UsageError(f"--tendon: {name} has tendons 0..{nt - 1}, got {J}")
    lo, hi = _floats(args.tension_range_N, "--range", 2)
    if lo < 0 or hi < 0:
        raise _UsageError(f"--range: tensions must be >= 0 N, got {args.tension_range_N!r}")
    if not lo < hi:
        raise _UsageError(f"--range: LO must be below HI, got {args.tension_range_N!r}")
    try:
        steps = int(args.steps)
    except ValueError:
        raise _UsageError(f"--steps: expected an integer >= 2, got {args.steps!r}") from None
    if steps < 2:
        raise _UsageError(f"--steps: tensions per branch must be >= 2, got {steps}")
    if steps > 2000:
        raise _UsageError(f"--steps: at most 2000 tensions per branch, got {steps}")
    others = np.full(nt, lo)
    if args.tensions is not None:
        vals = _floats(args.tensions, "--tensions")
        if len(vals) not in (1, nt - 1):
            raise _UsageError(f"--tensions: give the other tendons' tensions, one value or {nt - 1} (tendon {J}'s "
                              f"is the cycle), got {len(vals)} ({args.tensions!r})")
        if any(v < 0 for v in vals):
            raise _UsageError(f"--tensions: tensions must be >= 0 N, got {args.tensions!r}")
        rest = np.full(nt - 1, vals[0]) if len(vals) == 1 else np.array(vals)
        others = np.insert(rest, J, lo)
    friction = None if args.friction is None else _friction_flag(m, args.friction)
    return J, lo, hi, others, friction, steps


def cmd_hysteresis(args):
    from ._hysteresis import hysteresis_cycle
    from ._io import load

    m = load(args.source)
    J, lo, hi, others, friction, steps = _hysteresis_args(m, args)
    if args.output is not None:
        from pathlib import Path

        from ._atomic import check_parent

        if Path(args.output).suffix.lower() not in (".png", ".svg", ".pdf"):
            raise _UsageError(f"-o: the figure's suffix must be .png, .svg or .pdf, got {args.output!r}")
        check_parent(args.output)
        import importlib.util

        if importlib.util.find_spec("matplotlib") is None:  # the viz extra: say so before the solve
            raise ImportError("No module named 'matplotlib' (vnlkit hysteresis -o draws with it)", name="matplotlib")
    loads = _loads_from_args(m, args)
    c = hysteresis_cycle(m, J, (lo, hi), tensions=others, friction=friction, steps=steps, loads=loads)
    path, free = c.path, c.frictionless
    tip = path.tip_pose[:, :3, 3] * 1e3
    tip0 = free.tip_pose[:, :3, 3] * 1e3
    if args.output is not None:
        from .viz import save_hysteresis

        save_hysteresis(c, args.output)
    fixed = others.tolist()
    fixed[J] = None
    if args.json:
        doc = {"manipulator": m.name, "tendon": J, "tension_range_N": [lo, hi], "fixed_tensions_N": fixed,
               "friction": c.friction.tolist(), "steps_per_branch": steps, "n_steps": int(c.tension.size),
               "tension_N": c.tension.tolist(), "branch": c.branch,
               "joint_angles_deg": np.degrees(path.joint_angles).tolist(), "tip_position_mm": tip.tolist(),
               "status": np.asarray(path.status).tolist(),
               "actuator_work_J": path.actuator_work.tolist(), "dissipation_J": path.dissipation.tolist(),
               "cycle_actuator_work_J": c.actuator_work, "cycle_dissipation_J": c.dissipation,
               "tip_band_mm": c.tip_band() * 1e3,
               "frictionless": {"joint_angles_deg": np.degrees(free.joint_angles).tolist(),
                                "tip_position_mm": tip0.tolist()}}
        from ._loads import is_zero

        L = path.loads
        if L is not None and not is_zero(L):
            doc["loads"] = {"gravity_m_s2": list(L.gravity), "tip_force_N": list(L.tip_force),
                            "tip_moment_Nm": list(L.tip_moment)}
        if args.output is not None:
            doc["figure"] = str(args.output)
        _print_json(args, doc)
        return 0
    mu = np.unique(c.friction)
    mu_text = f"{mu[0]:g}" if mu.size == 1 else ", ".join(f"{v:g}" for v in c.friction)
    rest = ", ".join(f"T{j} {t:g}" for j, t in enumerate(others) if j != J)
    print(f"{m.name or args.source}: tendon {J} cycled {lo:g} -> {hi:g} -> {lo:g} N in {steps} steps per branch"
          + (f" ({rest} N)" if rest else "") + f"; friction {mu_text}")
    rows = []
    for s in range(c.tension.size):
        d = np.linalg.norm(tip[s] - tip0[s])
        rows.append([s, c.branch[s], f"{c.tension[s]:.4g}", _f(tip[s, 0], 3), _f(tip[s, 1], 3), _f(tip[s, 2], 3),
                     f"{d:.3f}", f"{path.dissipation[s] * 1e3:.4g}"])
    print(_table(["step", "branch", f"T{J} (N)", "tip x (mm)", "tip y (mm)", "tip z (mm)",
                  "from frictionless (mm)", "dissipated (mJ)"], rows))
    print(f"over the cycle: dissipated {c.dissipation * 1e3:.6g} mJ, actuators' net work {c.actuator_work * 1e3:.6g} mJ "
          f"(equal without loads and, with conservative loads, over a closed cycle); widest tip band "
          f"{c.tip_band() * 1e3:.4g} mm")
    end = np.degrees(np.abs(path.joint_angles[-1] - path.joint_angles[0])).max()
    if end > 1e-6:
        print(f"note: the cycle ends {end:.3g} deg (largest joint) away from where it started: friction holds the "
              f"shape (docs/model.md, section 8)")
    if args.output is not None:
        print(f"wrote {args.output}")
    return 0


_EXTRA_COMMANDS.append(_hysteresis_parser)
_HELP["hysteresis"] = ("", "A load-unload cycle of tendon J's actuator tension (LO -> HI -> LO, the other "
                       "tendons fixed) followed with friction by solve_path: tip position and joint angles on the "
                       "loading and unloading branches, the frictionless curve beside them, and the energy "
                       "dissipated. The figure (-o) needs the viz extra: pip install 'vnlkit[viz]'.",
                       "vnlkit hysteresis paper-1 --tendon 0 --range 1,2 --friction 0.1 -o loop.png")
_NUMERIC_FLAGS = _NUMERIC_FLAGS + ("--range",)


def main(argv=None) -> int:
    """Run the command line; returns the exit code (0 ok, 1 a check failed, 2 bad input)."""
    argv = _join_negative(list(sys.argv[1:] if argv is None else argv))
    import warnings

    try:
        parser = _build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "command", None):
            names = ", ".join(parser._subparsers._group_actions[0].choices)
            raise _UsageError(f"give a command: {names} (vnlkit --help, or vnlkit COMMAND --help)")
        # warnings (e.g. a GeometryWarning) become one "warning:" line each after the output, never Python's
        # multi-line warning text; on an error only the error line is printed
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            code = int(args.func(args) or 0)
        seen = []
        for w in caught:
            msg = str(w.message).splitlines()[0] if str(w.message) else type(w.message).__name__
            if msg not in seen:
                seen.append(msg)
                print(f"warning: {msg}", file=sys.stderr)
        return code
    except BrokenPipeError:  # output piped into e.g. head
        try:
            sys.stdout = open(__import__("os").devnull, "w")
        except OSError:
            pass
        return 0
    except _UsageError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (VnlkitError, ValueError, OSError) as e:
        print(f"error: {str(e).splitlines()[0] if str(e) else type(e).__name__}", file=sys.stderr)
        return 2
    except ImportError as e:
        extra = {"matplotlib": "viz", "viser": "viz", "trimesh": "cad", "manifold3d": "cad", "mujoco": "sim",
                 "pyarrow": "data", "tqdm": "data", "dask": "dist", "distributed": "dist", "numba": "fast",
                 "yourdfpy": "ros"}
        name = (getattr(e, "name", None) or "").split(".")[0]
        hint = f"pip install 'vnlkit[{extra[name]}]'" if name in extra else "install the optional extra that provides it"
        print(f"error: {e} ({hint})", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except Exception as e:  # a bug: still one line, and the way to see more
        if os.environ.get("VNLKIT_DEBUG"):
            raise
        print(f"error: internal error {type(e).__name__}: {e} (a bug in vnlkit; VNLKIT_DEBUG=1 shows the "
              f"traceback)", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
