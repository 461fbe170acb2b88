"""Robustness of the loaded solver on random loaded cases: failures, and time per case.

    python benchmarks/loaded_robustness.py             # 1000 random cases (a few minutes)
    python benchmarks/loaded_robustness.py --cases 5000 --seed 7
    python benchmarks/loaded_robustness.py --quick     # a smoke run (the tests use it)
    python benchmarks/loaded_robustness.py --json      # machine-readable

Case ``i`` depends only on ``(seed, i)``: a random manipulator (as ``tests/conftest.py``'s
``random_manipulator``: 1-12 joints, 1-8 tendons, radii per joint; 70 % typical, 10 % each of its corner
styles: extreme radii, holes at the radius limit, holes almost on the axis; one case in seven with general faces,
ellipses and unequal circles, on the numpy path), random tensions (as conftest's: uniform, some tendons slack, nearly
slack, or spread over decades), gravity of random direction and size, a random tip force and point forces, and in one case
in four a world-fixed tip moment.  The loads are scaled so that their moment bound about any joint is a
random fraction, 0 to 2, of the least moment the tendons can make there (``min_k r_k sum_j T_j``): most
cases have an equilibrium within reach, some are at or beyond what the tendons can hold.

Each case runs ``vnlkit.solve`` on one row (timed, after a warm-up); a row with ``status`` NOT_CONVERGED
is a failure.  Every failure is then given to an independent oracle, built from the kinematics alone
(``vnlkit.disk_poses``, ``tip_pose``, ``tendon_lengths``, ``tip_jacobian``; nothing from the loaded
solver): for forces, ``scipy.optimize.minimize`` (BFGS) of the total potential
``sum_j T_j l_j - sum_p f_p . x_p`` from many starts, a minimum counting when its finite-difference
gradient is below 1e-8 N m and its finite-difference Hessian positive definite; with a world-fixed tip
moment (not conservative: no potential) ``scipy.optimize.root`` of the generalised force (the potential's
gradient less ``J_rot^T M``) from many starts, with the same stability test on the symmetric part of its
finite-difference Jacobian.  A failure where the oracle finds a stable equilibrium is a *solver failure*;
the others are cases without one (as far as the oracle finds).  Every converged row is checked too: the
oracle's gradient at the solver's answer.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
import warnings

import numpy as np

import vnlkit
from vnlkit import Circle, Ellipse, Loads, PointForce, Status


# ------------------------------------------------------------------ random cases
STYLES = ("typical", "extreme_radii", "offsets_at_limit", "tiny_offsets")


def random_manipulator(rng, style="typical"):
    """As tests/conftest.py ``random_manipulator``, with its corner styles."""
    n = int(rng.integers(1, 13))
    m = int(rng.integers(1, 9))
    if style == "extreme_radii":
        r = 10.0 ** rng.uniform(np.log10(0.5e-3), np.log10(200e-3), n)
        c = 10.0 ** rng.uniform(-3, np.log10(40e-3), n + 1)
    else:
        r = rng.uniform(3e-3, 10e-3, n)
        c = rng.uniform(3e-3, 8e-3, n + 1)
    L = rng.uniform(0.5e-3, 15e-3, n + 1)
    for k in range(n):
        for i in (k, k + 1):
            rho = min(r[k], c[i])
            L[i] += r[k] - np.sqrt(r[k] ** 2 - rho**2)
    theta = rng.uniform(-np.pi, np.pi, n)
    tau = rng.uniform(-np.pi, np.pi, m)
    ends = rng.integers(1, n + 1, m)
    ends[0] = n
    limit = min(r.min(), c.min())
    if style == "offsets_at_limit":
        d = (1.0 - 10.0 ** rng.uniform(-9, -3, m)) * limit
    elif style == "tiny_offsets":
        d = 10.0 ** rng.uniform(-6, -1, m) * limit
    else:
        d = rng.uniform(0.1, 0.95, m) * limit
    return vnlkit.Manipulator(disk_lengths=L, disk_radii=c, joint_orientations=theta, curve_radii=r,
                              tendon_angles=tau, tendon_offsets=d, tendon_end_disks=ends, name="random")


def with_general_faces(m, rng):
    """Ellipses and unequal circles at every joint (as tests/test_faces.py), disks lengthened to fit."""
    c = m.disk_radii
    dmax = m.tendon_offsets.max()

    def face(cc):
        if rng.random() < 0.5:
            return Circle(rng.uniform(max(1.05 * dmax, 0.6 * cc), 3 * cc))
        a = rng.uniform(1.05, 2.0) * cc
        return Ellipse(a, rng.uniform(0.5, 2.0) * a)

    faces = [(face(max(c[k], c[k + 1])), face(max(c[k], c[k + 1]))) for k in range(m.n_joints)]
    L = m.disk_lengths.copy()
    for k, (lo, up) in enumerate(faces):
        L[k] += float(lo.depth(c[k]))
        L[k + 1] += float(up.depth(c[k + 1]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        return m.replace(faces=faces, disk_lengths=L)


def random_tensions(rng, m):
    """As tests/conftest.py ``random_tensions``: uniform 0-5 N, some tendons slack, near slack, or decades."""
    style = rng.choice(["uniform", "some_zero", "near_slack", "decades"], p=[0.5, 0.2, 0.15, 0.15])
    if style == "decades":
        return 10.0 ** rng.uniform(-3, 3, m.n_tendons)
    T = rng.uniform(0.0, 5.0, m.n_tendons)
    if style in ("some_zero", "near_slack"):
        T[1:] *= rng.random(m.n_tendons - 1) < 0.5
    if style == "near_slack":
        T[0] = 10.0 ** rng.uniform(-9, -4)
    else:
        T[0] += 0.05
    return T


def resolvable(m, T):
    """False where some joint is held a million times more weakly than another (a joint crossed only by a
    nearly slack tendon next to joints held by newtons): the oracle's finite differences of the potential
    (round-off ~1e-16 of the strong tendons' work) cannot resolve the weak joints' moments there."""
    s = T @ m.crossing
    return bool(s.min() >= 1e-6 * s.max())


def tendon_moment_bound(m, T):
    """N m: ``min_k r_k sum_j T_j`` over the tendons crossing joint k (r_k: the larger apex radius)."""
    r = np.array([max(lo.apex_radius, up.apex_radius) for lo, up in m.faces])
    return float(np.min((T @ m.crossing) * r))


def random_case(seed, i):
    """``(manipulator, tensions (n_tendons,), Loads, general_faces)`` of case ``i``."""
    rng = np.random.default_rng([seed, i])
    m = random_manipulator(rng, STYLES[int(rng.choice(4, p=[0.7, 0.1, 0.1, 0.1]))])
    general = rng.random() < 1 / 7
    if general:
        m = with_general_faces(m, rng)
    T = random_tensions(rng, m)
    g = rng.normal(0, 9.81, 3) if rng.random() < 0.7 else np.zeros(3)
    f = rng.normal(0, 0.1, 3) if rng.random() < 0.8 else np.zeros(3)
    M = rng.normal(0, 0.003, 3) if rng.random() < 0.25 else np.zeros(3)
    pts = [(int(rng.integers(1, m.n_joints + 1)), rng.normal(0, 0.1, 3), rng.normal(0, 0.003, 3))
           for _ in range(int(rng.integers(0, 3)))]
    if not (np.any(g) or np.any(f) or np.any(M) or pts):
        f = rng.normal(0, 0.1, 3)
    Lmax = m.straight_length + 2 * float(m.disk_radii.max())
    moment = (np.linalg.norm(g) * m.masses[1:].sum() + np.linalg.norm(f)) * Lmax + np.linalg.norm(M)
    moment += sum(np.linalg.norm(p[1]) * (Lmax + np.linalg.norm(p[2])) for p in pts)
    k = rng.uniform(0.0, 2.0) * tendon_moment_bound(m, T) / max(moment, 1e-300)
    loads = Loads(gravity=tuple(k * g), tip_force=tuple(k * f), tip_moment=tuple(k * M),
                  point_forces=[PointForce(disk=b, force=tuple(k * fo), point=tuple(p)) for b, fo, p in pts])
    return m, T, loads, general


# ------------------------------------------------------------------ the independent oracle
def potential(m, T, phi, loads):
    """Total potential of the tendons and the forces (not a moment), from kinematics alone; batched."""
    D = vnlkit.disk_poses(m, phi)
    V = vnlkit.tendon_lengths(m, phi) @ T
    V = V - np.einsum("i,...ia,a->...", m.masses[1:], D[..., 1:, :3, 3], np.asarray(loads.gravity))
    V = V - vnlkit.tip_pose(m, phi)[..., :3, 3] @ np.asarray(loads.tip_force)
    for p in loads.point_forces:
        V = V - (D[..., p.disk, :, :] @ np.r_[p.point, 1.0])[..., :3] @ np.asarray(p.force)
    return V


def oracle_gradient(m, T, phi, loads, h=1e-6):
    """``dV/dphi`` by central differences, less the generalised force of a world-fixed tip moment (N m)."""
    phi = np.asarray(phi, float)
    n = phi.size
    E = np.eye(n) * h
    V = potential(m, T, np.concatenate([phi + E, phi - E]), loads)
    g = (V[:n] - V[n:]) / (2 * h)
    if any(loads.tip_moment):
        g = g - vnlkit.tip_jacobian(m, phi)[3:].T @ np.asarray(loads.tip_moment)
    return g


def oracle_hessian(m, T, phi, loads, h=1e-5):
    """Finite-difference Jacobian of :func:`oracle_gradient` (the Hessian, for forces)."""
    n = phi.size
    H = np.zeros((n, n))
    for l in range(n):
        e = np.zeros(n)
        e[l] = h
        H[:, l] = (oracle_gradient(m, T, phi + e, loads) - oracle_gradient(m, T, phi - e, loads)) / (2 * h)
    return H


def oracle(m, T, loads, starts=40, seed=0, first_only=True):
    """Stable equilibria found independently: a list of ``(phi, max|grad|, min eigenvalue)``.

    Starts: the load-free closed form, straight, the load-free state perturbed, and random angles within
    each joint's contact range.  With ``first_only`` it stops at the first stable one.
    """
    from scipy import optimize

    rng = np.random.default_rng(seed)
    n = m.n_joints
    free = vnlkit.solve(m, T, loads=Loads()).joint_angles
    rng_ = np.minimum(m.contact_range, np.pi)
    x0s = [free, np.zeros(n)] + [free + rng.normal(0, 0.3, n) for _ in range(starts // 4)]
    x0s += [rng.uniform(-1, 1, n) * rng_ for _ in range(starts - len(x0s))]
    scale = float(np.sum(T)) * float(m.disk_radii.max())
    moment = any(loads.tip_moment)
    found = []
    for x0 in x0s:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            if moment:
                x = optimize.root(lambda p: oracle_gradient(m, T, p, loads) / scale, x0, method="hybr",
                                  options=dict(xtol=1e-13)).x
            else:
                r = optimize.minimize(lambda p: potential(m, T, p, loads) / scale, x0,
                                      jac=lambda p: oracle_gradient(m, T, p, loads) / scale, method="BFGS",
                                      options=dict(gtol=1e-12, maxiter=2000))
                x = r.x
                for _ in range(5):  # Newton polish on the finite-difference Hessian
                    H = oracle_hessian(m, T, x, loads)
                    try:
                        x = x - np.linalg.solve(H, oracle_gradient(m, T, x, loads))
                    except np.linalg.LinAlgError:
                        break
        if not (np.all(np.isfinite(x)) and np.max(np.abs(x)) <= 2 * np.pi):
            continue
        g = float(np.max(np.abs(oracle_gradient(m, T, x, loads))))
        H = oracle_hessian(m, T, x, loads)
        ev = float(np.linalg.eigvalsh(0.5 * (H + H.T))[0])
        if g < 1e-8 and ev > 1e-9 * scale:
            found.append((x, g, ev))
            if first_only:
                break
    return found


# ------------------------------------------------------------------ the run
def run(cases, seed, quick=False, check_converged=True):
    # warm-up: numba compilation / cache load, both paths
    w, wT, wl, _ = random_case(seed, 0)
    vnlkit.solve(w, wT[None], loads=Loads(tip_force=(0.0, 0.01, 0.0)))
    times, failures, out_of_range, worst_grad, general_cases, is_general = [], [], 0, 0.0, 0, []
    for i in range(cases):
        m, T, loads, general = random_case(seed, i)
        general_cases += general
        is_general.append(general)
        t0 = time.perf_counter()
        res = vnlkit.solve(m, T[None], loads=loads)
        times.append(time.perf_counter() - t0)
        st = int(res.status[0])
        if st == Status.NOT_CONVERGED:
            reason = getattr(res, "reason", None)
            failures.append(dict(case=i, n_joints=m.n_joints, general_faces=bool(general),
                                 tip_moment=bool(any(loads.tip_moment)),
                                 reason=str(reason[0]) if reason is not None else ""))
        elif check_converged:
            out_of_range += st == Status.OUT_OF_CONTACT_RANGE
            worst_grad = max(worst_grad, float(np.max(np.abs(oracle_gradient(m, T, res.joint_angles[0], loads)))))
    solver_failures, unresolved = [], []
    for f in failures:
        m, T, loads, _ = random_case(seed, f["case"])
        if not resolvable(m, T):
            f["oracle_stable_equilibrium"] = None  # beyond the oracle's resolution
            unresolved.append(f["case"])
            continue
        found = oracle(m, T, loads, starts=12 if quick else 40)
        f["oracle_stable_equilibrium"] = bool(found)
        if found:
            f["oracle_angles_rad"] = found[0][0].tolist()
            solver_failures.append(f["case"])
    t = np.array(times)
    gen = np.array(is_general, dtype=bool)

    def pct(x, q):
        return float(np.percentile(x, q)) if x.size else float("nan")

    return {
        "cases": cases, "seed": seed, "general_face_cases": int(general_cases),
        "not_converged": len(failures),
        "solver_failures": len(solver_failures),  # NOT_CONVERGED where the oracle found a stable equilibrium
        "solver_failure_cases": solver_failures,
        "unresolved": len(unresolved),  # NOT_CONVERGED where the oracle cannot decide (see `resolvable`)
        "unresolved_cases": unresolved,
        "out_of_contact_range": int(out_of_range),
        "max_oracle_gradient_at_converged_Nm": worst_grad,
        "p50_s": float(np.percentile(t, 50)), "p99_s": float(np.percentile(t, 99)), "max_s": float(t.max()),
        "total_s": float(t.sum()),
        "equal_circles_p50_s": pct(t[~gen], 50), "equal_circles_p99_s": pct(t[~gen], 99),
        "general_faces_p50_s": pct(t[gen], 50), "general_faces_p99_s": pct(t[gen], 99),
        "failures": failures,
        "machine": {"python": platform.python_version(), "numpy": np.__version__, "vnlkit": vnlkit.__version__},
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--quick", action="store_true", help="40 cases, fewer oracle starts (a smoke run)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    cases = 40 if a.quick else a.cases
    out = run(cases, a.seed, quick=a.quick)
    if a.json:
        print(json.dumps(out, indent=1))
        return 0
    print(f"{out['cases']} random loaded cases (seed {out['seed']}; {out['general_face_cases']} with general faces)")
    print(f"NOT_CONVERGED: {out['not_converged']}; of them with a stable equilibrium found by the oracle "
          f"(solver failures): {out['solver_failures']} {out['solver_failure_cases']}; beyond the oracle's "
          f"resolution: {out['unresolved']} {out['unresolved_cases']}")
    for f in out["failures"]:
        print(f"  case {f['case']}: {f['n_joints']} joints{', general faces' if f['general_faces'] else ''}"
              f"{', tip moment' if f['tip_moment'] else ''}; oracle: "
              f"{ {True: 'a stable equilibrium exists', False: 'none found', None: 'unresolved'}[f['oracle_stable_equilibrium']]}"
              + (f"; reason: {f['reason']}" if f["reason"] else ""))
    print(f"converged rows out of the contact range: {out['out_of_contact_range']}; "
          f"largest oracle gradient at a converged answer: {out['max_oracle_gradient_at_converged_Nm']:.2g} N m "
          f"(finite differences of the potential; the solver's tolerance is max|G| < 1e-12 N m)")
    print(f"time per case: p50 {out['p50_s'] * 1e3:.2f} ms, p99 {out['p99_s'] * 1e3:.2f} ms, "
          f"max {out['max_s'] * 1e3:.1f} ms (total {out['total_s']:.1f} s)")
    print(f"  equal circles (compiled kernel): p50 {out['equal_circles_p50_s'] * 1e3:.2f} ms, "
          f"p99 {out['equal_circles_p99_s'] * 1e3:.2f} ms; general faces (numpy path): "
          f"p50 {out['general_faces_p50_s'] * 1e3:.2f} ms, p99 {out['general_faces_p99_s'] * 1e3:.2f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
