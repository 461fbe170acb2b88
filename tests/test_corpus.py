"""A corpus of malformed, extreme and contradictory invocations and API calls (>= 400), run in-process.

Every CLI case must end with exit 0 or 1 and sane output, or exit 2 and exactly one ``error:`` line on
stderr: never a traceback, an internal error, a Python warning, or NaN in a row marked valid.  Every
API case must raise one of vnlkit's own errors (a ``ValueError`` subclass) or return rows that are either
valid with finite numbers or flagged: never numpy's own exception, never a warning.
"""

from __future__ import annotations

import contextlib
import io
import json
import signal
import warnings

import numpy as np
import pytest

import vnlkit
from vnlkit import cli

P6 = "2.5,2,1.5,1,1,2.5,2,1.5"
BAD_NUMBERS = ["5e-324,1e-323", "1e308,1e308", "1e309,1", "a,b", "", "1", "1,2,3", "-1,1", "nan,1", "inf,1",
               "1,,2", " 1 , 2 ", "0,0", "1e-300,1e-300", "1e300,1e-300", "0x10,1", "1_0,1", "true,1", "1;2",
               "-0,1", "1e12,1e-12", "2e12,1", "1e-13,1", "9" * 400 + ",1"]
BAD_VECTORS = ["0,0,nan", "1e400,0,0", "0,0", "1e300,0,0", "0,0,-1e6", "a,b,c", "1e-320,0,0", "0,0,0,0",
               "1e10,0,0", ",,", "0,0,-9.81"]
TOML_MUTATIONS = {
    "angle_1e300": ("angle_deg = 90.0", "angle_deg = 1e300"),
    "orientation_1e300": ("orientation_deg = 0.0", "orientation_deg = 1e300"),
    "length_tiny": ("length_mm = 12.0", "length_mm = 1e-300"),
    "length_huge": ("length_mm = 12.0", "length_mm = 1e300"),
    "radius_huge": ("radius_mm = 5.0", "radius_mm = 1e300"),
    "curve_tiny": ("curve_radius_mm = 6.0", "curve_radius_mm = 1e-300"),
    "curve_huge": ("curve_radius_mm = 6.0", "curve_radius_mm = 1e300"),
    "offset_tiny": ("offset_mm = 3.5", "offset_mm = 1e-300"),
    "end_disk_huge": ("end_disk = 9", "end_disk = 99999999999999999999"),
    "mass_huge": ("radius_mm = 5.0", "radius_mm = 5.0\nmass_g = 1e300"),
    "string_length": ("length_mm = 12.0", 'length_mm = "12"'),
    "bool_radius": ("radius_mm = 5.0", "radius_mm = true"),
    "inf_length": ("length_mm = 12.0", "length_mm = inf"),
    "nan_offset": ("offset_mm = 3.5", "offset_mm = nan"),
    "negative_curve": ("curve_radius_mm = 6.0", "curve_radius_mm = -6.0"),
    "ellipse_face": ("curve_radius_mm = 6.0", "lower_face = { ellipse_mm = [1e300, 1] }\nupper_face = { radius_mm = 6 }"),
    "profile_face": ("curve_radius_mm = 6.0",
                     "lower_face = { points_mm = [[0, 0], [1e-300, 1e-300]] }\nupper_face = { radius_mm = 6 }"),
    "not_toml": ("[[disks]]", "[[disks"),
}
COMPACT = {
    "joints_1e8": "[[segments]]\njoints = 100000000\n[[segments.tendon_sets]]\ncount = 2\n",
    "count_1e8": "[[segments]]\njoints = 3\n[[segments.tendon_sets]]\ncount = 100000000\n",
    "joints_1e18": "[[segments]]\njoints = 1000000000000000000\n[[segments.tendon_sets]]\ncount = 2\n",
    "joints_zero": "[[segments]]\njoints = 0\n[[segments.tendon_sets]]\ncount = 2\n",
    "count_float": "[[segments]]\njoints = 3\n[[segments.tendon_sets]]\ncount = 2.5\n",
}


def cli_cases(tmp):
    cases = []
    for t in BAD_NUMBERS:
        cases += [["solve", "paper-1", "--tensions", t], ["solve", "paper-1", "--tensions", t, "--json"],
                  ["stiffness", "paper-1", "--tensions", t], ["solve", "paper-1", "--tensions", t, "--method",
                                                             "recursion"],
                  ["solve", "paper-1", "--tensions", t, "--gravity", "0,-9.81,0"]]
    for g in BAD_VECTORS:
        for flag in ("--gravity", "--tip-force", "--tip-moment"):
            cases += [["solve", "paper-1", "--tensions", "1,1", flag, g],
                      ["solve", "paper-6", "--tensions", P6, flag, g, "--json"]]
        cases += [["inverse", "paper-6", "--tip-mm", g], ["inverse", "paper-6", "--tip-mm", "30,-30,100", "--rpy-deg", g]]
    for a in ["-20,-20,-20,-20,-20,-20,-20,-20,-20", "90,90,90,90,90,90,90,90,90", "1e300,0,0,0,0,0,0,0,0", "1,2",
              "nan,0,0,0,0,0,0,0,0", "0,0,0,0,0,0,0,0,0"]:
        cases += [["inverse", "paper-1", f"--angles-deg={a}"], ["inverse", "paper-1", f"--angles-deg={a}",
                                                              "--min-tension", "-1"],
                  ["estimate", "paper-1", "--tensions", "1,1", f"--angles-deg={a}"]]
    cases += [
        ["inverse", "paper-1", "--angles-deg=1,1,1,1,1,1,1,1,1", "--tip-mm", "0,0,100"], ["inverse", "paper-1"],
        ["inverse", "paper-6", "--tip-mm", "1e6,0,0"], ["inverse", "paper-1", "--tip-mm", "50,50,50"],
        ["sweep", "paper-1", "--random", "10", "--grid", "3", "-o", f"{tmp}/x.parquet"],
        ["sweep", "paper-1", "--random", "-5", "--tension-range", "0.2,3", "-o", f"{tmp}/y.parquet"],
        ["sweep", "paper-1", "--random", "10", "--tension-range", "3,0.2", "-o", f"{tmp}/y.parquet"],
        ["sweep", "paper-1", "--random", "10", "--tension-range", "0,1e13", "-o", f"{tmp}/y.parquet"],
        ["sweep", "paper-1", "--random", "10", "--tension-range", "0.2,3", "-o", f"{tmp}/nodir/y.parquet"],
        ["sweep", "paper-1", "--random", "10", "--tension-range", "0.2,3", "-o", f"{tmp}/z.parquet", "--overwrite",
         "--resume"],
        ["solve", "paper-1", "--tensions", "1,1", "--port", "80"], ["show", "paper-1", "--tensions", "1,1"],
        ["reproduce", "--tensions", "1,1"], ["solve"], ["solve", "nosuch"], ["solve", "/"], ["nosuchcmd"], [],
        ["solve", "paper-1", "--tensions", "1,1", "--method", "recursion", "--gravity", "0,0,-9.81"],
        ["solve", "paper-1", "--tensions", "1,1", "--method", "nosuch"],
        ["solve", "paper-1", "--tensions", "1,1", "--no-loads", "--tip-force", "0,0,1"],
        ["plot", "paper-1", "-o", f"{tmp}/nodir/x.png", "--tensions", "1,1"],
        ["plot", "paper-1", "-o", f"{tmp}/x.nosuchformat", "--tensions", "1,1"],
        ["view", "paper-1", "--port", "-1"], ["cad", "paper-1", "-o", f"{tmp}/cad", "--hole-mm", "nan"],
        ["cad", "paper-1", "-o", f"{tmp}/cad", "--hole-mm", "-1"],
        ["export-mjcf", "paper-1", "-o", ""], ["export-urdf", "paper-1", "-o", f"{tmp}/nodir/x.urdf"],
        ["convert", "paper-1", "-o", str(tmp)], ["export-ros", "paper-1", "-o", f"{tmp}/ros", "--package-name", "a b"],
        ["validate", "paper-1", "--tensions", "a"], ["stiffness", "paper-1"], ["estimate", "paper-1"],
        ["solve", "paper-1", "--tensions", "1,1", "--json", "--json"], ["--version", "--nosuch"],
        ["show", "paper-7"], ["show", ""], ["show", "paper-1", "--json", "--tensions"],
    ]
    base = vnlkit.dumps_toml(vnlkit.load("paper-1"))
    for key, (a, b) in TOML_MUTATIONS.items():
        path = tmp / f"{key}.toml"
        path.write_text(base.replace(a, b, 1))
        cases += [["show", str(path)], ["solve", str(path), "--tensions", "1,1", "--json"],
                  ["solve", str(path), "--tensions", "1,1", "--gravity", "0,-9.81,0"], ["convert", str(path), "-o",
                                                                                    str(tmp / f"{key}.out.toml")]]
    for key, text in COMPACT.items():
        path = tmp / f"{key}.toml"
        path.write_text(text)
        cases += [["show", str(path)], ["solve", str(path), "--tensions", "1,1"]]
    return cases


class _Timeout(Exception):
    pass


def _run(argv):
    out, err = io.StringIO(), io.StringIO()

    def alarm(*_):
        raise _Timeout()

    old = signal.signal(signal.SIGALRM, alarm)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            signal.alarm(20)
            try:
                code = cli.main(list(argv))
            except SystemExit as e:
                code = e.code
            except _Timeout:
                code = "timeout"
            except BaseException as e:  # noqa: BLE001 - the corpus reports it
                code = f"{type(e).__name__}: {e}"
            finally:
                signal.alarm(0)
                signal.signal(signal.SIGALRM, old)
    return code, out.getvalue(), err.getvalue(), caught


def _problems(argv, code, out, err, caught):
    bad = []
    if code not in (0, 1, 2):
        bad.append(f"exit {code}")
    if code == 2 and not (err.startswith("error: ") and err.count("\n") == 1):
        bad.append(f"stderr is not one error line: {err[:200]!r}")
    if code in (0, 1) and any(not line.startswith("warning: ") for line in err.splitlines()):
        bad.append(f"stderr has more than warning lines: {err[:200]!r}")
    if caught:
        bad.append(f"{len(caught)} Python warnings escaped, e.g. {sorted({str(w.message)[:80] for w in caught})[:3]}")
    if "Traceback" in err or "internal error" in err:
        bad.append("traceback or internal error")
    if code == 0 and "--json" in argv:
        try:
            doc = json.loads(out, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
        except ValueError as e:
            bad.append(f"output is not strict JSON ({e})")
        else:
            if doc.get("valid") is True and "nan" in out.lower():
                bad.append("NaN in a row marked valid")
    if code == 0 and "--json" not in argv and argv[:1] == ["solve"] and "nan" in out.lower():
        bad.append("NaN in a valid table")
    return bad


def test_cli_corpus(tmp_path):
    cases = cli_cases(tmp_path)
    assert len(cases) >= 300
    failures = []
    for argv in cases:
        code, out, err, caught = _run(argv)
        for p in _problems(argv, code, out, err, caught):
            failures.append(f"{argv}: {p}")
    assert not failures, "\n".join(failures[:40])


# ------------------------------------------------------------------------------------------------ API
BAD_ARRAYS = ["abc", None, [1, "x"], [[1, 2], [3]], [1 + 2j, 1], [True, False], {"a": 1}, object(), [],
              np.array([], float), np.zeros((0, 2)), [np.nan, 1], [np.inf, 1], [-1, 1], [5e-324, 1e-323],
              [1e308, 1e308], [2e12, 1], [1e-13, 1], [[1, 1], [-1, 1], [np.nan, 1], [1e308, 1]],
              np.ones((2, 3, 2)), np.ones(3), 1.0, np.float32([1, 2]), np.int64([1, 2]), [0, 0]]


def _api_cases():
    m = vnlkit.load("paper-1")
    phi = np.zeros(9)
    cases = []
    for T in BAD_ARRAYS:
        cases += [("solve", lambda T=T: vnlkit.solve(m, T)),
                  ("solve numpy", lambda T=T: vnlkit.solve(m, T, kernel="numpy")),
                  ("solve recursion", lambda T=T: vnlkit.solve(m, T, method="recursion")),
                  ("solve loaded", lambda T=T: vnlkit.solve(m, T, loads=vnlkit.Loads(gravity=(0, -9.81, 0)))),
                  ("stiffness", lambda T=T: vnlkit.joint_stiffness(m, T)),
                  ("tip_pose", lambda T=T: vnlkit.tip_pose(m, T)),
                  ("tendon_lengths", lambda T=T: vnlkit.tendon_lengths(m, T)),
                  ("estimate", lambda T=T: vnlkit.estimate_tip_force(m, T, phi))]
    for v in ["a", None, [1, 2], [np.nan, 0, 0], [1e300, 0, 0], [1j, 0, 0], [[1, 2, 3]], (True, 0, 0)]:
        cases += [("Loads gravity", lambda v=v: vnlkit.Loads(gravity=v)),
                  ("Loads tip", lambda v=v: vnlkit.Loads(tip_force=v)),
                  ("PointForce", lambda v=v: vnlkit.PointForce(disk=1, force=v)),
                  ("tensions_for_tip", lambda v=v: vnlkit.tensions_for_tip(m, v))]
    for phi_bad in ["x", [0.1] * 8, [np.nan] * 9, [1j] * 9, None]:
        cases += [("tensions_for_angles", lambda p=phi_bad: vnlkit.tensions_for_angles(m, p)),
                  ("tip_jacobian", lambda p=phi_bad: vnlkit.tip_jacobian(m, p))]
    geometry = dict(disk_lengths=[0.012] * 3, disk_radii=[0.005] * 3, joint_orientations=[0.0, 0.0],
                    curve_radii=[0.006] * 2, tendon_angles=[np.pi / 2, -np.pi / 2], tendon_offsets=[0.0035] * 2,
                    tendon_end_disks=[2, 2])
    for key, val in [("disk_lengths", [1e300] * 3), ("disk_lengths", [1e-300] * 3), ("disk_radii", "abc"),
                     ("joint_orientations", [1e300, 0]), ("curve_radii", [np.nan, 1]), ("tendon_angles", [1e20, 0]),
                     ("tendon_offsets", [0.0035, -1]), ("tendon_end_disks", [2.5, 2]), ("tendon_end_disks", [9, 2]),
                     ("disk_lengths", [[0.012] * 3]), ("curve_radii", [0.006]), ("tendon_offsets", [0.0035] * 3)]:
        cases.append((f"Manipulator {key}", lambda key=key, val=val: vnlkit.Manipulator(**{**geometry, key: val})))
    for face in [lambda: vnlkit.Circle(1e300), lambda: vnlkit.Circle(-1), lambda: vnlkit.Ellipse(1, np.nan),
                 lambda: vnlkit.Profile([[0, 0], [1, -1]]), lambda: vnlkit.Profile([[0, 0]]),
                 lambda: vnlkit.Profile("abc"), lambda: vnlkit.Profile([[0, 0], [0.001, 0.0001], [0.0005, 0.001]])]:
        cases.append(("face", face))
    for source in [None, 3, "", "paper-0", "/nonexistent.toml", b"paper-1", ["paper-1"]]:
        cases.append(("load", lambda s=source: vnlkit.load(s)))
    return cases


def test_api_corpus():
    cases = _api_cases()
    assert len(cases) >= 150
    failures = []
    for name, call in cases:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                out = call()
            except vnlkit.VnlkitError:
                out = None
            except Exception as e:  # noqa: BLE001 - the corpus reports it
                failures.append(f"{name}: {type(e).__name__}: {e}")
                continue
        if caught:
            failures.append(f"{name}: {len(caught)} warnings, e.g. {sorted({str(w.message)[:60] for w in caught})[:3]}")
        if isinstance(out, vnlkit.Equilibrium):
            ok = np.atleast_1d(out.valid).ravel()
            phi = np.reshape(out.joint_angles, (ok.size, out.manipulator.n_joints))
            if np.isnan(phi[ok]).any():
                failures.append(f"{name}: NaN in a valid row")
            if np.isfinite(phi[~ok]).any():
                failures.append(f"{name}: numbers in a flagged row")
    assert not failures, "\n".join(failures[:40])


def test_the_corpus_is_at_least_400_cases(tmp_path):
    assert len(cli_cases(tmp_path)) + len(_api_cases()) >= 400


@pytest.mark.parametrize("argv", [["show", "paper-1"], ["solve", "paper-1", "--tensions", "2,1", "--json"]])
def test_good_invocations_stay_good(argv):
    code, out, err, caught = _run(argv)
    assert code == 0 and err == "" and not caught and out
