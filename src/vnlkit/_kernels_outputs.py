"""Compiled outputs of a solve (numba): every geometric and contact output in one pass, and the disks' clearance.

* :func:`outputs_batch` -- for two equal circles at every joint (the closed-form case): per row the disk
  poses, hole positions, tendon lengths, contact forces and moments, and the contacts' normal and in-plane
  tangential forces, in one compiled pass over the rows (threads as :func:`vnlkit.set_num_threads`).  The
  numpy reference is ``vnlkit._kinematics`` (``disk_poses``, ``hole_positions``, ``tendon_lengths``) and
  ``vnlkit._statics.contact_loads`` / ``vnlkit._feasibility.contact_feasibility``; the results agree to
  1e-12 (tests/test_kernels_outputs.py).  Other faces, and contacts given by a solver (loaded, friction,
  displacement solves), use the numpy paths.
* :func:`clearance_batch` -- the self-collision check of ``vnlkit._feasibility`` compiled: GJK on the disks'
  support functions, pair by pair, the pairs of a row in increasing order of a rigorous lower bound (the
  bounding spheres', then the capsules') and skipped once the bound proves them neither the nearest pair nor
  colliding.  A pair's GJK starts from the nearest points of its two facing faces where both are circles
  (:func:`_facing_faces`: a closed form, the common perpendicular of the faces' cylinders) and those points
  lie on the faces: where they are the solids' nearest points GJK's duality gap certifies them at its first
  step.  Overlapping pairs are handed back to the numpy EPA (``_feasibility._penetration``).  Faces: flat,
  circles and ellipses (a sampled profile uses the numpy path).
* :func:`every_one` -- one row: :func:`outputs_batch`'s outputs and the trust checks in one compiled call
  (``Equilibrium``'s first read of any of them, for a single row).
* :func:`trust_batch` (``_trust_one`` for one row) -- the clearance, colliding disks, collision and
  feasibility flags of the rows of :func:`outputs_batch` in one compiled call (``Equilibrium.clearance``,
  ``.collides``, ``.feasible``).

``AVAILABLE`` (from ``vnlkit._kernels``) is False without numba; callers then use numpy.
"""

from __future__ import annotations

import math

import numpy as np

from . import _kernels

__all__ = ["NAMES", "OUTPUT_BUDGET", "supported", "skipped", "outputs_batch", "every_one", "clearance_supported", "clearance_batch",
           "trust_batch"]

_MIN_ROWS_PER_THREAD = 4_000  # below this a thread costs more than it saves


def supported(manipulator) -> bool:
    """The compiled outputs serve this manipulator: numba is installed and every joint is two equal circles."""
    if not _kernels.AVAILABLE:
        return False
    cache = manipulator.__dict__.setdefault("_kernel_cache", {})
    ok = cache.get("outputs_supported")
    if ok is None:
        cache["outputs_supported"] = ok = bool(manipulator.equal_circles)
    return ok


_c = _kernels.c_array  # C-contiguous and writeable: the one signature the kernels are compiled for


def _constants(m):
    """Per-manipulator arrays of :func:`_outputs_rows` (cached on the manipulator)."""
    cache = m.__dict__.setdefault("_kernel_cache", {})
    if "outputs" not in cache:
        from ._statics import _frames

        X = m.crossing
        n = m.n_joints
        th = m.joint_orientations
        # per joint: cos theta, sin theta, r, the contact-range bound
        J = np.stack([np.cos(th), np.sin(th), m.curve_radii, np.broadcast_to(m.contact_range, th.shape)], axis=1)
        tau, d = m.tendon_angles, m.tendon_offsets
        # per tendon and joint: hole x, y (apex frames), lower depth, upper depth, cos psi, the hole's offset along
        # joint k's rolling axis (x in disk k's paper frame; zero where the tendon does not cross: the contact
        # moment's arm, vnlkit._statics.contact_loads), sin psi
        H = np.zeros((m.n_tendons, n, 7))
        H[..., 0] = (d * np.cos(tau))[:, None]
        H[..., 1] = (d * np.sin(tau))[:, None]
        H[..., 2] = m.face_depths[..., 0]
        H[..., 3] = m.face_depths[..., 1]
        H[..., 4] = np.cos(m.span_angles)
        H[..., 5] = _frames(m)[0] * X
        H[..., 6] = np.sin(m.span_angles)
        cache["outputs"] = (np.ascontiguousarray(J), np.ascontiguousarray(H), np.ascontiguousarray(X),
                            np.ascontiguousarray(m.disk_lengths, dtype=float),
                            np.ascontiguousarray(_straight(m)))
    return cache["outputs"]


def _straight(m):
    from ._kinematics import straight_tendon_lengths

    return straight_tendon_lengths(m)


def _outputs_rows(phi, T, status, J, H, X, L, l0, poses, holes, lengths, forces, moments, normal, tangential,
                  friction, in_range):  # pragma: no cover - compiled
    """Every output of rows ``phi (B, n)``, ``T (B, m)`` into the arrays given (flagged rows: NaN)."""
    B, n = phi.shape
    mt = T.shape[1]
    nan = math.nan
    for b in range(B):
        if status[b] != 0:
            poses[b, :, :, :] = nan
            holes[b, :, :, :, :] = nan
            lengths[b, :] = nan
            forces[b, :, :] = nan
            moments[b, :, :] = nan
            normal[b, :] = nan
            tangential[b, :] = nan
            friction[b, :] = nan
            in_range[b, :] = False
            continue
        R00, R01, R02, R10, R11, R12, R20, R21, R22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        P0, P1, P2 = 0.0, 0.0, 0.0  # bottom apex of disk 0
        for q in range(mt):
            lengths[b, q] = l0[q]
        for i in range(n + 1):
            # disk i: pose at mid-length from its bottom apex
            h = 0.5 * L[i]
            poses[b, i, 0, 0], poses[b, i, 0, 1], poses[b, i, 0, 2], poses[b, i, 0, 3] = R00, R01, R02, P0 + R02 * h
            poses[b, i, 1, 0], poses[b, i, 1, 1], poses[b, i, 1, 2], poses[b, i, 1, 3] = R10, R11, R12, P1 + R12 * h
            poses[b, i, 2, 0], poses[b, i, 2, 1], poses[b, i, 2, 2], poses[b, i, 2, 3] = R20, R21, R22, P2 + R22 * h
            poses[b, i, 3, 0], poses[b, i, 3, 1], poses[b, i, 3, 2], poses[b, i, 3, 3] = 0.0, 0.0, 0.0, 1.0
            if i == n:
                break
            k = i  # joint k+1 (column k) above disk i
            # top apex of disk i (the frame of joint k+1's lower holes)
            Q0, Q1, Q2 = P0 + R02 * L[i], P1 + R12 * L[i], P2 + R22 * L[i]
            x = phi[b, k]
            c, s, r = J[k, 0], J[k, 1], J[k, 2]
            ch, sh = math.cos(0.5 * x), math.sin(0.5 * x)
            cp, sp = ch * ch - sh * sh, 2.0 * sh * ch  # (double angles: within 1 ulp of cos/sin phi)
            one = 1.0 - cp
            a00, a01, a02 = cp + one * c * c, one * c * s, sp * s
            a10, a11, a12 = a01, cp + one * s * s, -sp * c
            a20, a21, a22 = -a02, -a12, cp
            w = r * (2.0 * sh - sp)
            tx, ty, tz = s * w, -c * w, r * (2.0 * ch - cp - 1.0)
            # bottom apex of disk i+1
            P0 = Q0 + R00 * tx + R01 * ty + R02 * tz
            P1 = Q1 + R10 * tx + R11 * ty + R12 * tz
            P2 = Q2 + R20 * tx + R21 * ty + R22 * tz
            N00 = R00 * a00 + R01 * a10 + R02 * a20
            N01 = R00 * a01 + R01 * a11 + R02 * a21
            N02 = R00 * a02 + R01 * a12 + R02 * a22
            N10 = R10 * a00 + R11 * a10 + R12 * a20
            N11 = R10 * a01 + R11 * a11 + R12 * a21
            N12 = R10 * a02 + R11 * a12 + R12 * a22
            N20 = R20 * a00 + R21 * a10 + R22 * a20
            N21 = R20 * a01 + R21 * a11 + R22 * a21
            N22 = R20 * a02 + R21 * a12 + R22 * a22
            # holes of joint k+1: lower exits (top apex of disk i, rotation R), upper entries (bottom apex of
            # disk i+1, rotation N); the tendon sums of the contact loads
            Tb, S0 = 0.0, 0.0
            for q in range(mt):
                if not X[q, k]:
                    for e in range(2):
                        for f in range(3):
                            holes[b, q, k, e, f] = nan
                    continue
                hx, hy, dl, du = H[q, k, 0], H[q, k, 1], H[q, k, 2], H[q, k, 3]
                holes[b, q, k, 0, 0] = R00 * hx + R01 * hy - R02 * dl + Q0
                holes[b, q, k, 0, 1] = R10 * hx + R11 * hy - R12 * dl + Q1
                holes[b, q, k, 0, 2] = R20 * hx + R21 * hy - R22 * dl + Q2
                holes[b, q, k, 1, 0] = N00 * hx + N01 * hy + N02 * du + P0
                holes[b, q, k, 1, 1] = N10 * hx + N11 * hy + N12 * du + P1
                holes[b, q, k, 1, 2] = N20 * hx + N21 * hy + N22 * du + P2
                cpsi = H[q, k, 4]  # cos(psi + phi/2) = cos psi cos(phi/2) - sin psi sin(phi/2)
                lengths[b, q] += 2.0 * r * (cpsi - (cpsi * ch - H[q, k, 6] * sh))
                t = T[b, q]
                Tb += t
                S0 += t * H[q, k, 5]
            # contact loads (vnlkit._statics.contact_loads): f = Tb (0, sh, ch); M = -(S - Tb r_cb) x (0, -sh, -ch)
            # with its x component dropped, r_cb = (0, -r sh, -r ch + r - L/2): only (S - Tb r_cb)_x = S0 enters
            forces[b, k, 0] = 0.0
            forces[b, k, 1] = Tb * sh
            forces[b, k, 2] = Tb * ch
            moments[b, k, 0] = 0.0
            moments[b, k, 1] = -S0 * ch
            moments[b, k, 2] = S0 * sh
            # the common normal of two equal circles is the bisector (0, sin phi/2, cos phi/2)
            normal[b, k] = forces[b, k, 1] * sh + forces[b, k, 2] * ch
            tangential[b, k] = -forces[b, k, 1] * ch + forces[b, k, 2] * sh
            # as vnlkit._feasibility.required_friction
            nk, tk = normal[b, k], tangential[b, k]
            friction[b, k] = (abs(tk) / nk if nk > 0 else math.inf) if nk == nk and tk == tk else nan
            in_range[b, k] = abs(x) <= J[k, 3]
            R00, R01, R02, R10, R11, R12, R20, R21, R22 = N00, N01, N02, N10, N11, N12, N20, N21, N22


def _outputs_one(phi, T, status, J, H, X, L, l0, poses, holes, lengths, forces, moments, normal, tangential,
                 friction, in_range):  # pragma: no cover - compiled
    """:func:`_outputs_rows` of one row (``phi`` ``(n,)``, ``T`` ``(m,)``, ``status`` int, the outputs without the
    batch axis): the reshapes here, not in Python."""
    n, mt = phi.shape[0], T.shape[0]
    st = np.empty(1, dtype=np.int8)
    st[0] = status
    _outputs_rows(phi.reshape((1, n)), T.reshape((1, mt)), st, J, H, X, L, l0, poses.reshape((1, n + 1, 4, 4)),
                  holes.reshape((1, mt, n, 2, 3)), lengths.reshape((1, mt)), forces.reshape((1, n, 3)),
                  moments.reshape((1, n, 3)), normal.reshape((1, n)), tangential.reshape((1, n)),
                  friction.reshape((1, n)), in_range.reshape((1, n)))



def _every_one(phi, T, status, J, H, X, L, l0, D, pairs, S, poses, holes, lengths, forces, moments, normal,
               tangential, friction, in_range, clear, flags):  # pragma: no cover - compiled
    """:func:`_outputs_one` then :func:`_trust_one` of one row in one compiled call: the outputs without the
    batch axis into the arrays given, ``clear`` 0-d and ``flags`` ``(n_disks + 2,)`` as :func:`_trust_rows`
    (colliding disks, collides, feasible); returns the number of overlapping pairs (not 0: the clearance and
    disks need the numpy EPA).  (The arrays come from Python: returning them from here costs more.)"""
    n, mt = phi.shape[0], T.shape[0]
    nd = n + 1
    st = np.empty(1, dtype=np.int8)
    st[0] = status
    P = poses.reshape((1, nd, 4, 4))
    ir, nf = in_range.reshape((1, n)), normal.reshape((1, n))
    _outputs_rows(phi.reshape((1, n)), T.reshape((1, mt)), st, J, H, X, L, l0, P, holes.reshape((1, mt, n, 2, 3)),
                  lengths.reshape((1, mt)), forces.reshape((1, n, 3)), moments.reshape((1, n, 3)), nf,
                  tangential.reshape((1, n)), friction.reshape((1, n)), ir)
    return _trust_rows(P, D, pairs, S, st, ir, nf, clear.reshape(1), flags.reshape((1, nd + 2)))

_JIT = {}


def _compiled(name):
    """The numba-compiled kernel ``name`` (compiled, or loaded from numba's cache, on first use)."""
    if name not in _JIT:
        import numba

        g = globals()
        if name == "_trust_rows":  # the kernel it calls
            g["_clearance_rows"] = _compiled("_clearance_rows")
        if name == "_trust_one":
            g["_trust_rows"] = _compiled("_trust_rows")
        if name == "_outputs_one":
            g["_outputs_rows"] = _compiled("_outputs_rows")
        if name == "_every_one":
            g["_outputs_rows"] = _compiled("_outputs_rows")
            g["_trust_rows"] = _compiled("_trust_rows")
        if name == "_clearance_rows":  # the helpers it calls, compiled into its globals
            for h in ("_face", "_turn", "_support", "_min_norm", "_seg_distance", "_facing_faces"):
                g[h] = numba.njit(cache=True, nogil=True, error_model="numpy")(getattr(g[h], "py_func", g[h]))
        _JIT[name] = numba.njit(cache=True, nogil=True, error_model="numpy")(getattr(g[name], "py_func", g[name]))
    return _JIT[name]


def outputs_batch(manipulator, joint_angles, tensions, status, skip=()):
    """Every geometric and contact output of a closed-form solve, flagged rows NaN.

    Parameters
    ----------
    manipulator : Manipulator
        Two equal circles at every joint (:func:`supported`).
    joint_angles : ndarray, shape (..., n_joints)
        rad.
    tensions : ndarray, shape (..., n_tendons)
        N.
    status : ndarray, shape (...)
        Rows with ``status != 0`` give NaN everywhere.
    skip : collection of str, optional
        Outputs not to keep (computed into scratch arrays a chunk of rows at a time): the large ones of a large
        batch (see :func:`skipped`).

    Returns
    -------
    dict
        ``disk_poses`` ``(..., n_disks, 4, 4)`` m, ``hole_positions`` ``(..., n_tendons, n_joints, 2, 3)`` m,
        ``tendon_lengths`` ``(..., n_tendons)`` m, ``contact_forces`` and ``contact_moments``
        ``(..., n_joints, 3)`` N and N m, ``contact_normal_forces`` and ``contact_tangential_forces``
        ``(..., n_joints)`` N, ``required_contact_friction`` ``(..., n_joints)`` and ``in_contact_range``
        ``(..., n_joints)`` bool; as ``vnlkit.Equilibrium``'s attributes of those names.

    Examples
    --------
    >>> import numpy as np, vnlkit
    >>> m = vnlkit.load("paper-1")
    >>> out = outputs_batch(m, np.zeros(9), np.array([1.0, 1.0]), np.int8(0))
    >>> round(float(out["disk_poses"][1, 2, 3]) * 1e3, 6), out["hole_positions"].shape
    (18.0, (2, 9, 2, 3))
    """
    m = manipulator
    J, H, X, L, l0 = _constants(m)
    phi = np.asarray(joint_angles, float)
    batch = phi.shape[:-1]
    n, mt = m.n_joints, m.n_tendons
    if not batch and not skip:  # one row: its own entry, the outputs allocated without the batch axis
        out = [np.empty((n + 1, 4, 4)), np.empty((mt, n, 2, 3)), np.empty(mt), np.empty((n, 3)), np.empty((n, 3)),
               np.empty(n), np.empty(n), np.empty(n), np.empty(n, dtype=np.bool_)]
        _compiled("_outputs_one")(_c(phi, np.float64), _c(tensions, np.float64), int(status), J, H, X, L, l0, *out)
        return dict(zip(NAMES, out))
    phi2 = _c(phi.reshape(-1, n), np.float64)
    T2 = _c(np.asarray(tensions).reshape(-1, mt), np.float64)
    B = phi2.shape[0]
    st = _c(np.asarray(status).reshape(-1), np.int8)
    shapes = ((n + 1, 4, 4), (mt, n, 2, 3), (mt,), (n, 3), (n, 3), (n,), (n,), (n,), (n,))
    kept = [name not in skip for name in NAMES] if skip else None
    flat = [np.empty((B,) + sh) for sh in shapes[:-1]] + [np.empty((B, n), dtype=np.bool_)]
    if kept is not None:
        flat = [o if keep else None for o, keep in zip(flat, kept)]
    kernel = _compiled("_outputs_rows")
    threads = 1 if B < 2 * _MIN_ROWS_PER_THREAD else min(_kernels.num_threads(), B // _MIN_ROWS_PER_THREAD)
    if kept is None and threads <= 1:  # (the common case, without the machinery below)
        kernel(phi2, T2, st, J, H, X, L, l0, *flat)
        return {name: o.reshape(batch + o.shape[1:]) for name, o in zip(NAMES, flat)}

    def run(a, e):
        """Rows ``a:e``; the outputs not kept go to scratch arrays of :data:`_CHUNK` rows, a chunk at a time."""
        if kept is None:
            kernel(phi2[a:e], T2[a:e], st[a:e], J, H, X, L, l0, *(o[a:e] for o in flat))
            return
        scratch = [np.empty((min(_CHUNK, e - a),) + sh) if o is None else None for o, sh in zip(flat, shapes)]
        for c in range(a, e, _CHUNK):
            d = min(c + _CHUNK, e)
            kernel(phi2[c:d], T2[c:d], st[c:d], J, H, X, L, l0,
                   *(o[c:d] if o is not None else w[:d - c] for o, w in zip(flat, scratch)))

    if threads <= 1:
        run(0, B)
    else:  # nogil: contiguous row ranges on threads
        from concurrent.futures import ThreadPoolExecutor

        edges = np.linspace(0, B, threads + 1).astype(int)
        with ThreadPoolExecutor(threads) as pool:
            for f in [pool.submit(run, a, e) for a, e in zip(edges[:-1], edges[1:])]:
                f.result()
    return {name: o.reshape(batch + o.shape[1:]) for name, o in zip(NAMES, flat) if o is not None}



def every_one(manipulator, joint_angles, tensions, status, disk_table):
    """Every output of :func:`outputs_batch` and the trust checks of one row (no batch axis) in one compiled
    call (:func:`_every_one`), for a manipulator :func:`supported` serves.

    ``disk_table`` is ``vnlkit._feasibility._disk_table``, the function that gives a manipulator's disks and
    their pairs (passed in, as this module sits below ``_feasibility``), called on the first call for a
    manipulator only.

    Returns
    -------
    tuple
        The outputs of :data:`NAMES` in that order (arrays without the batch axis), the clearance (0-d, m),
        collides and feasible (``numpy.bool_``), the colliding disks ``(n_disks,)`` bool and the number of
        overlapping pairs: where it is not 0 the clearance, collides and disks are not final (the numpy EPA of
        ``vnlkit._feasibility.collision`` gives them; see ``vnlkit._feasibility.trust_rows``).

    Examples
    --------
    >>> import numpy as np, vnlkit
    >>> m = vnlkit.load("paper-1")
    >>> from vnlkit._feasibility import _disk_table
    >>> out = every_one(m, np.zeros(9), np.array([1.0, 1.0]), 0, _disk_table)
    >>> round(float(out[0][1, 2, 3]) * 1e3, 6), bool(out[10]), bool(out[11]), out[-1]  # collides, feasible
    (18.0, False, True, 0)
    """
    m = manipulator
    args = m.__dict__.get("_kernel_cache", _NONE).get("every_one")
    if args is None:
        m.__dict__.setdefault("_kernel_cache", {})["every_one"] = args = [
            _compiled("_every_one"), (*_constants(m), *disk_table(m), _SUBSETS), m.n_disks, None]
    kernel, consts, nd, entry = args
    n, mt = nd - 1, consts[2].shape[0]
    out = (np.empty((nd, 4, 4)), np.empty((mt, n, 2, 3)), np.empty(mt), np.empty((n, 3)), np.empty((n, 3)),
           np.empty(n), np.empty(n), np.empty(n), np.empty(n, dtype=np.bool_), np.empty(()))
    flags = np.empty(nd + 2, dtype=np.bool_)
    phi, T = joint_angles, tensions
    if not (phi.dtype == _F8 and phi.flags.carray):
        phi = _c(phi, np.float64)
    if not (T.dtype == _F8 and T.flags.carray):
        T = _c(T, np.float64)
    if entry is not None and phi.ndim == 1 and T.ndim == 1:  # the compiled entry itself: no type dispatch
        hits = entry(phi, T, int(status), *consts, *out, flags)
    else:
        call = (phi, T, int(status), *consts, *out, flags)
        hits = kernel(*call)
        if phi.ndim == 1 and T.ndim == 1:  # (the signature every later call has: its entry, typed once)
            import numba

            args[3] = kernel.overloads[tuple(numba.typeof(a) for a in call)].entry_point
    return out + (flags[nd], flags[nd + 1], flags[:nd], hits)


_NONE = {}
_F8 = np.dtype(np.float64)


_CHUNK = 4096  # rows of the scratch arrays of outputs not kept
#: a batch whose outputs would take more than this many bytes keeps only the large output asked for
OUTPUT_BUDGET = 64 * 2**20


def skipped(manipulator, rows, name):
    """The large outputs (disk poses, hole positions) :func:`outputs_batch` should not keep when output ``name``
    of ``rows`` rows is asked for: none if every output fits :data:`OUTPUT_BUDGET`, else the large ones but
    ``name`` (the small ones, ~100 numbers a row, are always kept)."""
    m = manipulator
    n, mt = m.n_joints, m.n_tendons
    if rows * 8 * (16 * (n + 1) + 6 * mt * n + 2 * mt + 10 * n) <= OUTPUT_BUDGET:
        return ()
    return tuple(k for k in ("disk_poses", "hole_positions") if k != name)


#: the outputs of :func:`outputs_batch`, in order
NAMES = ("disk_poses", "hole_positions", "tendon_lengths", "contact_forces", "contact_moments",
         "contact_normal_forces", "contact_tangential_forces", "required_contact_friction", "in_contact_range")


# ------------------------------------------------------------------------------ self-collision: compiled GJK
_TOL = 1e-9  # vnlkit._feasibility.TOL (a test keeps them equal)
_GJK_ITERS = 80  # vnlkit._feasibility._GJK_ITERS
# the subsets of a simplex of up to 4 points (size, indices), as vnlkit._feasibility._SUBSETS
_SUBSETS = np.array([[1, 0, 0, 0, 0], [1, 1, 0, 0, 0], [1, 2, 0, 0, 0], [1, 3, 0, 0, 0],
                     [2, 0, 1, 0, 0], [2, 0, 2, 0, 0], [2, 0, 3, 0, 0], [2, 1, 2, 0, 0], [2, 1, 3, 0, 0],
                     [2, 2, 3, 0, 0], [3, 0, 1, 2, 0], [3, 0, 1, 3, 0], [3, 0, 2, 3, 0], [3, 1, 2, 3, 0],
                     [4, 0, 1, 2, 3]], dtype=np.int64)


def clearance_supported(manipulator) -> bool:
    """The compiled clearance serves this manipulator: numba is installed and no face is a sampled profile."""
    if not _kernels.AVAILABLE:
        return False
    cache = manipulator.__dict__.setdefault("_kernel_cache", {})
    if "clearance_supported" not in cache:
        from ._faces import Profile

        cache["clearance_supported"] = not any(isinstance(f, Profile) for pair in manipulator.faces for f in pair)
    return cache["clearance_supported"]


def _face(kd, p1, p2, p3, y):  # pragma: no cover - compiled
    """Depth ``h(|y|)``, signed slope ``dh/dy`` and curvature ``d2h/dy2`` of a face at lateral offset ``y`` (as
    ``_feasibility._Faces``; kind 0 flat, 1 circle of radius p1 with the tangent beyond p2 of slope p3, 2 ellipse
    of half-axes p1, p2)."""
    a = abs(y)
    sg = -1.0 if y < 0 else 1.0
    if kd == 1:
        R = p1
        ai = min(a, p2)
        q = math.sqrt(max(R * R - ai * ai, 1e-300))
        if a > ai:
            return R - q + p3 * (a - ai), sg * p3, 0.0
        return R - q, sg * ai / q, R * R / (q * q * q)
    if kd == 2:
        st = min(a / p1, 1.0)
        ct = math.sqrt(max(1.0 - st * st, 1e-300))
        h2 = (p2 / (p1 * p1)) / (ct * ct * ct) if st < 1.0 else 0.0
        return p2 * (1.0 - ct), sg * (p2 / p1) * st / ct, h2
    return 0.0, 0.0, 0.0


def _turn(ct, st, dt):  # pragma: no cover - compiled
    """``(cos(t + dt), sin(t + dt))`` from ``(cos t, sin t)``: the Taylor series of ``cos dt``, ``sin dt`` to
    ``dt^12`` (relative error below 1e-17 for ``|dt| <= 0.25``), libm beyond."""
    if abs(dt) <= 0.25:
        u = dt * dt
        sd = dt * (1.0 + u * (-1.0 / 6 + u * (1.0 / 120 + u * (-1.0 / 5040 + u * (1.0 / 362880
                                                                                    + u * (-1.0 / 39916800))))))
        cd = 1.0 + u * (-0.5 + u * (1.0 / 24 + u * (-1.0 / 720 + u * (1.0 / 40320 + u * (-1.0 / 3628800
                                                                                         + u / 479001600)))))
    else:
        sd, cd = math.sin(dt), math.cos(dt)
    return ct * cd - st * sd, st * cd + ct * sd


def _support(D, i, R, o, d0, d1, d2, warm):  # pragma: no cover - compiled
    """Support point of disk ``i`` (rotation ``R`` (3, 3), bottom apex ``o`` (3,)) in world direction ``d``.

    As ``_feasibility._support``: on the top rim for ``d_z >= 0`` (disk frame), else the bottom one, at the
    across-offset ``y`` maximising the concave ``f(y) = |a| sqrt(c^2 - y^2) + b y - |d_z| h(y)``: the root of
    ``f'`` by Newton's method on the rim angle ``t`` (``y = c sin t``), its cosine and sine carried along
    (:func:`_turn`: no libm call for a step below 0.25), safeguarded by bisection on ``sin t`` (the numpy
    reference bisects on ``y`` to ``2c / 2^44``; here the last Newton step is below 1e-13: ``c |dt| < 1e-15``
    m).  ``warm`` (3,): ``(1, cos t, sin t)`` of the last answer of this GJK, the start (``warm[0] == 0``: from
    the answer for a flat face), overwritten with this answer.  Returns the world point.
    """
    l0 = R[0, 0] * d0 + R[1, 0] * d1 + R[2, 0] * d2
    l1 = R[0, 1] * d0 + R[1, 1] * d1 + R[2, 1] * d2
    l2 = R[0, 2] * d0 + R[1, 2] * d1 + R[2, 2] * d2
    side = 1 if l2 >= 0 else 0
    F = D[i, side]
    kd, p1, p2, p3, ct, st, c, L = int(F[0]), F[1], F[2], F[3], F[4], F[5], F[6], F[7]
    a = l0 * ct + l1 * st
    b = -l0 * st + l1 * ct
    dz = abs(l2)
    aa = abs(a)
    # the rim at angle t: along |a|'s side c cos t, across y = c sin t; g = df/dt, decreasing on [-pi/2, pi/2]
    lo, hi = -1.0, 1.0  # the bracket of sin t
    if warm[0] > 0:
        co, si = warm[1], warm[2]
    else:  # the answer for a flat face (the middle of the arc where that is its end: a = 0)
        hyp = math.sqrt(aa * aa + b * b)
        co, si = (aa / hyp, b / hyp) if aa > 0 else (1.0, 0.0)
    for _ in range(200):
        y = c * si
        _, h1, h2 = _face(kd, p1, p2, p3, y)
        bb = b - dz * h1
        g = c * (-aa * si + bb * co)
        if g > 0:
            lo = si
        elif g < 0:
            hi = si
        elif co > 0:  # (at an end of the arc, t = +-pi/2, g vanishes with dy/dt: not an answer)
            break
        gp = c * (-aa * co - bb * si) - dz * h2 * (c * co) ** 2
        if gp < 0:
            dt = -g / gp
            cn, sn = _turn(co, si, dt)
            if abs(g) <= -1e-13 * gp:  # the Newton step is below 1e-13
                co, si = cn, sn
                break
            if not (lo < sn < hi and cn > 0):
                sn = 0.5 * (lo + hi)
                cn = math.sqrt(max(1.0 - sn * sn, 0.0))
        else:
            sn = 0.5 * (lo + hi)
            cn = math.sqrt(max(1.0 - sn * sn, 0.0))
        co, si = cn, sn
        if hi - lo <= 1e-15:
            break
    warm[0], warm[1], warm[2] = 1.0, co, si
    y = c * si
    h, _, _ = _face(kd, p1, p2, p3, y)
    xa = c * co
    if a < 0:
        xa = -xa
    elif a == 0:
        xa = 0.0
    z = L - h if side == 1 else h
    x0, x1 = xa * ct - y * st, xa * st + y * ct
    return (R[0, 0] * x0 + R[0, 1] * x1 + R[0, 2] * z + o[0], R[1, 0] * x0 + R[1, 1] * x1 + R[1, 2] * z + o[1],
            R[2, 0] * x0 + R[2, 1] * x1 + R[2, 2] * z + o[2])


def _min_norm(P, npts, S, v):  # pragma: no cover - compiled
    """Nearest point ``v`` (3,) to the origin of the hull of ``P[:npts]`` (as ``_feasibility._min_norm``): every
    face of the simplex that holds the newest point ``P[npts - 1]`` tried, the nearest with all weights positive
    kept; the points kept are moved to the front of ``P``.  Returns ``(number kept, inside)`` (inside: the
    origin is in a tetrahedron).

    (The numpy reference tries every face.  While GJK runs, the new support point ``w`` has ``v.w < |v|^2`` for
    the last nearest point ``v`` of the kept points, so the segment from ``v`` to ``w`` comes nearer than every
    face without ``w``: those cannot win.)"""
    best = math.inf
    bs = -1
    inside = False
    x0 = x1 = x2 = 0.0
    for q in range(S.shape[0]):
        k = S[q, 0]
        if S[q, k] != npts - 1:  # faces hold the newest point (indices ascend: it is the last)
            continue
        i0 = S[q, 1]
        p0, p1, p2 = P[i0, 0], P[i0, 1], P[i0, 2]
        ok = True
        if k == 1:
            y0, y1, y2 = p0, p1, p2
        elif k == 2:
            e0, e1, e2 = P[S[q, 2], 0] - p0, P[S[q, 2], 1] - p1, P[S[q, 2], 2] - p2
            ee = e0 * e0 + e1 * e1 + e2 * e2
            ok = ee > 1e-30
            t = -(e0 * p0 + e1 * p1 + e2 * p2) / (ee if ee > 0 else 1.0)
            ok = ok and (1 - t > 0) and (t > 0)
            y0, y1, y2 = p0 + t * e0, p1 + t * e1, p2 + t * e2
        elif k == 3:
            a0, a1, a2 = P[S[q, 2], 0] - p0, P[S[q, 2], 1] - p1, P[S[q, 2], 2] - p2
            b0, b1, b2 = P[S[q, 3], 0] - p0, P[S[q, 3], 1] - p1, P[S[q, 3], 2] - p2
            a11 = a0 * a0 + a1 * a1 + a2 * a2
            a12 = a0 * b0 + a1 * b1 + a2 * b2
            a22 = b0 * b0 + b1 * b1 + b2 * b2
            r1 = -(a0 * p0 + a1 * p1 + a2 * p2)
            r2 = -(b0 * p0 + b1 * p1 + b2 * p2)
            det = a11 * a22 - a12 * a12
            ok = det > 1e-12 * max(a11 * a22, 1e-300)
            dd = det if det > 0 else 1.0
            t1 = (r1 * a22 - r2 * a12) / dd
            t2 = (a11 * r2 - a12 * r1) / dd
            ok = ok and (1 - t1 - t2 > 0) and (t1 > 0) and (t2 > 0)
            y0, y1, y2 = p0 + t1 * a0 + t2 * b0, p1 + t1 * a1 + t2 * b1, p2 + t1 * a2 + t2 * b2
        else:
            # columns e1, e2, e3; Cramer's rule for E t = -p0
            a0, a1, a2 = P[1, 0] - p0, P[1, 1] - p1, P[1, 2] - p2
            b0, b1, b2 = P[2, 0] - p0, P[2, 1] - p1, P[2, 2] - p2
            c0, c1, c2 = P[3, 0] - p0, P[3, 1] - p1, P[3, 2] - p2
            det = a0 * (b1 * c2 - b2 * c1) - b0 * (a1 * c2 - a2 * c1) + c0 * (a1 * b2 - a2 * b1)
            scale = (math.sqrt(a0 * a0 + a1 * a1 + a2 * a2) * math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
                     * math.sqrt(c0 * c0 + c1 * c1 + c2 * c2))
            ok = abs(det) > 1e-10 * max(scale, 1e-300)
            if ok:
                r0, r1, r2 = -p0, -p1, -p2
                t1 = (r0 * (b1 * c2 - b2 * c1) - b0 * (r1 * c2 - r2 * c1) + c0 * (r1 * b2 - r2 * b1)) / det
                t2 = (a0 * (r1 * c2 - r2 * c1) - r0 * (a1 * c2 - a2 * c1) + c0 * (a1 * r2 - a2 * r1)) / det
                t3 = (a0 * (b1 * r2 - b2 * r1) - b0 * (a1 * r2 - a2 * r1) + r0 * (a1 * b2 - a2 * b1)) / det
                ok = (1 - t1 - t2 - t3 > 0) and (t1 > 0) and (t2 > 0) and (t3 > 0)
            y0, y1, y2 = 0.0, 0.0, 0.0
        if not ok:
            continue
        d2 = y0 * y0 + y1 * y1 + y2 * y2
        if d2 < best:
            best = d2
            bs = q
            x0, x1, x2 = y0, y1, y2
            inside = k == 4
    v[0], v[1], v[2] = x0, x1, x2
    if bs < 0:
        return npts, False
    k = S[bs, 0]
    for e in range(k):  # the kept points to the front (indices ascending: a point never overwrites one unread)
        j = S[bs, 1 + e]
        for a in range(3):
            P[e, a] = P[j, a]
    return k, inside


def _seg_distance(p0, d0, p1, d1, pts):  # pragma: no cover - compiled
    """Distance between segments ``p0 + s d0`` and ``p1 + t d1`` (as ``_feasibility._segments_distance``); the
    closest points into ``pts`` (6,)."""
    r0, r1, r2 = p0[0] - p1[0], p0[1] - p1[1], p0[2] - p1[2]
    a = d0[0] * d0[0] + d0[1] * d0[1] + d0[2] * d0[2]
    e = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    f = d1[0] * r0 + d1[1] * r1 + d1[2] * r2
    c = d0[0] * r0 + d0[1] * r1 + d0[2] * r2
    b = d0[0] * d1[0] + d0[1] * d1[1] + d0[2] * d1[2]
    den = a * e - b * b
    s = min(max((b * f - c * e) / den, 0.0), 1.0) if den > 1e-20 * a * e else 0.0
    t = (b * s + f) / e
    if t < 0:
        s = min(max(-c / a, 0.0), 1.0)
    elif t > 1:
        s = min(max((b - c) / a, 0.0), 1.0)
    t = min(max(t, 0.0), 1.0)
    q0 = p0[0] + s * d0[0] - p1[0] - t * d1[0]
    q1 = p0[1] + s * d0[1] - p1[1] - t * d1[1]
    q2 = p0[2] + s * d0[2] - p1[2] - t * d1[2]
    for a in range(3):
        pts[a] = p0[a] + s * d0[a]
        pts[3 + a] = p1[a] + t * d1[a]
    return math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)


def _clearance_rows(poses, D, pairs, S, vals, gaps, overlap, steps, clear, disks):  # pragma: no cover - compiled
    """Pair clearances of rows of disk poses ``(B, n_disks, 4, 4)`` (centre frames), best first.

    Per row: a lower bound of every pair from the disks' bounding spheres (centre distance less both radii
    ``sqrt(c^2 + (L/2)^2)``), its capsule bounds (the clearance lies in ``[segment distance - c_i - c_j, segment
    distance]``) when the pair first comes up; then GJK steps, always on the open pair of smallest lower bound
    (the largest of its bounds and GJK's certified separation), until that bound exceeds both 0 and the smallest upper bound
    of any pair less :data:`_TOL`: no open pair can then collide or be nearer than the best value by more than
    the tolerance (and the pair holding that value is finished: its gap is at most :data:`_TOL`).  Finished pairs get their distance (GJK's
    upper bound, at least the capsule bound) and gap in ``vals``/``gaps``, the rest NaN; pairs GJK found
    overlapping are marked in ``overlap`` (their depth is the numpy EPA's), and counted: the return value.  ``steps[b]``: GJK steps taken;
    ``clear[b]`` the smallest value (NaN in rows with a non-finite pose entry), ``disks[b, i]`` disk i is in a pair of value
    ``<= 0`` (both before EPA: overlapping pairs count 0).
    """
    B, nd = poses.shape[0], poses.shape[1]
    NP = pairs.shape[0]
    # the scratch arrays, views of one float and one int allocation (a call for one row pays for these)
    W = np.empty(16 * nd + 31 * NP + 8)
    Rs = W[:9 * nd].reshape((nd, 3, 3))
    os_ = W[9 * nd:12 * nd].reshape((nd, 3))
    ax = W[12 * nd:15 * nd].reshape((nd, 3))
    rho = W[15 * nd:16 * nd]  # each disk lies in the sphere about its centre through its rim corners
    w0 = 16 * nd
    lo = W[w0:w0 + NP]
    key = W[w0 + NP:w0 + 2 * NP]
    ub = W[w0 + 2 * NP:w0 + 3 * NP]
    glb = W[w0 + 3 * NP:w0 + 4 * NP]
    P = W[w0 + 4 * NP:w0 + 16 * NP].reshape((NP, 4, 3))
    V = W[w0 + 16 * NP:w0 + 19 * NP].reshape((NP, 3))
    TA = W[w0 + 19 * NP:w0 + 22 * NP].reshape((NP, 3))  # (1, cos, sin) of the pair's last rim angles (warm starts)
    TB = W[w0 + 22 * NP:w0 + 25 * NP].reshape((NP, 3))
    SA = W[w0 + 25 * NP:w0 + 31 * NP].reshape((NP, 6))  # per pair: the axis segments' closest points, A's, B's
    vn = W[w0 + 31 * NP:w0 + 31 * NP + 3]
    FF = W[w0 + 31 * NP + 3:w0 + 31 * NP + 8]
    Q = np.zeros(3 * NP, dtype=np.int64)
    state = Q[:NP]  # 3 sphere bound only, 0 capsule bounds, 1 running, 2 finished
    its = Q[NP:2 * NP]
    npts = Q[2 * NP:]
    for i in range(nd):
        rho[i] = math.sqrt(D[i, 0, 6] * D[i, 0, 6] + 0.25 * D[i, 0, 7] * D[i, 0, 7])
    hits = 0
    for b in range(B):
        for q in range(NP):
            vals[b, q] = math.nan
            gaps[b, q] = math.nan
            overlap[b, q] = False
        steps[b] = 0
        for i in range(nd):
            disks[b, i] = False
        clear[b] = math.nan
        finite = True
        for i in range(nd):
            for r in range(3):
                for s in range(4):
                    finite = finite and abs(poses[b, i, r, s]) < math.inf
        if not finite:
            continue
        for i in range(nd):
            L = D[i, 0, 7]
            for r in range(3):
                for s in range(3):
                    Rs[i, r, s] = poses[b, i, r, s]
                ax[i, r] = poses[b, i, r, 2] * L
                os_[i, r] = poses[b, i, r, 3] - 0.5 * ax[i, r]
        umin = math.inf
        for q in range(NP):  # the bounding spheres' lower bound first: the capsules' when the pair comes up
            i, j = pairs[q, 0], pairs[q, 1]
            e0 = poses[b, i, 0, 3] - poses[b, j, 0, 3]
            e1 = poses[b, i, 1, 3] - poses[b, j, 1, 3]
            e2 = poses[b, i, 2, 3] - poses[b, j, 2, 3]
            key[q] = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2) - rho[i] - rho[j]
            state[q] = 3
        while True:
            p = -1
            kmin = math.inf
            for q in range(NP):
                if state[q] != 2 and key[q] < kmin:
                    kmin = key[q]
                    p = q
            if p < 0 or kmin > max(umin - _TOL, 0.0):
                break
            i, j = pairs[p, 0], pairs[p, 1]
            if state[p] == 3:  # the capsules: a lower bound and (the axis segments) an upper one
                seg = _seg_distance(os_[i], ax[i], os_[j], ax[j], SA[p])
                lo[p] = seg - D[i, 0, 6] - D[j, 0, 6]
                key[p] = max(key[p], lo[p])
                ub[p] = seg
                umin = min(umin, seg)
                state[p] = 0
                continue
            if state[p] == 0:  # GJK from the faces' nearest points if they are, else the axis segments' closest
                v0, v1, v2 = SA[p, 0] - SA[p, 3], SA[p, 1] - SA[p, 4], SA[p, 2] - SA[p, 5]  # (points of A - B)
                TA[p, 0] = 0.0
                TB[p, 0] = 0.0
                if _facing_faces(D, i, Rs[i], os_[i], j, Rs[j], os_[j], FF):
                    v0, v1, v2 = FF[0], FF[1], FF[2]
                    TA[p, 0], TA[p, 1], TA[p, 2] = 1.0, math.sqrt(max(1.0 - FF[3] * FF[3], 0.0)), FF[3]
                    TB[p, 0], TB[p, 1], TB[p, 2] = 1.0, math.sqrt(max(1.0 - FF[4] * FF[4], 0.0)), FF[4]
                if v0 * v0 + v1 * v1 + v2 * v2 == 0:
                    v0 = 1e-6
                P[p, 0, 0], P[p, 0, 1], P[p, 0, 2] = v0, v1, v2
                V[p, 0], V[p, 1], V[p, 2] = v0, v1, v2
                npts[p] = 1
                ub[p] = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)  # GJK's own bound (umin keeps the capsule's too)
                glb[p] = -math.inf
                its[p] = 0
                state[p] = 1
            v0, v1, v2 = V[p, 0], V[p, 1], V[p, 2]
            a0, a1, a2 = _support(D, i, Rs[i], os_[i], -v0, -v1, -v2, TA[p])
            c0, c1, c2 = _support(D, j, Rs[j], os_[j], v0, v1, v2, TB[p])
            w0, w1, w2 = a0 - c0, a1 - c1, a2 - c2
            nv = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
            glb[p] = max(glb[p], (v0 * w0 + v1 * w1 + v2 * w2) / nv)
            its[p] += 1
            steps[b] += 1
            finished = ub[p] - glb[p] <= _TOL
            if not finished:
                k = npts[p]
                P[p, k, 0], P[p, k, 1], P[p, k, 2] = w0, w1, w2
                kept, inside = _min_norm(P[p], k + 1, S, vn)
                nn = math.sqrt(vn[0] * vn[0] + vn[1] * vn[1] + vn[2] * vn[2])
                npts[p] = kept
                V[p, 0], V[p, 1], V[p, 2] = vn[0], vn[1], vn[2]
                ub[p] = min(ub[p], nn)
                finished = ub[p] - glb[p] <= _TOL  # (the next step would stop at once)
                if inside or nn <= 1e-15:
                    overlap[b, p] = True
                    hits += 1
                    finished = True
            key[p] = max(lo[p], glb[p])
            umin = min(umin, ub[p])
            if finished or its[p] >= _GJK_ITERS:
                state[p] = 2
                gaps[b, p] = ub[p] - glb[p]
                vals[b, p] = max(ub[p], lo[p])
                if overlap[b, p]:
                    vals[b, p] = 0.0
                    umin = min(umin, 0.0)
        best = math.inf
        for q in range(NP):
            v = vals[b, q]
            if v == v:
                best = min(best, v)
                if v <= 0:
                    disks[b, pairs[q, 0]] = True
                    disks[b, pairs[q, 1]] = True
        clear[b] = best
    return hits


def _facing_faces(D, i, RA, oA, j, RB, oB, out):  # pragma: no cover - compiled
    """The nearest points of the faces that face each other, disk ``i``'s top and disk ``j``'s bottom
    (``i < j``), where both are circles and the points lie on the faces: ``out`` (5,) their difference (a point
    of ``A - B``) and their across-offsets over the disks' radii, and True; else False.

    A circular face is a patch of a circular cylinder (radius ``R``, axis along its joint's rolling axis, ``R``
    inside the disk from its apex): the nearest points of two such cylinders lie on the common perpendicular of
    their axes, ``R`` from each axis.  Where both lie on the patches (on the face's side of its cylinder, inside
    the disk's radius and, for a face narrower than the disk, inside the arc) they are points of the solids:
    GJK started from their difference certifies it in one step when they are the solids' nearest points (the
    tied nearest pairs of a bent manipulator are such: their faces' rulings are nearest, which GJK on the rims
    approaches only linearly)."""
    FA = D[i, 1]
    FB = D[j, 0]
    if int(FA[0]) != 1 or int(FB[0]) != 1:
        return False
    RrA, ytA, ctA, stA, cA_, LA = FA[1], FA[2], FA[4], FA[5], FA[6], FA[7]
    RrB, ytB, ctB, stB, cB_ = FB[1], FB[2], FB[4], FB[5], FB[6]
    # the cylinders' axes: point and unit direction, world
    hA = LA - RrA
    pa0, pa1, pa2 = oA[0] + RA[0, 2] * hA, oA[1] + RA[1, 2] * hA, oA[2] + RA[2, 2] * hA
    ea0, ea1, ea2 = RA[0, 0] * ctA + RA[0, 1] * stA, RA[1, 0] * ctA + RA[1, 1] * stA, RA[2, 0] * ctA + RA[2, 1] * stA
    pb0, pb1, pb2 = oB[0] + RB[0, 2] * RrB, oB[1] + RB[1, 2] * RrB, oB[2] + RB[2, 2] * RrB
    eb0, eb1, eb2 = RB[0, 0] * ctB + RB[0, 1] * stB, RB[1, 0] * ctB + RB[1, 1] * stB, RB[2, 0] * ctB + RB[2, 1] * stB
    r0, r1, r2 = pa0 - pb0, pa1 - pb1, pa2 - pb2
    bb = ea0 * eb0 + ea1 * eb1 + ea2 * eb2
    cc = ea0 * r0 + ea1 * r1 + ea2 * r2
    ff = eb0 * r0 + eb1 * r1 + eb2 * r2
    den = 1.0 - bb * bb
    if not den > 1e-12:
        return False
    sa = (bb * ff - cc) / den
    tb = (ff - bb * cc) / den
    qa0, qa1, qa2 = pa0 + sa * ea0, pa1 + sa * ea1, pa2 + sa * ea2
    qb0, qb1, qb2 = pb0 + tb * eb0, pb1 + tb * eb1, pb2 + tb * eb2
    d0, d1, d2 = qb0 - qa0, qb1 - qa1, qb2 - qa2
    dl = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if not dl > RrA + RrB:
        return False
    u0, u1, u2 = d0 / dl, d1 / dl, d2 / dl
    # on the face's side of each cylinder (A's face: its outward normal u has a positive axial part; B's: -u)
    if not (RA[0, 2] * u0 + RA[1, 2] * u1 + RA[2, 2] * u2 > 0 and RB[0, 2] * u0 + RB[1, 2] * u1 + RB[2, 2] * u2 > 0):
        return False
    xa0, xa1, xa2 = qa0 + RrA * u0, qa1 + RrA * u1, qa2 + RrA * u2
    xb0, xb1, xb2 = qb0 - RrB * u0, qb1 - RrB * u1, qb2 - RrB * u2
    # the points' offsets along and across each face (disk frames): inside the disk, inside the arc
    g0, g1, g2 = xa0 - oA[0], xa1 - oA[1], xa2 - oA[2]
    l0 = RA[0, 0] * g0 + RA[1, 0] * g1 + RA[2, 0] * g2
    l1 = RA[0, 1] * g0 + RA[1, 1] * g1 + RA[2, 1] * g2
    ya = -l0 * stA + l1 * ctA
    if not (l0 * l0 + l1 * l1 <= cA_ * cA_ and abs(ya) <= ytA):
        return False
    g0, g1, g2 = xb0 - oB[0], xb1 - oB[1], xb2 - oB[2]
    l0 = RB[0, 0] * g0 + RB[1, 0] * g1 + RB[2, 0] * g2
    l1 = RB[0, 1] * g0 + RB[1, 1] * g1 + RB[2, 1] * g2
    yb = -l0 * stB + l1 * ctB
    if not (l0 * l0 + l1 * l1 <= cB_ * cB_ and abs(yb) <= ytB):
        return False
    out[0], out[1], out[2] = xa0 - xb0, xa1 - xb1, xa2 - xb2
    out[3], out[4] = ya / cA_, yb / cB_  # sin t of the rulings' rim ends: the supports' warm starts
    return True


def _trust_rows(poses, D, pairs, S, status, in_range, normal, clear, flags):  # pragma: no cover - compiled
    """:func:`_clearance_rows` of rows ``poses`` ``(B, n_disks, 4, 4)``: ``clear[b]`` and ``flags[b, :n_disks]``
    (the colliding disks), then ``flags[b, n_disks]`` collides (``clear[b] <= 0``) and ``flags[b, n_disks + 1]``
    feasible: ``status[b] == 0``, every ``in_range[b]``, no collision, no ``normal[b] < 0`` (as
    ``vnlkit.Equilibrium.feasible``; NaN compares False).  Returns the number of overlapping pairs (their rows'
    clearance and disks need the numpy EPA: left to the caller; their flags are final, they collide)."""
    B, nd = poses.shape[0], poses.shape[1]
    NP = pairs.shape[0]
    G = np.empty((2, B, NP))
    vals, gaps = G[0], G[1]
    overlap = np.empty((B, NP), dtype=np.bool_)  # (C-contiguous, as from Python: a column slice of one
    disks = np.empty((B, nd), dtype=np.bool_)  # array would compile _clearance_rows a second time)
    steps = np.empty(B, dtype=np.int64)
    hits = _clearance_rows(poses, D, pairs, S, vals, gaps, overlap, steps, clear, disks)
    for b in range(B):
        for i in range(nd):
            flags[b, i] = disks[b, i]
        hit = clear[b] <= 0
        ok = status[b] == 0 and not hit
        for k in range(in_range.shape[1]):
            ok = ok and in_range[b, k] and not normal[b, k] < 0
        flags[b, nd] = hit
        flags[b, nd + 1] = ok
    return hits


def _trust_one(poses, D, pairs, S, status, in_range, normal, clear, flags):  # pragma: no cover - compiled
    """:func:`_trust_rows` of one row: ``poses`` ``(n_disks, 4, 4)``, ``status`` int, ``in_range`` and ``normal``
    ``(n_joints,)``, ``clear`` 0-d, ``flags`` ``(n_disks + 2,)`` (the reshapes here, not in Python)."""
    nd, n = poses.shape[0], in_range.shape[0]
    st = np.empty(1, dtype=np.int8)
    st[0] = status
    return _trust_rows(poses.reshape((1, nd, 4, 4)), D, pairs, S, st, in_range.reshape((1, n)),
                       normal.reshape((1, n)), clear.reshape(1), flags.reshape((1, nd + 2)))


def trust_batch(D, pairs, poses, status, in_range, normal):
    """The clearance, colliding disks, collision and feasibility flag of rows in one compiled call
    (:func:`_trust_rows`): ``(clearance (...), colliding disks (..., n_disks), collides (...), feasible (...),
    number of overlapping pairs)`` for ``poses`` ``(..., n_disks, 4, 4)``, ``status`` ``(...)`` int8,
    ``in_range`` (bool) and ``normal`` ``(..., n_joints)`` (C-contiguous, as :func:`outputs_batch` makes them).
    Where pairs overlap (the count is not 0) the clearance and disks of their rows are not final (EPA)."""
    if poses.ndim == 3:
        nd = poses.shape[0]
        clear = np.empty(())
        flags = np.empty(nd + 2, dtype=np.bool_)
        hits = _compiled("_trust_one")(poses, D, pairs, _SUBSETS, int(status), in_range, normal, clear, flags)
        return clear, flags[:nd], flags[nd], flags[nd + 1], hits
    batch = poses.shape[:-3]
    nd = poses.shape[-3]
    clear = np.empty(batch)
    flags = np.empty(batch + (nd + 2,), dtype=np.bool_)
    B = clear.size
    P4, st = poses.reshape((B, nd, 4, 4)), _c(np.reshape(status, B), np.int8)
    ir, nf = in_range.reshape((B, -1)), normal.reshape((B, -1))
    c1, f2 = clear.reshape(B), flags.reshape((B, nd + 2))
    kernel = _compiled("_trust_rows")
    threads = 1 if B < 2 * _MIN_CLEARANCE_ROWS else min(_kernels.num_threads(), B // _MIN_CLEARANCE_ROWS)
    if threads <= 1:
        hits = kernel(P4, D, pairs, _SUBSETS, st, ir, nf, c1, f2)
    else:
        from concurrent.futures import ThreadPoolExecutor

        edges = np.linspace(0, B, threads + 1).astype(int)
        with ThreadPoolExecutor(threads) as pool:
            parts = [pool.submit(kernel, P4[a:e], D, pairs, _SUBSETS, st[a:e], ir[a:e], nf[a:e], c1[a:e], f2[a:e])
                     for a, e in zip(edges[:-1], edges[1:])]
            hits = sum(f.result() for f in parts)
    return clear, flags[..., :nd], flags[..., nd], flags[..., nd + 1], hits


def clearance_batch(D, pairs, poses):
    """Compiled pair clearances of rows of disk poses: ``(values (B, P), gaps (B, P), overlap (B, P) bool,
    GJK steps (B,), clearance (B,), colliding disks (B, n_disks) bool, number of overlapping pairs)``; values
    NaN where a pair was not needed (see :func:`_clearance_rows`) or a pose entry of the row is not finite;
    overlapping pairs hold 0 (their depth is EPA's, left to the caller, as are the clearances of their rows).
    A row without pairs: clearance inf.

    ``D`` ``(n_disks, 2, 8)``: per disk and end face (0 bottom, 1 top) the face's kind and three parameters (as
    ``vnlkit._feasibility._face_params``), cos and sin of its joint's orientation, the disk's radius and length
    (``_feasibility._disk_table``); ``pairs`` ``(P, 2)`` int64 (``_feasibility.disk_pairs``); ``poses``
    ``(B, n_disks, 4, 4)``: ``world_T_disk`` (the disks' centre frames) of :func:`vnlkit.disk_poses`.
    """
    poses = _c(poses, np.float64)
    B = poses.shape[0]
    NP = pairs.shape[0]
    vals, gaps = np.empty((B, NP)), np.empty((B, NP))
    overlap = np.empty((B, NP), dtype=np.bool_)
    steps = np.empty(B, dtype=np.int64)
    clear = np.empty(B)
    disks = np.empty((B, poses.shape[1]), dtype=np.bool_)
    kernel = _compiled("_clearance_rows")
    threads = 1 if B < 2 * _MIN_CLEARANCE_ROWS else min(_kernels.num_threads(), B // _MIN_CLEARANCE_ROWS)
    if threads <= 1:
        hits = kernel(poses, D, pairs, _SUBSETS, vals, gaps, overlap, steps, clear, disks)
    else:
        from concurrent.futures import ThreadPoolExecutor

        edges = np.linspace(0, B, threads + 1).astype(int)
        with ThreadPoolExecutor(threads) as pool:
            parts = [pool.submit(kernel, poses[a:e], D, pairs, _SUBSETS, vals[a:e], gaps[a:e],
                                 overlap[a:e], steps[a:e], clear[a:e], disks[a:e])
                     for a, e in zip(edges[:-1], edges[1:])]
            hits = sum(f.result() for f in parts)
    return vals, gaps, overlap, steps, clear, disks, hits


_MIN_CLEARANCE_ROWS = 200
