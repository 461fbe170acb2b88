"""Mutation survivors of ``vnlkit._loaded`` (scripts/mutation): the loaded solver's options, flags and limits.

Expected values: the numpy Newton continuation and the compiled one (``_kernels_loaded``) are two
implementations of one algorithm, so they must agree on every row's angles, iteration count and flags for
every option (docs/model.md, "Loads"); converged states are checked against finite differences of a
potential built from kinematics alone (``test_loads.potential``); flags follow docs/conventions.md; the
reasons are the module's own sentences.
"""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit import Loads, Status
from vnlkit import _loaded
from vnlkit._loads import loaded_contacts, stability

from conftest import forbidden
from test_loads import fd_gradient, potential

LOADS = Loads(gravity=(0.0, 0.0, -9.81), tip_force=(0.02, 0.01, -0.01))


def _batch(m, rows=6, seed=0):
    return np.random.default_rng(seed).uniform(0.2, 3.0, (rows, m.n_tendons))


@pytest.mark.parametrize("options", [{}, {"ramp_steps": 4}, {"tol": 1e-9, "max_iter": 6}, {"max_jump": 0.05},
                                     {"min_step": 0.25, "ramp_steps": 2}])
def test_numpy_and_compiled_continuations_agree_for_every_option(options):
    m = vnlkit.load("paper-6")
    T = _batch(m)
    a = vnlkit.solve(m, T, loads=LOADS, kernel="numpy", **options)
    b = vnlkit.solve(m, T, loads=LOADS, **options)
    assert a.status.tolist() == b.status.tolist() == [0] * 6
    np.testing.assert_array_equal(a.iterations, b.iterations)
    np.testing.assert_allclose(a.joint_angles, b.joint_angles, rtol=0, atol=1e-10)
    tol = options.get("tol", 1e-12)
    assert (a.residual < tol).all() and (b.residual < tol).all() and a.converged.all()
    # a stationary point of the potential (finite differences, h = 1e-6: to ~1e-9 N m)
    for r in (0, 3):
        g = fd_gradient(lambda x: potential(m, T[r], x, LOADS), a.joint_angles[r])
        assert np.abs(g).max() < 1e-8 + 10 * tol


def test_options_change_the_search_not_the_answer():
    m = vnlkit.load("paper-6")
    T = _batch(m, 3, 1)
    base = vnlkit.solve(m, T, loads=LOADS, kernel="numpy")
    ramped = vnlkit.solve(m, T, loads=LOADS, kernel="numpy", ramp_steps=5)
    assert (ramped.iterations > base.iterations).all()  # five load steps, each at least one Newton iteration
    assert (ramped.iterations >= 5).all()
    np.testing.assert_allclose(ramped.joint_angles, base.joint_angles, rtol=0, atol=1e-11)
    loose = vnlkit.solve(m, T, loads=LOADS, kernel="numpy", tol=1e-4)
    assert (loose.iterations < base.iterations).all() and (loose.residual < 1e-4).all()
    assert (loose.residual > 1e-14).any()


def test_flagged_rows_keep_the_solvers_record_and_nan_elsewhere():
    m = vnlkit.load("paper-6")
    T = _batch(m, 4, 2)
    T[1, 0] = -1.0
    T[3, 2] = np.nan
    for kernel in ("auto", "numpy"):
        res = vnlkit.solve(m, T, loads=LOADS, kernel=kernel)
        assert res.method == "loaded" and res.loads == LOADS
        assert res.status.tolist() == [0, Status.NEGATIVE_TENSION, 0, Status.NONFINITE_TENSION]
        assert res.converged.tolist() == [True, False, True, False]
        assert res.iterations[[1, 3]].tolist() == [0, 0] and (res.iterations[[0, 2]] > 0).all()
        assert np.isnan(res.residual[[1, 3]]).all() and (res.residual[[0, 2]] < 1e-12).all()
        assert res.reason.tolist() == [""] * 4
        assert np.isnan(res.joint_angles[[1, 3]]).all() and np.isnan(res.contact_forces[[1, 3]]).all()
        np.testing.assert_array_equal(res.input_tensions, T)
        good = vnlkit.solve(m, T[[0, 2]], loads=LOADS, kernel=kernel)
        np.testing.assert_allclose(res.joint_angles[[0, 2]], good.joint_angles, rtol=0, atol=1e-13)
        # the loaded contact loads at the returned angles
        f, M = loaded_contacts(m, T[[0, 2]], good.joint_angles, LOADS)
        np.testing.assert_allclose(res.contact_forces[[0, 2]], f, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(res.contact_moments[[0, 2]], M, rtol=1e-12, atol=1e-15)
        st, ev = stability(m, T[[0, 2]], good.joint_angles, LOADS)
        np.testing.assert_allclose(res.min_eigenvalue[[0, 2]], ev, rtol=1e-10)
        assert res.stable[[0, 2]].all() and not res.stable[[1, 3]].any()


def test_a_single_row_carries_scalars_and_an_empty_reason():
    m = vnlkit.load("paper-1")
    for kernel in ("auto", "numpy"):
        res = vnlkit.solve(m, [1.0, 2.0], loads=LOADS, kernel=kernel)
        assert res.reason == "" and res.status.shape == () and bool(res.converged)
        assert res.joint_angles.shape == (9,) and res.tip_pose.shape == (4, 4)
        assert int(res.iterations) > 0 and float(res.residual) < 1e-12


MOMENT = Loads(tip_moment=(1.0, 0.0, 0.0))  # 1 N m about paper-1's rolling axis: 100x what its tendons hold
REASON_HEAD = ("no stable equilibrium found: the continuation held the stable branch to {lam} of the load; a "
               "trust-region descent of the potential at the full load, from there and from the load-free state, ")
REASON = REASON_HEAD + ("ran past |phi| = 360 deg (the loads do more work than the tendons can store); the load exceeds "
                        "what the tendons can hold: at the last state tried its moment about joint 1 is 1 N m, the "
                        "tendons crossing it make at most {cap} N m at any angle")


def test_an_impossible_load_gives_the_whole_reason_on_both_kernels():
    m = vnlkit.load("paper-1")
    T = np.array([[1.0, 1.0]])
    r = m.curve_radii[0]
    psi = np.arcsin(m.lateral_offsets[:, 0] / r)
    cap = r * abs(np.sum(T[0] * np.exp(1j * psi)))  # the tendon moment's amplitude (docs/model.md)
    out = []
    for kernel in ("auto", "numpy"):
        res = vnlkit.solve(m, T, loads=MOMENT, kernel=kernel)
        assert res.status.tolist() == [Status.NOT_CONVERGED] and not res.converged[0]
        assert np.isnan(res.joint_angles).all() and np.isnan(res.tip_pose).all()
        reason = res.reason[0]
        lam = reason.split("stable branch to ")[1].split(" of the load")[0]
        assert lam.endswith("%") and 0 < float(lam[:-1]) < 5  # 1 % of 1 N m is what the tendons hold
        assert reason == REASON.format(lam=lam, cap=f"{cap:.3g}")
        out.append(res)
        with pytest.raises(vnlkit.SolveError) as info:
            vnlkit.solve(m, T[0], loads=MOMENT, kernel=kernel)
        assert str(info.value) == "the loaded solve did not converge: " + reason
    np.testing.assert_array_equal(out[0].iterations, out[1].iterations)


def test_descent_limits():
    """_descend's documented limits: ``max_iter``, the ``bound`` on |phi| and the iteration count per row."""
    m = vnlkit.load("paper-1")
    T = np.array([[1.0, 1.0], [1.0, 1.0]])
    one = np.ones(2)
    far = np.zeros((2, 9))
    loads = Loads(tip_force=(0.0, 0.05, 0.0))
    x, conv, its, res, left = _loaded._descend(m, T, far, loads, one, 1e-12)
    assert conv.all() and (res < 1e-12).all() and not left.any() and (its > 2).all()
    np.testing.assert_allclose(x[0], vnlkit.solve(m, T[0], loads=loads).joint_angles, rtol=0, atol=1e-9)
    x2, conv2, its2, _, _ = _loaded._descend(m, T, far, loads, one, 1e-12, max_iter=2)
    assert not conv2.any() and (its2 == 2).all()
    # a step never leaves |phi| <= bound: under the impossible moment the rows stop at the bound, flagged
    x3, conv3, _, _, left3 = _loaded._descend(m, T, far, MOMENT, one, 1e-12, bound=0.5)
    assert left3.all() and not conv3.any() and (np.abs(x3) <= 0.5).all()
    # at scale 0 the loads vanish: the load-free closed form, found from straight
    x4, conv4, _, _, _ = _loaded._descend(m, T, far, MOMENT, np.zeros(2), 1e-12)
    assert conv4.all()
    np.testing.assert_allclose(x4[0], vnlkit.solve(m, T[0]).joint_angles, rtol=0, atol=1e-9)


def test_kernel_numpy_runs_no_compiled_code_anywhere_in_the_loaded_solver(monkeypatch):
    """``kernel="numpy"`` is the reference path: the continuation, Newton, the snap-through descent and the
    no-equilibrium diagnosis all stay in numpy (each compiled entry point is replaced by one that fails), and
    the answers are those of the compiled path (checked elsewhere to 1e-12)."""
    from vnlkit import _kernels, _kernels_loaded

    from test_loads_robust import FOLD, _case

    cases = [_case(FOLD), (vnlkit.load("paper-1"), np.array([1.0, 1.0]), MOMENT),
             (vnlkit.load("paper-6"), _batch(vnlkit.load("paper-6"), rows=3)[0], LOADS)]
    ref = [vnlkit.solve(m, np.stack([T, T]), loads=loads) for m, T, loads in cases]  # compiled
    for owner, name in ((_kernels, "closed_form_batch"), (_kernels_loaded, "loaded_terms"),
                        (_kernels_loaded, "continuation")):
        monkeypatch.setattr(owner, name, forbidden(f"{name} on the numpy path"))
    for (m, T, loads), r in zip(cases, ref):
        res = vnlkit.solve(m, np.stack([T, T]), loads=loads, kernel="numpy")
        assert res.status.tolist() == r.status.tolist()
        np.testing.assert_allclose(res.joint_angles, r.joint_angles, rtol=0, atol=1e-10, equal_nan=True)


def test_the_compiled_result_is_the_equilibrium_the_general_path_builds(monkeypatch):
    """``solve_loaded_compiled``: its guard hands shapes it cannot take to the general path (None, None), names
    text input, and builds the result field for field as the general path does (status int8, converged bool,
    reason ``""`` -- a str for one row, an object array for a batch -- and the tip pose from the kernel's pass)."""
    from vnlkit import _kinematics

    m = vnlkit.load("paper-6")
    T = _batch(m, rows=3)
    assert _loaded.solve_loaded_compiled(m, T[:, :5], LOADS) == (None, None)  # 5 tensions for 8 tendons
    assert _loaded.solve_loaded_compiled(m, np.float64(1.0), LOADS) == (None, None)
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `tensions` to be real numbers, got str 'abc'$"):
        _loaded.solve_loaded_compiled(m, "abc", LOADS)
    for rows in (T, T[0]):
        res, continued = _loaded.solve_loaded_compiled(m, rows, LOADS)
        ref = vnlkit.solve(m, rows, loads=LOADS, kernel="numpy")
        assert res is not None and continued is not None
        assert res.status.dtype == np.int8 and res.status.shape == rows.shape[:-1] and not res.status.any()
        assert res.converged.dtype == bool and res.converged.all()
        if rows.ndim == 1:
            assert type(res.reason) is str and res.reason == ""
        else:
            assert res.reason.dtype == object and res.reason.tolist() == ["", "", ""]
        with monkeypatch.context() as mp:
            mp.setattr(_kinematics, "tip_pose", forbidden("the tip pose's recomputation"))
            pose = res.tip_pose
        np.testing.assert_allclose(pose, ref.tip_pose, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res.joint_angles, ref.joint_angles, rtol=0, atol=1e-10)


def test_an_unreachable_tolerance_gives_the_plain_reason_on_both_kernels():
    """max|G| < 1e-30 N m is below round-off: every row ends NOT_CONVERGED next to the (stable) equilibrium, whose
    reason is the plain "stopped at" sentence with its residual, and no over-capacity clause (0.01 N is far inside
    what 1 N tendons hold)."""
    m = vnlkit.load("paper-1")
    load = Loads(tip_force=(0.0, 0.01, 0.0))
    head = REASON_HEAD.format(lam="0.0%") + "stopped at max|G| = "
    for kernel in ("auto", "numpy"):
        res = vnlkit.solve(m, [[1.0, 1.0]], loads=load, tol=1e-30, kernel=kernel)
        assert res.status.tolist() == [Status.NOT_CONVERGED]
        reason = res.reason[0]
        assert reason.startswith(head) and reason.endswith(" N m"), reason
        assert 0 < float(reason[len(head):-len(" N m")]) < 1e-12  # the round-off floor of the balance


# --- the descent, step by step -------------------------------------------------------------------------------
# docs/model.md ("The descent, exactly") states every constant of _loaded._descend; this is that algorithm
# written again for one row with scalars, and _descend (vectorised over rows) must evaluate G at the same
# points in the same order, row by row, and stop at the same iteration with the same flags.  (The sums are
# taken in _descend's order, so that round-off cannot split the two where it decides, at a minimum.)

def _reference_descend(m, T, phi0, loads, scale, tol, *, max_iter=150, stall=40, max_step=0.5, bound=2 * np.pi,
                       kernel="auto"):
    from vnlkit._loads import _residual
    visited = []

    def at(x):
        visited.append(x.copy())
        G, K = _residual(m, T[None], x[None], loads, np.array([scale]), kernel=kernel)
        return G[0], K[0]

    phi = np.array(phi0, float)
    G, K = at(phi)
    tendon = (np.abs(T) @ m.crossing) * max(m.disk_radii)  # the tendons' moment scale per joint
    s = tendon + np.abs(G) + np.abs(np.diag(K))
    mu, best, since, iters, dead, left = 0.0, np.inf, 0, 0, False, False
    for it in range(max_iter + 1):
        res = np.abs(G).max()
        Ks = (K + K.T) / 2
        D = np.abs(np.diag(Ks)) + 1e-6 * tendon
        d = 1 / np.sqrt(np.maximum(D, 1e-300))
        w, V = np.linalg.eigh(d[:, None] * Ks * d[None, :])
        conv = res < tol and w[0] > 0 and np.linalg.eigvalsh(Ks)[0] > 0
        since = 0 if res < best else since + 1
        best = min(best, res)
        dead = dead or since > stall
        if conv or dead or not np.isfinite(res) or it == max_iter:
            break
        mue = max(mu, 0.0 if w[0] > 1e-9 else 1e-3 - w[0])
        p = -np.linalg.solve(K + mue * np.diag(D), G)
        if res < tol and w[0] <= 0:  # a saddle: a tenth of a radian down the most negative curvature
            v = V[:, 0] * d
            v = v / np.abs(v).max()
            p = 0.1 * (-1.0 if np.sum(G * v) > 0 else 1.0) * v
        p = p * min(1.0, max_step / max(np.abs(p).max(), 1e-300))
        pred = -(np.sum(G * p) + 0.5 * np.einsum("ra,rab,rb->r", p[None], Ks[None], p[None])[0])
        Gm, _ = at(phi + p / 2)
        G1, K1 = at(phi + p)
        ared = -np.sum((G + 4 * Gm + G1) * p) / 6  # Simpson's rule for the work of G along the step
        res1 = np.abs(G1).max()
        ratio = ared / pred if pred > 0 else -np.inf
        tiny = abs(pred) <= 1e-13 * np.sum(np.abs(p) * s)
        inside = np.abs(phi + p).max() <= bound
        accept = np.isfinite(res1) and inside and np.isfinite(ared) and (ratio > 0.1 or (tiny and res1 < res))
        if not inside:
            left = dead = True
        mu = (mue / 4 if ratio > 0.75 else mue) if accept else max(4 * mue, 1e-6)
        mu = 0.0 if mu < 1e-12 else mu
        if accept:
            phi, G, K = phi + p, G1, K1
        elif np.abs(p).max() < 1e-15:
            dead = True
        iters += 1
    return phi, conv, iters, res, left, visited


def _traced_descend(monkeypatch, m, T, phi0, loads, scale, tol, **kw):
    """_descend on the rows of T, with every point it evaluates G at, per row (rows told apart by T); G is
    ``vnlkit._loads._residual``, whatever it is when called (the reference reads the same)."""
    from vnlkit import _loads as loads_module
    visited = [[] for _ in T]

    def residual(manipulator, Ts, phi, ld, sc, **k):
        for t, x in zip(Ts, phi):
            visited[next(i for i in range(len(T)) if np.array_equal(T[i], t))].append(x.copy())
        return loads_module._residual(manipulator, Ts, phi, ld, sc, **k)

    with monkeypatch.context() as mp:
        mp.setattr(_loaded, "_residual", residual)
        out = _loaded._descend(m, T, phi0, loads, scale, tol, **kw)
    return out, visited


def _fold_case():
    from test_loads_robust import FOLD, _case
    return _case(FOLD)


def _fold_rows():
    # the fold's full load from straight, from the load-free state and at 80 % of the load: long descents
    # with rejected steps, growing and shrinking mu
    m, T, loads = _fold_case()
    return m, np.array([T, 1.02 * T, 0.97 * T]), np.zeros((3, m.n_joints)), loads, np.array([1.0, 1.0, 0.8]), {}


def _fold_edge():
    # from the stable state 6e-4 of the load short of the fold, where the scaled K_s's smallest eigenvalue is
    # 4e-4 (below the 1e-3 floor of the shift), at 5e-6 more load
    m, T, loads = _fold_case()
    lam = 0.7630779296875  # (bisected: the stable branch ends between 0.76308 and 0.76367)
    short = Loads(tip_force=tuple(lam * np.array(loads.tip_force)))
    phi = _loaded.solve_loaded(m, T[None], np.zeros(1, int), short, kernel="numpy", max_snaps=0).joint_angles
    return m, T[None], phi, loads, np.array([0.7630829296875]), {}


def _fold_max_iter():
    # steps of at most 1e-3 rad: the default limit of 150 iterations stops the rows
    m, T, loads = _fold_case()
    return m, T[None], np.zeros((1, m.n_joints)), loads, np.ones(1), {"max_step": 1e-3, "stall": 1000}


def _slack_rows():
    # joints held by nanonewtons next to joints held by newtons (the 1e-6 * tendon regularisation matters)
    from test_loads_robust import SLACK, _case
    m, T, loads = _case(SLACK)
    return m, np.array([T, 1.5 * T]), np.zeros((2, m.n_joints)), loads, np.array([1.0, 0.5]), {}


DESCENTS = {
    "fold": _fold_rows,
    "fold-edge": _fold_edge,
    "slack": _slack_rows,
    "max-iter": _fold_max_iter,
    # paper-1 straight under a 50 N push: G = 0 with K indefinite, so the saddle step; 1e-14 rad to either side
    # of it (max|G| < tol, G not 0: the step's sign makes it descend); and rows off the saddle
    "saddle": lambda: (vnlkit.load("paper-1"), np.array([[1.0, 1.0], [1.2, 1.2], [0.9, 0.9], [1.5, 0.7], [0.8, 1.2]]),
                       np.vstack([np.zeros(9), np.full(9, 1e-14), np.full(9, -1e-14), np.zeros(9), np.full(9, 0.02)]),
                       Loads(tip_force=(0.0, 0.0, -50.0)), np.array([1.0, 1.0, 1.0, 1.0, 0.6]), {}),
    # 1e-14 rad off the saddle where the signs of G.v and of sum(G / v) differ (found by a random search)
    "saddle-sign": lambda: (vnlkit.load("paper-1"), np.array([[1.0, 1.0]]), np.array([[
                              6.31129089144547e-15, -2.9421922615303466e-16, 4.1262735520499435e-15,
                              -2.9228291261987143e-15, -6.349973825890231e-15, -9.067313510678132e-16,
                              -4.996130276595701e-17, -7.058554945166199e-15, 4.26595455110165e-15]]),
                            Loads(tip_force=(0.0, 0.0, -50.0)), np.ones(1), {}),
    # a 0.05 N push: one negative eigenvalue only
    "saddle-one": lambda: (vnlkit.load("paper-1"), np.array([[1.0, 1.0], [1.1, 1.1]]), np.zeros((2, 9)),
                           Loads(tip_force=(0.0, 0.0, -0.05)), np.ones(2), {}),
    # a world-fixed moment on paper-6, whose joints turn about different axes (K not symmetric)
    "moment-spatial": lambda: (vnlkit.load("paper-6"), np.vstack([np.ones(8), np.linspace(0.5, 2.0, 8)]),
                               np.zeros((2, 9)), Loads(tip_moment=(0.005, 0.01, 0.0)), np.ones(2), {}),
    # a world-fixed moment (K not symmetric) that the tendons can hold, from straight and from bent states
    "moment": lambda: (vnlkit.load("paper-1"), np.array([[1.0, 1.0], [2.0, 0.5], [0.4, 2.2]]),
                       np.vstack([np.zeros(9), np.full(9, 0.3), np.full(9, -0.2)]),
                       Loads(tip_moment=(0.004, -0.002, 0.001), gravity=(0.0, 0.0, -9.81)),
                       np.array([1.0, 0.7, 1.0]), {}),
    # an unreachable tolerance: round-off decides (the `tiny` rule: steps kept for a lower max|G| alone), until
    # a step below 1e-15 rad is rejected or max|G| has not reached a new low in `stall` iterations
    # (the last row, at 0.01 N, bends far: still descending while the others are at round-off)
    "roundoff": lambda: (vnlkit.load("paper-1"), np.array([[1.0, 1.0], [2.0, 3.0], [1.142, 1.443], [0.689, 2.861],
                                                           [1.784, 0.374], [0.01, 0.01]]),
                         np.zeros((6, 9)), Loads(tip_force=(0.0, 0.05, 0.0)), np.ones(6), {"tol": 1e-30}),
    "roundoff-gravity": lambda: (vnlkit.load("paper-1"), np.array([[1.61, 2.948], [1.761, 1.048], [1.955, 2.777]]),
                                 np.zeros((3, 9)), Loads(tip_force=(0.01, 0.03, -0.02), gravity=(0, 0, -9.81)),
                                 np.ones(3), {"tol": 1e-30}),
    # from a far, bent start under heavy gravity (|G| at the start is part of the round-off scale s; a random draw)
    "roundoff-far": lambda: (vnlkit.load("paper-1"), np.array([[0.2262061128826501, 0.7726321585640922]]),
                             np.array([[0.3783904732361445, -1.0691356706599346, -0.17060717614590937,
                                        0.858854365871196, 1.1840933810584362, 0.777684462373589,
                                        -1.3937753877552188, -0.4217637706986699, -1.0108295027354133]]),
                             Loads(gravity=(-17.248470171631805, 21.106352799927343, 47.381179562796646),
                                   tip_force=(0.2106053221391488, -0.3730759987953547, 0.14856575481871925)),
                             np.ones(1), {"tol": 1e-30}),
    # leaving a saddle with short steps: max|G| grows from 0, so the stall limit stops the rows
    "stall": lambda: (vnlkit.load("paper-1"), np.array([[1.0, 1.0], [1.2, 0.9]]), np.zeros((2, 9)),
                      Loads(tip_force=(0.0, 0.0, -50.0)), np.ones(2), {"stall": 3, "max_step": 0.05}),
    # an impossible moment: the rows run to the bound and stop there, flagged
    # (and a row whose 400 N tendons hold it)
    "bound": lambda: (vnlkit.load("paper-1"), np.array([[1.0, 1.0], [0.5, 2.0], [400.0, 400.0]]), np.zeros((3, 9)),
                      Loads(tip_moment=(1.0, 0.0, 0.0)), np.ones(3), {"bound": 1.5}),
    # and the same with a short stall and iteration limit
    "limits": lambda: (vnlkit.load("paper-1"), np.array([[1.0, 1.0], [0.5, 2.0]]), np.zeros((2, 9)),
                       Loads(tip_moment=(0.004, -0.002, 0.001)), np.ones(2), {"max_iter": 7, "max_step": 0.05}),
}


@pytest.mark.parametrize("case", sorted(DESCENTS))
def test_descent_visits_the_points_the_documented_algorithm_visits(case, monkeypatch):
    m, T, phi0, loads, scale, kw = DESCENTS[case]()
    tol = kw.pop("tol", 1e-12)
    (x, conv, its, res, left), visited = _traced_descend(monkeypatch, m, T, phi0, loads, scale, tol, **kw)
    assert x.shape == phi0.shape and its.dtype == np.int64
    for i in range(T.shape[0]):
        rx, rconv, rits, rres, rleft, rvisited = _reference_descend(m, T[i], phi0[i], loads, scale[i], tol, **kw)
        assert (bool(conv[i]), int(its[i]), bool(left[i])) == (rconv, rits, rleft), (case, i)
        assert len(visited[i]) == len(rvisited) == 1 + 2 * rits, (case, i)
        np.testing.assert_allclose(np.array(visited[i]), np.array(rvisited), rtol=0, atol=1e-12)
        np.testing.assert_allclose(x[i], rx, rtol=0, atol=1e-12)
        assert res[i] == pytest.approx(rres, rel=1e-9, abs=1e-13)  # (at a minimum, round-off of G: ~1e-15 N m)


# --- the snap-through and the last resort, call by call ------------------------------------------------------

def _record(monkeypatch):
    """Every Newton run, descent and compiled continuation solve_loaded makes: (kind, load scales of the rows
    it works on, start angles, iterations per row, converged per row)."""
    from vnlkit import _kernels_loaded
    calls = []
    newton, descend, continuation = _loaded._newton, _loaded._descend, _kernels_loaded.continuation

    def n(m, T, phi0, loads, scale, active, *a, **k):
        out = newton(m, T, phi0, loads, scale, active, *a, **k)
        calls.append(("newton", scale[active], phi0[active], out[2][active], out[1][active]))
        return out

    def d(m, T, phi0, loads, scale, tol, **k):
        out = descend(m, T, phi0, loads, scale, tol, **k)
        calls.append(("descend", np.asarray(scale), phi0, out[2], out[1], out))
        return out

    def c(m, T, phi0, *a, **k):
        out = continuation(m, T, phi0, *a, **k)
        calls.append(("compiled", out[1], phi0, out[4], out[5] == 0, out[6]))  # (+ its residuals)
        return out

    monkeypatch.setattr(_loaded, "_newton", n)
    monkeypatch.setattr(_loaded, "_descend", d)
    monkeypatch.setattr(_kernels_loaded, "continuation", c)
    return calls


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
@pytest.mark.parametrize("max_snaps", [8, 0])
def test_the_iteration_count_is_every_newton_and_descent_iteration(kernel, max_snaps, monkeypatch):
    m, T, loads = _fold_case()
    calls = _record(monkeypatch)
    res = _loaded.solve_loaded(m, T[None], np.zeros(1, int), loads, kernel=kernel, max_snaps=max_snaps)
    assert res.converged.tolist() == [True] and res.iterations.dtype == np.int64
    assert int(res.iterations[0]) == sum(int(np.sum(c[3])) for c in calls)
    kinds = [c[0] for c in calls]
    assert ("compiled" in kinds) == (kernel == "auto") and ("newton" in kinds) == (kernel == "numpy" or max_snaps > 0)


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_a_fold_snaps_through_at_the_failed_load_step_and_the_continuation_resumes(kernel, monkeypatch):
    """docs/model.md ("Loads"): at the fold the descent runs at the load step that failed, from the last stable
    state; the continuation resumes from the state it finds with a load step of 4 ``min_step``; no last resort."""
    m, T, loads = _fold_case()
    calls = _record(monkeypatch)
    res = _loaded.solve_loaded(m, T[None], np.zeros(1, int), loads, kernel=kernel)
    snaps = [i for i, c in enumerate(calls) if c[0] == "descend"]
    assert len(snaps) == 1 and bool(calls[snaps[0]][4][0]), "one snap, which finds a stable state"
    i = snaps[0]
    lam = float(calls[i][1][0])
    assert 0.76 < lam < 0.77  # the fold (tests/test_loads_robust.py)
    if kernel == "numpy":
        assert lam == float(calls[i - 1][1][0])  # the step that failed (Newton jumped off the branch from there)
        # from the last stable state: the start of the failed Newton run
        np.testing.assert_array_equal(calls[i][2], calls[i - 1][2])
    rest = calls[i + 1:]
    assert rest and all(c[0] == "newton" for c in rest) and all(c[4].all() for c in rest)
    assert float(rest[0][1][0]) == pytest.approx(lam + 4 / 1024, abs=1e-15)
    assert float(rest[-1][1][0]) == 1.0 and bool(res.converged[0]) and int(res.status[0]) == 0


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_without_snaps_the_last_resort_descends_at_the_full_load_from_both_states(kernel, monkeypatch):
    m, T, loads = _fold_case()
    calls = _record(monkeypatch)
    res = _loaded.solve_loaded(m, T[None], np.zeros(1, int), loads, kernel=kernel, max_snaps=0)
    desc = [c for c in calls if c[0] == "descend"]
    assert len(desc) == 2 and [float(c[1][0]) for c in desc] == [1.0, 1.0]
    np.testing.assert_allclose(desc[1][2][0], vnlkit.solve(m, T).joint_angles, rtol=0, atol=1e-14)  # load-free
    assert not np.allclose(desc[0][2][0], desc[1][2][0])  # the first from the last continuation state
    assert all(bool(c[4][0]) for c in desc)  # both find a stable state: the first one's is the answer
    first = _loaded._descend(m, T[None], desc[0][2], loads, np.ones(1), 1e-12)[0][0]
    assert bool(res.converged[0]) and int(res.status[0]) == 0 and bool(res.stable[0])
    np.testing.assert_allclose(res.joint_angles[0], first, rtol=0, atol=1e-13)
    np.testing.assert_array_less(res.residual, 1e-12)


def test_the_general_path_takes_the_compiled_continuation_once_and_keeps_its_residuals(monkeypatch):
    """A batch with a flagged row goes the general path; its good rows still get the compiled continuation (run
    once), whose residuals are the result's: no numpy Newton, no residual evaluated again."""
    m = vnlkit.load("paper-6")
    T = _batch(m, 3, 4)
    T[1, 0] = -1.0
    calls = _record(monkeypatch)
    monkeypatch.setattr(_loaded, "_residual", forbidden("a numpy residual"))
    res = vnlkit.solve(m, T, loads=LOADS)
    assert [c[0] for c in calls] == ["compiled"] and calls[0][2].shape == (2, m.n_joints)
    assert res.status.tolist() == [0, Status.NEGATIVE_TENSION, 0]
    np.testing.assert_array_equal(res.residual[[0, 2]], calls[0][5])
    # a fold: the compiled pass stops there and hands its continuation over, which is not run again
    mf, Tf, loads = _fold_case()
    monkeypatch.undo()
    calls = _record(monkeypatch)
    res = vnlkit.solve(mf, Tf, loads=loads)
    assert [c[0] for c in calls][:2] == ["compiled", "descend"] and [c[0] for c in calls].count("compiled") == 1
    assert bool(res.converged)


def test_the_reason_keeps_its_shape_on_the_general_path():
    m = vnlkit.load("paper-1")
    one = vnlkit.solve(m, [1.0, 2.0], loads=LOADS, kernel="numpy")
    assert type(one.reason) is str and one.reason == ""
    T = np.array([[[1.0, 2.0], [-1.0, 1.0]], [[0.5, 0.5], [2.0, 1.0]]])
    for kernel in ("auto", "numpy"):
        res = vnlkit.solve(m, T, loads=LOADS, kernel=kernel)
        assert res.reason.shape == (2, 2) and res.reason.tolist() == [["", ""], ["", ""]]
        assert res.status.shape == (2, 2) and res.status[0, 1] == Status.NEGATIVE_TENSION


def test_the_compiled_pass_fills_in_the_tip_pose(monkeypatch):
    """solve_loaded_compiled's result carries the kernel's tip pose (not computed again when read)."""
    m = vnlkit.load("paper-6")
    T = _batch(m, 3, 5)
    ref = vnlkit.solve(m, T, loads=LOADS, kernel="numpy").tip_pose
    out, _ = _loaded.solve_loaded_compiled(m, T, LOADS)
    assert "tip_pose" in vars(out)
    np.testing.assert_allclose(out.tip_pose, ref, rtol=0, atol=1e-13)


def test_the_reason_names_an_unstable_equilibrium_next_to_the_state_and_the_overloaded_joint():
    """_no_equilibrium_reasons on states chosen for each clause: straight paper-1 under a 50 N push is an
    equilibrium (G = 0) that is not stable; paper-6's distal joints are crossed by half its tendons, so a tip
    moment overloads joint 8 (the largest excess) while joint 1 holds."""
    from vnlkit._loads import tendon_capacity, generalized_forces
    head = REASON_HEAD
    p1 = vnlkit.load("paper-1")
    push = Loads(tip_force=(0.0, 0.0, -50.0))
    T = np.array([[1.0, 1.0], [0.0, 0.0]])  # (no tendon tension and no load moment: nothing is exceeded)
    got = _loaded._no_equilibrium_reasons(p1, T, push, np.array([0.5, 0.25]), np.zeros((2, 9)),
                                          np.array([2e-3, 3e-4]), np.zeros(2, bool), 1e-12)
    for i, (lam, res) in enumerate([("50.0%", "0.002"), ("25.0%", "0.0003")]):
        _, ev = stability(p1, T[i], np.zeros(9), push)
        assert ev < 0
        assert got[i] == head.format(lam=lam) + (
            f"stopped at max|G| = {res} N m, next to an equilibrium that is not stable (smallest eigenvalue of "
            f"K's symmetric part {float(ev):.3g} N m/rad)")
    # an unstable equilibrium of paper-6 under a push and a world-fixed moment, whose K is not symmetric: the
    # eigenvalue named is that of K's symmetric part (scipy's root finder gives the state)
    import scipy.optimize
    from vnlkit._loads import _residual
    m6 = vnlkit.load("paper-6")
    T1 = np.ones((1, m6.n_tendons))
    twist = Loads(tip_force=(0.0, 0.0, -2.0), tip_moment=(0.02, 0.01, 0.0))
    x = scipy.optimize.root(lambda y: _residual(m6, T1, y[None], twist, np.ones(1))[0][0], np.zeros(9), tol=1e-14).x
    G, K = _residual(m6, T1, x[None], twist, np.ones(1))
    assert np.abs(G).max() < 1e-15 and np.abs(K[0] - K[0].T).max() > 0.01 * np.abs(K).max()  # the premise
    ev = float(np.linalg.eigvalsh(0.5 * (K[0] + K[0].T))[0])
    assert ev < 0 and f"{ev:.3g}" != f"{np.linalg.eigvalsh(K[0])[0]:.3g}"
    got = _loaded._no_equilibrium_reasons(m6, T1, twist, np.array([0.5]), x[None], np.array([2e-3]),
                                          np.zeros(1, bool), 1e-12)
    assert got == [head.format(lam="50.0%") + (
        f"stopped at max|G| = 0.002 N m, next to an equilibrium that is not stable (smallest eigenvalue of "
        f"K's symmetric part {ev:.3g} N m/rad)")]
    # next to a stable equilibrium (smallest eigenvalue 4.9e-3 N m/rad, below 1): the plain sentence
    near = Loads(tip_force=(0.0, 0.01, 0.0))
    x = vnlkit.solve(p1, [1.0, 1.0], loads=near).joint_angles
    assert 0 < float(stability(p1, np.array([1.0, 1.0]), x, near)[1]) < 1
    got = _loaded._no_equilibrium_reasons(p1, T[:1], near, np.array([1.0]), x[None] + 1e-4, np.array([5e-5]),
                                          np.zeros(1, bool), 1e-12)
    assert got == [head.format(lam="100.0%") + "stopped at max|G| = 5e-05 N m"]
    m = vnlkit.load("paper-6")
    T6 = np.ones((1, m.n_tendons))
    L = Loads(tip_moment=(0.0, 0.2, 0.0))
    phi = np.zeros((1, m.n_joints))
    Q = generalized_forces(m, L, phi[0], jacobian=False)[0]
    cap = tendon_capacity(m, T6[0])
    over = np.abs(Q) - cap
    assert int(np.argmax(over)) == 7 and over[0] < 0  # the premise
    got = _loaded._no_equilibrium_reasons(m, T6, L, np.array([0.3]), phi, np.array([1e-3]), np.zeros(1, bool), 1e-12)
    assert got == [head.format(lam="30.0%") + (
        f"stopped at max|G| = 0.001 N m; the load exceeds what the tendons can hold: at the last state tried its "
        f"moment about joint 8 is {abs(Q[7]):.3g} N m, the tendons crossing it make at most {cap[7]:.3g} N m at "
        f"any angle")]



# three folds on the way to the full load (benchmarks/loaded_robustness.py's draw 3694 of seed 8): 5 joints,
# two tendons at 1.6 N and 2.7 N, gravity, a tip moment and a point force at the nanonewton scale
MULTI = dict(
    m=dict(disk_lengths=[0.010206468028486203, 0.007329384276153504, 0.0085242543035885, 0.014703952268676324,
                         0.010942221264173883, 0.00343824881288941],
           disk_radii=[0.0010825818457333904, 0.0031726271376676884, 0.006484334879322298, 0.0018109552913355075,
                       0.0036615051003920885, 0.004814856147387567],
           joint_orientations=[0.7253143360037511, -0.538038553396667, -0.6378770928877091, 1.3707414151088333,
                               -0.30065264770730193],
           curve_radii=[0.039361988015323056, 0.0024338493420058217, 0.014238680458068585, 0.0036239074459878022,
                        0.01776745188989346],
           tendon_angles=[-1.3791211433050805, -2.245208137282788, 1.2880197686924184, 2.7747311397058914,
                          1.7313282864997053, -0.3645807391257314, 2.470547276340043],
           tendon_offsets=[0.0005816830443033316, 0.0003226894576512079, 0.000555183950520574, 0.0010267667982730563,
                           0.0007479702517477354, 0.00091482228146275, 0.00040122057277824414],
           tendon_end_disks=[5, 5, 2, 3, 4, 3, 4]),
    T=[4.4692937720056185e-09, 0.0, 1.630154500655678, 2.6846277091521573, 0.0, 0.0, 0.0],
    loads=Loads(gravity=(7.245472698839152e-10, 3.273669782311606e-09, 7.034828777005226e-09),
                tip_moment=(2.3046826083321008e-12, 1.660081525827888e-12, -5.604945803978944e-12),
                point_forces=[vnlkit.PointForce(disk=5, force=(6.220885880509765e-11, -4.5124187816035706e-11,
                                                               1.1407867535900564e-10),
                                                point=(0.0001408361251252786, 0.00426941310548276,
                                                       -0.0013463843344431574))]),
)


@pytest.mark.parametrize("max_snaps, snapped", [(8, 3), (3, 3), (2, 2), (1, 1)])
def test_at_most_max_snaps_snap_throughs_then_the_last_resort(max_snaps, snapped, monkeypatch):
    m = vnlkit.Manipulator(**MULTI["m"])
    T, loads = np.array(MULTI["T"]), MULTI["loads"]
    calls = _record(monkeypatch)
    res = _loaded.solve_loaded(m, T[None], np.zeros(1, int), loads, max_snaps=max_snaps)
    scales = [float(c[1][0]) for c in calls if c[0] == "descend"]
    assert all(s < 1 for s in scales[:snapped]) and scales[snapped:] == ([] if snapped == 3 else [1.0, 1.0])
    assert bool(res.converged[0]) and float(res.residual[0]) < 1e-12
    assert int(res.iterations[0]) == sum(int(np.sum(c[3])) for c in calls)


# --- the bookkeeping around the descents, with stand-in descents ---------------------------------------------
# (_descend replaced by a stand-in that returns chosen outcomes, so that each branch of solve_loaded's
# bookkeeping is reached on purpose; the real descents are checked above)

def _stand_in(outcomes, calls):
    """A _descend that returns ``outcomes(call_index, phi0, scale)`` = (phi, conv, res, left) for each row."""
    def descend(m, T, phi0, loads, scale, tol, **k):
        i = len(calls)
        calls.append((np.asarray(scale).copy(), phi0.copy()))
        phi, conv, res, left = outcomes(i, phi0, np.asarray(scale))
        rows = phi0.shape[0]
        return (np.broadcast_to(phi, phi0.shape).copy(), np.full(rows, conv), np.full(rows, 3, np.int64),
                np.full(rows, res), np.full(rows, left))
    return descend


@pytest.mark.parametrize("better", [0, 1])
def test_the_reason_is_built_from_the_better_of_the_two_last_descents(better, monkeypatch):
    """Where both last-resort descents fail, the reason's state is the one with the lower residual, its residual
    the lower one, and it says "ran past" when either descent left the bound."""
    m = vnlkit.load("paper-1")
    states = [np.full(9, 0.1), np.full(9, -0.2)]
    res = [2e-3, 2e-3]
    res[better] = 1e-3
    left = [better == 0, better == 1]  # (the better one left the bound, the other did not)

    def outcomes(i, phi0, scale):
        if (scale < 1).all():
            return phi0, False, 1.0, False  # the snap-through fails
        k = sum(bool((c[0] == 1).all()) for c in calls[:-1])  # the first or the second last-resort descent
        return states[k], False, res[k], left[k]

    calls = []
    monkeypatch.setattr(_loaded, "_descend", _stand_in(outcomes, calls))
    seen = []
    reasons = _loaded._no_equilibrium_reasons
    monkeypatch.setattr(_loaded, "_no_equilibrium_reasons",
                        lambda *a, **k: seen.append(a) or reasons(*a, **k))
    out = _loaded.solve_loaded(m, np.array([[1.0, 1.0]]), np.zeros(1, int), MOMENT, kernel="numpy")
    assert [float(c[0][0]) for c in calls][-2:] == [1.0, 1.0] and out.status.tolist() == [Status.NOT_CONVERGED]
    _, _, _, _, phi, r, lft, _, _ = seen[0]
    np.testing.assert_array_equal(phi[0], states[better])
    assert float(r[0]) == 1e-3 and bool(lft[0])
    assert "ran past |phi| = 360 deg" in out.reason[0]


def test_a_row_snaps_at_most_max_snaps_times_by_default(monkeypatch):
    """The fold of tests/test_loads_robust.py with a stand-in snap that reports success but leaves the state at
    the fold: the continuation is stuck again after each one, and after the default ``max_snaps`` (8) snaps
    the last resort runs (twice, at the full load)."""
    m, T, loads = _fold_case()
    calls = []
    monkeypatch.setattr(_loaded, "_descend", _stand_in(lambda i, phi0, scale: (phi0[0], True, 0.0, False), calls))
    _loaded.solve_loaded(m, T[None], np.zeros(1, int), loads, kernel="numpy")
    scales = [float(c[0][0]) for c in calls]
    assert len(scales) == 10 and all(s < 1 for s in scales[:8]) and scales[8:] == [1.0, 1.0]
    assert scales[:8] == sorted(scales[:8])  # each at the load step that failed after the one before


def test_the_snap_after_the_compiled_continuation_runs_at_the_failed_step_never_past_the_full_load(monkeypatch):
    """A row the compiled continuation ends at a fold (state 1) snaps at ``lam + 2 step`` (the step that failed,
    halved since), capped at the full load: here lam = 0.999 and step = 0.01."""
    m = vnlkit.load("paper-1")
    calls = []
    monkeypatch.setattr(_loaded, "_descend", _stand_in(lambda i, phi0, scale: (phi0[0], True, 0.0, False), calls))
    phi = np.full((1, 9), 0.01)
    continued = (phi, np.array([0.999]), np.array([0.01]), np.array([True]), np.array([5]), np.array([1]),
                 np.array([np.nan]), np.tile(np.eye(4), (1, 1, 1)))
    _loaded.solve_loaded(m, np.array([[1.0, 1.0]]), np.zeros(1, int), LOADS, continued=continued)
    assert float(calls[0][0][0]) == 1.0
    np.testing.assert_array_equal(calls[0][1], phi)


def test_newton_rows_are_independent_where_the_shift_acts():
    """_newton on a batch is _newton on each row alone: each row's shift comes from its own K (docs/model.md,
    "Loads": ``mu`` just above ``-lambda_min`` of K's symmetric part, relative to the row's mean |diagonal|). Rows of
    paper-1 under a 50 N push, started off straight where K_s is indefinite, with tensions 20 times apart."""
    p1 = vnlkit.load("paper-1")
    push = Loads(tip_force=(0.0, 0.0, -50.0))
    T = np.array([[1.0, 1.0], [20.0, 20.0], [3.0, 1.0]])
    phi0 = np.vstack([np.full(9, 0.01), np.full(9, 0.01), np.full(9, -0.02)])
    assert (np.linalg.eigvalsh(_loaded._residual(p1, T, phi0, push, np.ones(3))[1])[:, 0] < 0).all()  # the premise
    x, conv, its, res, st = _loaded._newton(p1, T, phi0, push, np.ones(3), np.ones(3, bool), 1e-12, 30, 0.25)
    assert conv.all() and st.all() and (its > 10).all()
    for i in range(3):
        xi, ci, ii, ri, si = _loaded._newton(p1, T[i:i + 1], phi0[i:i + 1], push, np.ones(1), np.ones(1, bool),
                                             1e-12, 30, 0.25)
        np.testing.assert_allclose(x[i], xi[0], rtol=0, atol=1e-15)
        assert (bool(ci[0]), int(ii[0]), bool(si[0])) == (True, int(its[i]), True)


def test_the_round_off_rule_decides_a_step_its_ratio_rejects(monkeypatch):
    """The `tiny` rule of the descent on a stand-in G chosen so that the first step's ratio is negative while it
    lowers max|G|: ``G_0(phi) = g (1 - 7.5 t + 7 t^2)`` with ``t = phi_0 / p``, ``p = -g`` the step (``K = I``), so
    ``G`` is ``g``, ``-g`` and ``g/2`` at the step's start, middle and end; ``pred = g^2/2``. The rule's threshold
    ``1e-13 sum_k |p_k| s_k`` is set by each row's tensions (``s`` is the tendon scale plus ``|G|`` and ``|K_kk|``):
    above ``pred`` (the step is kept: round-off) for 1e12 N, below it (rejected) for 1e10 N, and, at g = 1e-13 with
    1e-6 N tendons, ``s`` is ``|K_00|`` (kept). The vectorised _descend and the reference must agree point by point."""
    from vnlkit import _loads as loads_module
    m = vnlkit.load("paper-1")
    T = np.array([[1e12, 1e12], [1e10, 1e10], [1e-6, 1e-6]])

    def standin(manipulator, Ts, phi, loads, scale, jacobian=True, kernel="auto"):
        g = np.where(Ts[:, 0] < 1, 1e-13, 1e-3)
        t = phi[:, 0] / -g
        G = np.zeros(phi.shape)
        G[:, 0] = g * (1 - 7.5 * t + 7 * t ** 2)
        return G, np.broadcast_to(np.eye(phi.shape[1]), phi.shape + phi.shape[1:]).copy()

    monkeypatch.setattr(loads_module, "_residual", standin)
    phi0 = np.zeros((3, 9))
    (x, conv, its, res, left), visited = _traced_descend(monkeypatch, m, T, phi0, None, np.ones(3), 1e-30, max_iter=2)
    kept = []
    for i in range(3):
        rx, rconv, rits, rres, rleft, rvisited = _reference_descend(m, T[i], phi0[i], None, 1.0, 1e-30, max_iter=2)
        assert (bool(conv[i]), int(its[i]), bool(left[i])) == (rconv, rits, rleft)
        np.testing.assert_allclose(np.array(visited[i]), np.array(rvisited), rtol=0, atol=0)
        start2 = 2 * rvisited[3] - rvisited[4]  # (a step's middle is x + p/2, its end x + p)
        kept.append(bool(np.allclose(start2, rvisited[2], rtol=0, atol=1e-3 * abs(rvisited[2][0]))))
    assert kept == [True, False, True]


@pytest.mark.parametrize("start, verdict", [(7.6, "plain"), (7.4, "not stable"), (10.0, "plain")])
def test_the_diagnosis_runs_30_newton_steps_of_at_most_a_quarter_radian(start, verdict, monkeypatch):
    """_no_equilibrium_reasons' diagnosis (plain Newton from the state: at most 30 steps of at most 0.25 rad) on a
    stand-in G whose equilibrium at phi = 0 is not stable (K = -I; the shifted step is then exactly -phi, capped):
    from 7.4 rad it arrives within 30 steps and names the unstable equilibrium, from 7.6 (31 steps) and 10 rad it
    does not (and gives the plain sentence)."""
    def standin(manipulator, Ts, phi, loads, scale, jacobian=True, kernel="auto"):
        return 1e-3 * phi, np.broadcast_to(-np.eye(phi.shape[1]), phi.shape + phi.shape[1:]).copy()

    monkeypatch.setattr(_loaded, "_residual", standin)
    m = vnlkit.load("paper-1")
    phi = np.zeros((1, 9))
    phi[0, 0] = start
    got = _loaded._no_equilibrium_reasons(m, np.ones((1, 2)), Loads(), np.array([0.5]), phi, np.array([1e-3]),
                                          np.zeros(1, bool), 1e-12)[0]
    assert got.endswith("stopped at max|G| = 0.001 N m" if verdict == "plain" else (
        "stopped at max|G| = 0.001 N m, next to an equilibrium that is not stable (smallest eigenvalue of K's "
        "symmetric part -1 N m/rad)"))


def test_after_a_snap_an_unstable_newton_result_is_refused_until_the_step_is_min_step(monkeypatch):
    """solve_loaded on a stand-in G: below half the load a stable equilibrium at phi = 0 (``G = phi``, ``K = I``);
    from half the load on only an unstable one, 1 rad away on every joint (``G = 1e-3 (phi - 1)``, ``K = -I``). The
    continuation stops short of half the load (the jump is over ``max_jump``) and snaps (a stand-in descent that
    'lands' on the unstable state, reporting success). From there the continuation keeps to the stable branch
    again: the unstable Newton result is refused at 4 and 2 ``min_step`` and taken at ``min_step`` (docs/model.md)."""
    def standin(manipulator, Ts, phi, loads, scale, jacobian=True, kernel="auto"):
        high = np.asarray(scale)[..., None] >= 0.5
        G = np.where(high, 1e-3 * (phi - 1.0), phi)
        eye = np.eye(phi.shape[-1])
        return G, np.where(high[..., None], -eye, eye) * np.ones(phi.shape[:-1] + (1, 1))

    monkeypatch.setattr(_loaded, "_residual", standin)
    monkeypatch.setattr(_loaded, "_descend", _stand_in(lambda i, phi0, scale: (np.ones(9), True, 0.0, False), []))
    calls = _record(monkeypatch)
    _loaded.solve_loaded(vnlkit.load("paper-1"), np.array([[1.0, 1.0]]), np.zeros(1, int), Loads(), kernel="numpy")
    i = next(k for k, c in enumerate(calls) if c[0] == "descend")
    lam = float(calls[i][1][0])
    assert 0.5 <= lam < 0.5 + 2 / 1024
    after = [float(c[1][0]) for c in calls[i + 1:i + 4]]
    np.testing.assert_allclose(after, [lam + 4 / 1024, lam + 2 / 1024, lam + 1 / 1024], rtol=0, atol=1e-15)


def test_newton_takes_the_plain_step_where_k_is_positive_definite_however_nearly_singular(monkeypatch):
    """_newton shifts K only where its symmetric part's smallest eigenvalue is below 1e-9 of its mean |diagonal|
    (docs/model.md, "Loads"): on a stand-in linear G = K (phi - 0.1) with K = diag(1e-9, 0.01, ..., 0.01) (smallest
    eigenvalue 1.1e-7 of the mean), the plain Newton step reaches the equilibrium in one step."""
    k = np.r_[1e-9, np.full(8, 0.01)]

    def standin(manipulator, Ts, phi, loads, scale, jacobian=True, kernel="auto"):
        return (phi - 0.1) * k, np.diag(k) * np.ones(phi.shape[:-1] + (1, 1))

    monkeypatch.setattr(_loaded, "_residual", standin)
    x, conv, its, res, st = _loaded._newton(vnlkit.load("paper-1"), np.ones((1, 2)), np.zeros((1, 9)), Loads(),
                                            np.ones(1), np.ones(1, bool), 1e-12, 30, 0.25)
    assert bool(conv[0]) and bool(st[0]) and int(its[0]) == 1
    np.testing.assert_allclose(x[0], 0.1, rtol=0, atol=1e-15)
