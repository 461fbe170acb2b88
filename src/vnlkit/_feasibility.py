"""Is an equilibrium physically possible?  Self-collision of the disks and feasibility of the rolling contacts.

Two checks the statics itself does not make (vnlkit's model has no disk-disk contact
but at the joints, and treats every rolling contact as able to push and hold):

* **Self-collision.**  Every disk is a convex solid: the cylinder of its radius ``c``
  between its two faces, each face extruded along its joint's rolling axis.  Such a
  solid is the convex hull of its two rim curves (the face rims on the cylinder), so
  its support function -- the farthest point in a direction -- is a 1-D concave
  maximisation along one rim (:func:`_support`, bisection on the derivative to 1e-14
  m).  The distance between two disks is found by GJK on the support functions
  (vectorised over every pair and batch row), stopped when its duality gap -- the
  distance of the simplex's nearest point minus the separation the last support
  direction proves -- is below :data:`TOL` (1 nm).  Where the solids overlap (GJK's simplex
  holds the origin) the clearance is minus the penetration depth -- the distance from the
  origin to the boundary of ``A - B``, the shortest translation that separates them -- by
  EPA on the same support functions, bracketed to :data:`TOL_DEPTH` (10 nm).  Pairs whose
  capsule bound (distance of the disks' axis segments less both radii) exceeds the row's
  smallest axis distance can be neither the closest pair nor colliding and are skipped.
  This numpy code is the reference.  :func:`collision` (and so ``Equilibrium.clearance``)
  uses the compiled GJK of :mod:`vnlkit._kernels_outputs` where it serves (numba installed,
  no sampled-profile face): the same algorithm pair by pair, the support point by Newton's
  method on the rim angle, and the pairs of a row **best first**: always a GJK step on the
  open pair of smallest certified lower bound (its bounding spheres', its capsule bound or
  GJK's separation), until that bound exceeds 0 and the smallest upper bound of any pair
  less :data:`TOL`.  A pair's GJK starts from the nearest points of its facing circular
  faces where they lie on the faces (the common perpendicular of the faces' cylinders, in
  closed form): on a bent manipulator those are the solids' nearest points, tied between
  pairs, which GJK on the rims approaches only linearly; from there its duality gap
  certifies them in one step.  Every colliding pair is then found, the row's clearance is
  within :data:`TOL` of the reference's, and the pairs left open are NaN in
  :func:`compiled_pair_clearances`.  Overlapping pairs go to this module's EPA.
  :func:`trust_rows` gives the clearance and the feasibility flag of the compiled outputs'
  rows in one compiled call (``Equilibrium.clearance``, ``.collides``, ``.feasible``).
* **Contact feasibility.**  At joint k the two faces touch at one line; the common
  normal there is the lower face's normal at its contact point (tangent angle
  ``beta_L = atan h_L'(y_L)``, on the ``-sign(phi)`` side).  The contact force on disk
  k splits into its normal component (positive = compression), the tangential one in
  the plane normal to the rolling axis, and the axial one along the rolling axis
  (carried by the faces' extrusion: not slip of the rolling).  A negative normal force
  is a tension the contact cannot carry: the disks separate.  ``|tangential| /
  normal`` is the friction coefficient the rolling needs to roll without slip.

Conventions and the rule for flagged rows: ``docs/conventions.md``.
"""

from __future__ import annotations

import itertools

import numpy as np

from . import _kinematics as kin
from ._faces import Circle, Ellipse

__all__ = ["TOL", "TOL_DEPTH", "disk_pairs", "pair_clearances", "collision", "contact_normals", "contact_feasibility",
           "colliding_disks", "capsule_bounds", "required_friction",
           "compiled_pair_clearances", "trust_rows"]

#: duality-gap tolerance of the distance between two separated disks, m
TOL = 1e-9
_BISECT = 44  # support-point bisection steps: 2c / 2^44 < 1e-15 m for c < 10 mm
_GJK_ITERS = 80
_EPA_ITERS = 200
#: bracket width of the penetration depth of two overlapping disks (EPA), m
TOL_DEPTH = 1e-8


# ------------------------------------------------------------------------------------------ disk geometry
def _face_params(face, c):
    """One face of a disk as a row of parameters ``(kind, p1, p2, p3)`` and the face itself (profiles)."""
    if face is None:
        return (0, 0.0, 0.0, 0.0), None
    if isinstance(face, Circle):
        R = face.radius
        if R <= c:  # narrower than the disk: its convex hull, the circle up to the tangent from the rim corner
            yt = R * R / c
            return (1, R, yt, R / np.sqrt(max(c * c - R * R, 1e-300))), None
        return (1, R, np.inf, 0.0), None
    if isinstance(face, Ellipse):
        return (2, face.a, face.b, 0.0), None
    return (3, 0.0, 0.0, 0.0), face


class _Disks:
    """Per-disk constants of the solids: radius, length, and per end face (0 bottom, 1 top) its parameters."""

    def __init__(self, m):
        n = m.n_joints
        self.c = np.asarray(m.disk_radii, float)
        self.L = np.asarray(m.disk_lengths, float)
        self.kind = np.zeros((m.n_disks, 2), np.int64)
        self.par = np.zeros((m.n_disks, 2, 3))
        self.theta = np.zeros((m.n_disks, 2))
        self.profiles = {}  # (disk, side) -> Profile face
        for i in range(m.n_disks):
            for side, k, which in ((0, i, 1), (1, i + 1, 0)):  # bottom face: joint i's upper; top: joint i+1's lower
                face = m.faces[k - 1][which] if 1 <= k <= n else None
                (kd, a, b, q), prof = _face_params(face, self.c[i])
                self.kind[i, side] = kd
                self.par[i, side] = (a, b, q)
                self.theta[i, side] = m.joint_orientations[k - 1] if 1 <= k <= n else 0.0
                if prof is not None:
                    self.profiles[(i, side)] = prof


class _Faces:
    """The end faces met by a set of support queries (disk and side per query), evaluated together."""

    def __init__(self, D, disk, side):
        kind = D.kind[disk, side]
        p = D.par[disk, side]
        self.all_circles = bool((kind == 1).all())
        self.circ = np.flatnonzero(kind == 1)
        self.ell = np.flatnonzero(kind == 2)
        self.R, self.yt, self.mt = p[self.circ, 0], p[self.circ, 1], p[self.circ, 2]
        self.finite_yt = np.isfinite(self.yt)
        self.A, self.B = p[self.ell, 0], p[self.ell, 1]
        self.prof = [(np.flatnonzero((disk == i) & (side == s)), face) for (i, s), face in D.profiles.items()]
        self.prof = [(sel, face) for sel, face in self.prof if sel.size]

    def __call__(self, y):
        """Depth ``h(|y|)`` and signed slope ``dh/dy`` at lateral offsets ``y`` ``(N,)`` (0 on flat faces)."""
        a = np.abs(y)
        h = np.zeros_like(y)
        h1 = np.zeros_like(y)
        if self.circ.size:
            ac = a if self.all_circles else a[self.circ]
            R = self.R
            ai = np.where(self.finite_yt, np.minimum(ac, self.yt), ac)
            q = np.sqrt(np.maximum(R * R - ai * ai, 1e-300))
            hi = R - q
            si = ai / q
            beyond = ac > ai
            hc = np.where(beyond, hi + self.mt * (ac - ai), hi)
            sc = np.where(beyond, self.mt, si)
            if self.all_circles:
                h, h1 = hc, sc
            else:
                h[self.circ], h1[self.circ] = hc, sc
        if self.ell.size:
            st = np.minimum(a[self.ell] / self.A, 1.0)
            ct = np.sqrt(np.maximum(1.0 - st * st, 1e-300))
            h[self.ell] = self.B * (1.0 - ct)
            h1[self.ell] = (self.B / self.A) * st / ct
        for sel, face in self.prof:
            hh, d1, _, _ = face.eval(np.minimum(a[sel], face.half_width))
            h[sel], h1[sel] = hh, d1
        return h, np.where(y < 0, -h1, h1)


def _support(D, disk, R, o, d):
    """Support points (farthest in direction ``d``) of disks ``disk`` ``(N,)`` at apex poses ``R`` ``(N, 3, 3)``,
    ``o`` ``(N, 3)``, world directions ``d`` ``(N, 3)``: world points ``(N, 3)``.

    The solid is the hull of its two rims; for ``d_z >= 0`` (disk frame) the farthest point is on the top rim,
    otherwise on the bottom one.  Along a rim at across-offset ``y`` (from the face's joint axis) the point is
    ``(sign(a) sqrt(c^2 - y^2), y)`` in (along, across) coordinates, at height ``L - h_top(y)`` or ``h_bottom(y)``:
    ``f(y) = |a| sqrt(c^2 - y^2) + b y - |d_z| h(y)`` is concave, maximised by bisection on ``f'``.
    """
    dl = np.einsum("nba,nb->na", R, d)
    side = np.where(dl[:, 2] >= 0, 1, 0)
    faces = _Faces(D, disk, side)
    th = D.theta[disk, side]
    ct, st = np.cos(th), np.sin(th)
    a = dl[:, 0] * ct + dl[:, 1] * st
    b = -dl[:, 0] * st + dl[:, 1] * ct
    dz = np.abs(dl[:, 2])
    c = D.c[disk]
    c2 = c * c
    aa = np.abs(a)
    lo, hi = -c.copy(), c.copy()
    for _ in range(_BISECT):
        y = 0.5 * (lo + hi)
        _, h1 = faces(y)
        up = b - dz * h1 > aa * y / np.sqrt(np.maximum(c2 - y * y, 1e-300))
        lo = np.where(up, y, lo)
        hi = np.where(up, hi, y)
    y = 0.5 * (lo + hi)
    h, _ = faces(y)
    xa = np.where(a >= 0, 1.0, -1.0) * np.sqrt(np.maximum(c2 - y * y, 0.0))
    xa = np.where(a == 0, 0.0, xa)
    z = np.where(side == 1, D.L[disk] - h, h)
    local = np.stack([xa * ct - y * st, xa * st + y * ct, z], axis=-1)
    return np.einsum("nab,nb->na", R, local) + o


# ------------------------------------------------------------------------------------------------- GJK
_SUBSETS = [s for k in (1, 2, 3, 4) for s in itertools.combinations(range(4), k)]


def _min_norm(P, valid):
    """Nearest point to the origin of the hull of up to 4 points ``P`` ``(N, 4, 3)`` (``valid`` ``(N, 4)``).

    Every face of the simplex is tried (its affine nearest point and barycentric weights); the nearest of those
    whose weights are all positive is the answer.  Returns ``v`` ``(N, 3)``, the points kept ``(N, 4)`` bool and
    ``inside`` ``(N,)`` (the origin is inside a tetrahedron: the solids overlap).
    """
    N = P.shape[0]
    best = np.full(N, np.inf)
    v = np.zeros((N, 3))
    keep = np.zeros((N, 4), bool)
    inside = np.zeros(N, bool)
    for S in _SUBSETS:
        ok = valid[:, list(S)].all(axis=1)
        if not ok.any():
            continue
        p0 = P[:, S[0]]
        if len(S) == 1:
            x, lam = p0, np.ones((N, 1))
        elif len(S) == 2:
            e = P[:, S[1]] - p0
            ee = np.einsum("na,na->n", e, e)
            ok &= ee > 1e-30
            t = -np.einsum("na,na->n", e, p0) / np.where(ee > 0, ee, 1.0)
            x = p0 + t[:, None] * e
            lam = np.stack([1 - t, t], axis=-1)
        elif len(S) == 3:
            e1, e2 = P[:, S[1]] - p0, P[:, S[2]] - p0
            a11, a12, a22 = (np.einsum("na,na->n", e1, e1), np.einsum("na,na->n", e1, e2),
                             np.einsum("na,na->n", e2, e2))
            r1, r2 = -np.einsum("na,na->n", e1, p0), -np.einsum("na,na->n", e2, p0)
            det = a11 * a22 - a12 * a12
            ok &= det > 1e-12 * np.maximum(a11 * a22, 1e-300)
            dd = np.where(det > 0, det, 1.0)
            t1, t2 = (r1 * a22 - r2 * a12) / dd, (a11 * r2 - a12 * r1) / dd
            x = p0 + t1[:, None] * e1 + t2[:, None] * e2
            lam = np.stack([1 - t1 - t2, t1, t2], axis=-1)
        else:
            E = np.stack([P[:, 1] - p0, P[:, 2] - p0, P[:, 3] - p0], axis=-1)  # columns
            det = np.linalg.det(E)
            scale = np.prod(np.linalg.norm(E, axis=1), axis=-1)
            ok &= np.abs(det) > 1e-10 * np.maximum(scale, 1e-300)
            Es = np.where(ok[:, None, None], E, np.eye(3))
            t = np.linalg.solve(Es, -p0[..., None])[..., 0]
            x = np.zeros_like(p0)
            lam = np.concatenate([1 - t.sum(axis=-1, keepdims=True), t], axis=-1)
        ok &= (lam > 0).all(axis=-1)
        d2 = np.einsum("na,na->n", x, x)
        better = ok & (d2 < best)
        best = np.where(better, d2, best)
        v[better] = x[better]
        mask = np.zeros(4, bool)
        mask[list(S)] = True
        keep[better] = mask
        if len(S) == 4:
            inside |= better
    return v, keep, inside


def _gjk(D, ia, ib, RA, oA, RB, oB, v0):
    """Distance between disk pairs by GJK: ``(upper bound, lower bound, overlap)`` ``(N,)`` each."""
    N = ia.size
    P = np.zeros((N, 4, 3))
    P[:, 0] = v0
    valid = np.zeros((N, 4), bool)
    valid[:, 0] = True
    v = v0.copy()
    ub = np.linalg.norm(v, axis=-1)
    lb = np.full(N, -np.inf)
    overlap = np.zeros(N, bool)
    tet = np.full((N, 4, 3), np.nan)  # the simplex that holds the origin (where it does)
    active = np.ones(N, bool)
    for _ in range(_GJK_ITERS):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        vv = v[idx]
        w = (_support(D, ia[idx], RA[idx], oA[idx], -vv) - _support(D, ib[idx], RB[idx], oB[idx], vv))
        nv = np.linalg.norm(vv, axis=-1)
        sep = np.einsum("na,na->n", vv, w) / nv
        lb[idx] = np.maximum(lb[idx], sep)
        done = ub[idx] - lb[idx] <= TOL
        Pi, vi = P[idx], valid[idx]
        slot = np.argmin(vi, axis=1)  # a free slot (the kept simplex has at most 3 points)
        Pi[np.arange(idx.size), slot] = w
        vi[np.arange(idx.size), slot] = True
        vn, keep, inside = _min_norm(Pi, vi)
        nn = np.linalg.norm(vn, axis=-1)
        tiny = inside | (nn <= 1e-15)
        step = ~done
        P[idx[step]] = Pi[step]
        valid[idx[step]] = keep[step]
        v[idx[step]] = vn[step]
        ub[idx[step]] = np.minimum(ub[idx[step]], nn[step])
        overlap[idx[step & tiny]] = True
        got = step & tiny
        tet[idx[got]] = np.where(keep[got][..., None] | inside[got, None, None], Pi[got], np.nan)
        active[idx[done | tiny]] = False
    return ub, lb, overlap, tet


def _reach(D, ia, ib, RA, oA, RB, oB, n):
    """Support of ``A - B`` in unit directions ``n`` ``(N, 3)``: its value ``h(n)`` and point ``x(n)``."""
    x = _support(D, ia, RA, oA, n) - _support(D, ib, RB, oB, -n)
    return np.einsum("na,na->n", n, x), x


class _Polytope:
    """EPA's polytope for one pair: vertices inside ``A - B`` around the origin, outward triangles."""

    def __init__(self, tet):
        self.V = [p for p in tet]
        centre = tet.mean(axis=0)
        self.F = []
        for f in ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)):
            nrm = np.cross(tet[f[1]] - tet[f[0]], tet[f[2]] - tet[f[0]])
            self.F.append(f if np.dot(nrm, tet[f[0]] - centre) > 0 else (f[0], f[2], f[1]))
        self._planes()

    def _planes(self):
        V = np.asarray(self.V)
        F = np.asarray(self.F)
        nrm = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
        ln = np.linalg.norm(nrm, axis=-1)
        self.n = nrm / np.maximum(ln, 1e-300)[:, None]
        self.d = np.einsum("fa,fa->f", self.n, V[F[:, 0]])
        self.d[ln <= 1e-300] = np.inf  # a degenerate triangle is never the nearest face

    def nearest(self):
        q = int(np.argmin(self.d))
        return self.n[q], float(self.d[q])

    def add(self, w):
        """Grow by the support point ``w``: drop the faces it sees, close the hole from it. False if it cannot."""
        V = np.asarray(self.V)
        F = np.asarray(self.F)
        seen = np.einsum("fa,fa->f", self.n, w - V[F[:, 0]]) > 1e-15 * (1e-3 + np.abs(self.d))
        if not seen.any():
            return False
        edges = {}
        for f in F[seen]:
            for e in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
                if (e[1], e[0]) in edges:
                    del edges[(e[1], e[0])]
                else:
                    edges[e] = True
        k = len(self.V)
        self.V.append(w)
        self.F = [tuple(f) for f in F[~seen]] + [(a, b, k) for a, b in edges]
        self._planes()
        return True


def _complete(D, ia, ib, RA, oA, RB, oB, simplex):
    """A tetrahedron of support points of one pair's ``A - B`` around GJK's last simplex (a point, edge or
    triangle that holds the origin: planar configurations), ``(4, 3)``; NaN if ``A - B`` is flat there."""
    pts = [p for p in simplex if np.isfinite(p).all()]
    one = lambda a: np.repeat(a[None], 6, axis=0)  # noqa: E731
    while len(pts) < 4:
        E = np.array([p - pts[0] for p in pts[1:]]).reshape(-1, 3)
        # directions normal to the simplex's affine hull
        _, sv, vt = np.linalg.svd(np.vstack([E, np.zeros((3, 3))]))
        rank = int(np.sum(sv > 1e-12 * max(sv.max(), 1e-300))) if E.size else 0
        comp = vt[rank:]
        dirs = np.concatenate([comp, -comp])
        k = dirs.shape[0]
        _, w = _reach(D, np.full(k, ia), np.full(k, ib), one(RA)[:k], one(oA)[:k], one(RB)[:k], one(oB)[:k], dirs)
        off = np.abs(np.einsum("ka,qa->kq", w - pts[0], comp)).max(axis=1)
        q = int(np.argmax(off))
        if off[q] <= 1e-13:
            return np.full((4, 3), np.nan)
        pts.append(w[q])
    return np.asarray(pts)


def _penetration(D, ia, ib, RA, oA, RB, oB, tet):
    """Minus the penetration depth of overlapping pairs by EPA, ``(N,)`` m, and its bracket width ``(N,)``.

    The depth is the distance from the origin to the boundary of ``A - B``.  EPA grows a polytope of support
    points inside ``A - B`` from GJK's tetrahedron: the distance ``d`` of its nearest face is a lower bound of
    the depth, the support value ``h(n)`` in that face's normal an upper bound; it stops when they are within
    :data:`TOL_DEPTH`.  Returns ``-`` the smallest upper bound (where GJK ended on a face without a
    tetrahedron, the pair touches: 0).
    """
    N = ia.size
    out = np.zeros(N)
    gap = np.zeros(N)
    for q in range(N):
        if not np.isfinite(tet[q]).all():
            tet[q] = _complete(D, ia[q], ib[q], RA[q], oA[q], RB[q], oB[q], tet[q])
    polys = {q: _Polytope(tet[q]) for q in range(N) if np.isfinite(tet[q]).all()}
    upper = {q: np.inf for q in polys}
    lower = {q: 0.0 for q in polys}
    for _ in range(_EPA_ITERS):
        live = sorted(polys)
        if not live:
            break
        near = [polys[q].nearest() for q in live]
        n = np.array([v[0] for v in near])
        sel = np.array(live)
        h, w = _reach(D, ia[sel], ib[sel], RA[sel], oA[sel], RB[sel], oB[sel], n)
        for t, q in enumerate(live):
            upper[q] = min(upper[q], float(h[t]))
            lower[q] = max(lower[q], near[t][1])
            if upper[q] - lower[q] <= TOL_DEPTH or not polys[q].add(w[t]):
                del polys[q]
    for q in upper:
        out[q] = -upper[q]
        gap[q] = upper[q] - lower[q]
    return out, gap


# ------------------------------------------------------------------------------------------- the pairs
def disk_pairs(manipulator) -> np.ndarray:
    """``(P, 2)`` int: every non-adjacent pair ``(i, j)``, ``j >= i + 2``, in order."""
    n = manipulator.n_disks
    return np.array([(i, j) for i in range(n) for j in range(i + 2, n)], dtype=np.int64).reshape(-1, 2)


def _segments_distance(p0, d0, p1, d1):
    """Distance between segments ``p0 + s d0`` and ``p1 + t d1``, ``s, t`` in [0, 1] (Ericson 5.1.9), ``(...)``."""
    r = p0 - p1
    a = np.einsum("...a,...a->...", d0, d0)
    e = np.einsum("...a,...a->...", d1, d1)
    f = np.einsum("...a,...a->...", d1, r)
    c = np.einsum("...a,...a->...", d0, r)
    b = np.einsum("...a,...a->...", d0, d1)
    den = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(den > 1e-20 * a * e, np.clip((b * f - c * e) / den, 0, 1), 0.0)
        t = (b * s + f) / e
        s = np.where(t < 0, np.clip(-c / a, 0, 1), np.where(t > 1, np.clip((b - c) / a, 0, 1), s))
        t = np.clip(t, 0, 1)
    q = p0 + s[..., None] * d0 - p1 - t[..., None] * d1
    return np.linalg.norm(q, axis=-1)


def _apex_frames(manipulator, joint_angles):
    phi = np.nan_to_num(np.asarray(joint_angles, float))
    Rs, ps, _, _ = kin._chain(manipulator, phi, keep_all=True)
    return Rs, ps


def capsule_bounds(manipulator, joint_angles):
    """Bounds of every pair's clearance from the disks' axis segments, ``(lower, upper)`` ``(..., P)`` m.

    Each solid lies inside the capsule of its axis segment (apex to apex) and radius ``c``, and contains the
    segment (the faces' depth is 0 on the axis): the clearance is at least the segments' distance less both
    radii and at most the segments' distance.
    """
    m = manipulator
    Rs, ps = _apex_frames(m, joint_angles)
    pr = disk_pairs(m)
    L = m.disk_lengths
    ax = Rs[..., :, :, 2] * L[:, None]
    seg = _segments_distance(ps[..., pr[:, 0], :], ax[..., pr[:, 0], :], ps[..., pr[:, 1], :], ax[..., pr[:, 1], :])
    c = m.disk_radii
    return seg - c[pr[:, 0]] - c[pr[:, 1]], seg


def pair_clearances(manipulator, joint_angles, *, prune: bool = True, return_gap: bool = False):
    """Clearance of every non-adjacent pair of disks (:func:`disk_pairs`), ``(..., P)`` m.

    Separated pairs: their distance (GJK, within :data:`TOL`).  Overlapping pairs: minus a penetration depth,
    ``<= 0`` (an upper bound of the depth).  With ``prune`` a pair whose capsule lower bound exceeds its row's
    smallest upper bound (it can be neither the closest pair nor colliding) is not computed: NaN.  Rows with a
    non-finite angle: NaN.  With ``return_gap`` also the width of each value's certified bracket ``(..., P)`` m
    (GJK's duality gap, EPA's depth bracket): the true value lies within it below the one returned.
    """
    m = manipulator
    phi = np.asarray(joint_angles, float)
    batch = phi.shape[:-1]
    pr = disk_pairs(m)
    out = np.full(batch + (pr.shape[0],), np.nan)
    if pr.shape[0] == 0:
        return out
    phi2 = phi.reshape(-1, m.n_joints)
    B = phi2.shape[0]
    good = np.isfinite(phi2).all(axis=-1)
    lo, up = capsule_bounds(m, phi2)
    need = good[:, None] & np.ones_like(lo, bool)
    if prune:
        need &= lo <= np.min(up, axis=-1, keepdims=True)
    rows, q = np.nonzero(need)
    res = np.full((B, pr.shape[0]), np.nan)
    gaps = np.full((B, pr.shape[0]), np.nan)
    if rows.size:
        res[rows, q], gaps[rows, q] = _exact_pairs(m, phi2, rows, q, lo[rows, q])
    res = res.reshape(batch + (pr.shape[0],))
    return (res, gaps.reshape(res.shape)) if return_gap else res


def _exact_pairs(m, phi2, rows, q, lo):
    """GJK (and EPA where they overlap) for pairs ``q`` of rows ``rows`` of ``phi2`` ``(B, n_joints)``, their
    capsule lower bounds ``lo``: the values and bracket widths of :func:`pair_clearances`, ``(N,)`` each."""
    pr = disk_pairs(m)
    D = _Disks(m)
    Rs, ps = _apex_frames(m, phi2)
    ia, ib = pr[q, 0], pr[q, 1]
    RA, oA, RB, oB = Rs[rows, ia], ps[rows, ia], Rs[rows, ib], ps[rows, ib]
    L = m.disk_lengths
    cA = oA + RA[:, :, 2] * (L[ia, None] / 2)
    cB = oB + RB[:, :, 2] * (L[ib, None] / 2)
    v0 = cA - cB
    v0 = np.where(np.linalg.norm(v0, axis=-1, keepdims=True) > 0, v0, [[1e-6, 0, 0]])
    ub, lb, overlap, tet = _gjk(D, ia, ib, RA, oA, RB, oB, v0)
    val = ub.copy()
    gap = ub - lb
    if overlap.any():
        o = np.flatnonzero(overlap)
        depth, dgap = _penetration(D, ia[o], ib[o], RA[o], oA[o], RB[o], oB[o], tet[o])
        val[o] = np.minimum(depth, 0.0)
        gap[o] = dgap
    # the solids lie in their capsules: never below the capsule bound (tightens EPA's last nanometres)
    return np.maximum(val, lo), gap


def compiled_pair_clearances(manipulator, joint_angles, poses=None, *, return_steps=False):
    """:func:`pair_clearances` by the compiled GJK (:func:`vnlkit._kernels_outputs.clearance_batch`), ``(..., P)``
    m; EPA (numpy) for the pairs it finds overlapping.

    The pairs of a row are taken best first and only as far as needed: a pair's value is NaN unless its lower
    bound (capsule, or GJK's certified separation) could not prove it neither the nearest pair nor colliding.
    So the row's smallest value is the clearance (within :data:`TOL`; every overlapping pair is computed) but
    fewer pairs have a value than with :func:`pair_clearances`' capsule pruning.  ``poses``: the rows'
    :func:`vnlkit.disk_poses`, if known.  With ``return_steps`` also the GJK steps taken per row ``(...)``.
    """
    vals, steps, _ = _compiled_pairs(manipulator, joint_angles, poses)
    return (vals, steps) if return_steps else vals


def _compiled_pairs(m, joint_angles, poses):
    """:func:`compiled_pair_clearances` ``(..., P)``, the GJK steps ``(...)``, and where no pair overlaps (no
    EPA) the kernel's ``(clearance, colliding disks)`` (else None)."""
    from . import _kernels_outputs

    if poses is None:
        poses = kin.disk_poses(m, joint_angles)  # (a row with a non-finite angle has non-finite poses: skipped)
    poses = np.asarray(poses, float)
    batch = poses.shape[:-3]
    D, pairs = _disk_table(m)
    vals, _, overlap, steps, clear, disks, hits = _kernels_outputs.clearance_batch(D, pairs, poses.reshape(
        (-1,) + poses.shape[-3:]))
    fast = None
    if hits:
        phi2 = np.asarray(joint_angles, float).reshape(-1, m.n_joints)
        rows, q = np.nonzero(overlap)
        lo = capsule_bounds(m, phi2[rows])[0][np.arange(rows.size), q]
        vals[rows, q] = _exact_pairs(m, phi2, rows, q, lo)[0]
    else:
        fast = clear.reshape(batch), disks.reshape(batch + (m.n_disks,))
    return vals.reshape(batch + vals.shape[-1:]), steps.reshape(batch), fast


def collision(manipulator, joint_angles, *, poses=None, kernel: str = "auto"):
    """Self-collision: ``clearance`` ``(...)`` m (smallest over the non-adjacent pairs; ``inf`` without pairs,
    NaN where an angle is not finite), ``collides`` ``(...)`` bool and the colliding disks ``(..., n_disks)`` bool.

    By the compiled GJK (:func:`compiled_pair_clearances`) where it serves (numba, no sampled-profile face) and
    ``kernel`` is not ``"numpy"``, else by :func:`pair_clearances`: the same clearance within :data:`TOL`
    (:data:`TOL_DEPTH` for overlaps) and the same colliding disks.  ``poses``: the rows' disk poses, if known.
    """
    from . import _kernels_outputs

    m = manipulator
    phi = np.asarray(joint_angles, float)
    pr = _incidence(m)  # one row per pair
    if kernel != "numpy" and pr.shape[0] and _kernels_outputs.clearance_supported(m):
        pc, _, fast = _compiled_pairs(m, phi, poses)
        if fast is not None:  # no pair overlaps: the kernel's clearance and disks (NaN compares False)
            return fast[0], fast[0] <= 0, fast[1]
    else:
        pc = pair_clearances(m, phi)
    good = np.isfinite(phi).all(axis=-1)
    if pr.shape[0] == 0:
        clearance = np.where(good, np.inf, np.nan)
    else:  # fmin skips the NaN of pairs not computed
        clearance = np.where(good, np.fmin.reduce(pc, axis=-1, initial=np.inf), np.nan)
    disks = ((pc <= 0) @ _incidence(m)) > 0  # NaN (skipped, bad rows) compares False
    with np.errstate(invalid="ignore"):
        collides = clearance <= 0
    return clearance, collides, disks


def trust_rows(m, joint_angles, poses, status, in_range, normal):
    """Clearance, collision and the feasibility flag in one compiled call
    (:func:`vnlkit._kernels_outputs.trust_batch`), from the compiled outputs pass: ``joint_angles``
    ``(..., n_joints)`` rad, ``poses`` ``(..., n_disks, 4, 4)``, ``status`` ``(...)`` int8, ``in_range``
    ``(..., n_joints)`` bool, ``normal`` ``(..., n_joints)`` N (C-contiguous, as
    :func:`vnlkit._kernels_outputs.outputs_batch` makes them; flagged rows NaN).

    Returns ``(clearance (...), collides (...), colliding disks (..., n_disks), feasible (...))``: as
    :func:`collision` (where a pair overlaps, that function: its depth by this module's EPA) and
    ``vnlkit.Equilibrium.feasible`` make them.
    """
    from . import _kernels_outputs

    cache = m.__dict__.setdefault("_kernel_cache", {})
    one = cache.get("trust_one")
    if one is None:
        D, pairs = _disk_table(m)
        cache["trust_one"] = one = (_kernels_outputs._compiled("_trust_one"), D, pairs, _kernels_outputs._SUBSETS,
                                    m.n_disks)
    if poses.ndim == 3:  # one row (the common call; its own compiled entry, nothing reshaped here)
        kernel, D, pairs, S, nd = one
        clear = np.empty(())
        flags = np.empty(nd + 2, dtype=np.bool_)
        if not kernel(poses, D, pairs, S, int(status), in_range, normal, clear, flags):
            return clear, flags[nd], flags[:nd], flags[nd + 1]
        hits = True
    else:
        clear, disks, collides, feasible, hits = _kernels_outputs.trust_batch(one[1], one[2], poses, status,
                                                                             in_range, normal)
    if hits:  # overlapping pairs: their depth by EPA, as collision() makes it (the feasibility flag as the property)
        phi = np.where((np.asarray(status) == 0)[..., None], joint_angles, np.nan)
        clear, collides, disks = collision(m, phi, poses=poses)
        feasible = (np.asarray(status) == 0) & in_range.all(axis=-1) & ~collides & ~(normal < 0).any(axis=-1)
    return clear, collides, disks, feasible


def _disk_table(m):
    """The disks for the compiled clearance, ``(n_disks, 2, 8)``: per disk and end face (0 bottom, 1 top) kind,
    three face parameters (as :func:`_face_params`), cos and sin of the face's joint orientation, ``c``, ``L``;
    and :func:`disk_pairs` (cached on the manipulator)."""
    cache = m.__dict__.setdefault("_kernel_cache", {})
    if "disks" not in cache:
        Dk = _Disks(m)
        D = np.zeros((m.n_disks, 2, 8))
        D[..., 0] = Dk.kind
        D[..., 1:4] = Dk.par
        D[..., 4] = np.cos(Dk.theta)
        D[..., 5] = np.sin(Dk.theta)
        D[..., 6] = Dk.c[:, None]
        D[..., 7] = Dk.L[:, None]
        cache["disks"] = (np.ascontiguousarray(D), np.ascontiguousarray(disk_pairs(m)))
    return cache["disks"]


def _incidence(m):
    """``(P, n_disks)``: 1 where disk i belongs to pair q (cached on the manipulator)."""
    cache = m.__dict__.setdefault("_kernel_cache", {})
    if "pair_incidence" not in cache:
        pr = disk_pairs(m)
        inc = np.zeros((pr.shape[0], m.n_disks))
        inc[np.arange(pr.shape[0]), pr[:, 0]] = 1.0
        inc[np.arange(pr.shape[0]), pr[:, 1]] = 1.0
        cache["pair_incidence"] = inc
    return cache["pair_incidence"]


def colliding_disks(result, index=()) -> tuple:
    """The indices of the disks that collide with a non-adjacent disk in one state of ``result``.

    Parameters
    ----------
    result : Equilibrium
    index : tuple of int, optional
        The batch row (``()`` for a single state).

    Returns
    -------
    tuple of int
        Sorted disk indices (empty when nothing collides or the row is flagged).
    """
    mask = result._collision[2][tuple(np.atleast_1d(index).tolist()) if index != () else ()]
    return tuple(int(i) for i in np.flatnonzero(mask))


# ------------------------------------------------------------------------------------- contact feasibility
def contact_normals(manipulator, joint_angles):
    """Unit common normal of every rolling contact, in disk k's paper frame, ``(..., n_joints, 3)``.

    The lower face's outward normal at its contact point (pointing into disk k): ``(0, sin b, cos b)`` with ``b``
    the angle from disk k's axis; for two equal circles ``b = phi/2`` (the bisector of the disk axes).
    """
    m = manipulator
    phi = np.asarray(joint_angles, float)
    n = np.zeros(phi.shape + (3,))
    for k, js in enumerate(m.joint_shapes):
        pk = phi[..., k]
        if js.equal_circles:
            b = pk / 2
        else:
            sg = np.where(pk < 0, -1.0, 1.0)
            safe = np.where(np.isfinite(pk), pk, 0.0)
            yL = js.contact(safe)[0]
            face = js.lower
            h1 = face.eval(np.minimum(yL, face.half_width))[1]
            beta = np.arctan(h1)
            # lower-frame normal (-sg sin beta, cos beta), turned into disk k's frame by R(-phi): angle phi - sg beta
            b = np.where(np.isfinite(pk), pk - sg * beta, np.nan)
        n[..., k, 1] = np.sin(b)
        n[..., k, 2] = np.cos(b)
    return n


def contact_feasibility(manipulator, contact_forces, joint_angles):
    """Normal, in-plane tangential and required friction of every rolling contact, ``(..., n_joints)`` each.

    ``normal = f . n`` N (positive: compression), ``tangential = f . (x cross n)`` N (in the plane normal to the
    rolling axis ``x``; the axial part is ``contact_forces[..., 0]``), ``friction = |tangential| / normal``
    where ``normal > 0``, ``inf`` where the contact would be in tension, NaN where the force is NaN.
    """
    f = np.asarray(contact_forces, float)
    nrm = contact_normals(manipulator, joint_angles)
    normal = f[..., 1] * nrm[..., 1] + f[..., 2] * nrm[..., 2]
    tangential = -f[..., 1] * nrm[..., 2] + f[..., 2] * nrm[..., 1]
    return normal, tangential, required_friction(normal, tangential)


def required_friction(normal, tangential):
    """``|tangential| / normal`` where ``normal > 0``, ``inf`` where not, NaN where either is NaN, ``(...)``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        friction = np.where(normal > 0, np.abs(tangential) / normal, np.inf)
    return np.where(np.isnan(normal) | np.isnan(tangential), np.nan, friction)
