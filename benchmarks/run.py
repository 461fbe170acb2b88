"""vnlkit benchmarks, side by side in one run (paper-6 unless said otherwise).

    python benchmarks/run.py            # the full run (about a minute)
    python benchmarks/run.py --quick    # a smoke run with small sizes (the tests use it)
    python benchmarks/run.py --json     # machine-readable

Measured, single-threaded (numba's kernel runs on one core; the batch figure is per core):

1. batch throughput of ``vnlkit.solve`` (joint angles and tip pose), compiled kernel and numpy path;
2. single-call latency of ``vnlkit.solve`` for one tension row (angles and tip pose);
3. a numerical peer: ``scipy.optimize.root`` (hybr) with the analytic Jacobian, per configuration,
   on the same joint-moment balance, plus the same tip-pose computation;
4. MuJoCo's static solve per configuration (``vnlkit.sim.mujoco_equilibrium``), where mujoco is installed;
5. one loaded solve (gravity plus a tip force), the 1 kHz control-loop budget;
6. peak memory of a 10^6-row batch (in a fresh subprocess);
7. general faces (paper-6 with unequal circles, ellipses and a sampled profile, ``mixed_faces``): batch
   throughput of ``vnlkit.solve`` (angles and tip pose), compiled kernel; the numpy reference on a few rows;
8. tendon friction and displacement actuation (``friction_and_displacements``): a friction branch single and
   batched, a ``solve_path`` step, a displacement solve single and batched, beside a frictionless single call;
and the ratios between them.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time

import numpy as np

import vnlkit


def _best(fn, repeat, number):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t) / number)
    return best


def cpu_name():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def scipy_peer(m, T):
    """Solve sum_j T_j r_k sin(psi_jk + phi_k/2) = 0 with scipy root + analytic Jacobian, then the tip pose."""
    from scipy import optimize

    r = m.curve_radii
    psi = np.arcsin(m.lateral_offsets / r)
    X = m.crossing

    def G(phi):
        return np.where(X, T[:, None] * r * np.sin(psi + phi / 2), 0.0).sum(axis=0)

    def J(phi):
        return np.diag(np.where(X, T[:, None] * r / 2 * np.cos(psi + phi / 2), 0.0).sum(axis=0))

    sol = optimize.root(G, np.zeros(m.n_joints), jac=J, method="hybr", tol=1e-13)
    return sol.x, vnlkit.tip_pose(m, sol.x)


MEMORY_SNIPPET = """
import numpy as np, vnlkit

def hwm():  # peak resident set of this process (VmHWM is per address space, unlike ru_maxrss across exec)
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024

m = vnlkit.load("paper-6")
T = np.random.default_rng(0).uniform(0.2, 3.0, ({rows}, 8))
vnlkit.solve(m, T[:10])
base = hwm()
res = vnlkit.solve(m, T)
res.joint_angles, res.tip_pose
print(base, hwm())
"""


def mixed_faces():
    """paper-6 (9 joints, 8 tendons) with three joints of unequal circles, three of an ellipse on a circle and
    three of a sampled profile on an ellipse (as ``mixed()`` in tests/test_faces.py)."""
    from vnlkit import Circle, Ellipse, Profile

    y = np.linspace(0.0, 0.0052, 9)
    profile = Profile(tuple(zip(y, 0.006 * (1 - np.sqrt(1 - (y / 0.007) ** 2)))))
    faces = ([(Circle(0.006), Circle(0.009))] * 3 + [(Ellipse(0.0065, 0.005), Circle(0.007))] * 3
             + [(profile, Ellipse(0.0066, 0.008))] * 3)
    return vnlkit.load("paper-6").replace(faces=faces, disk_lengths=np.full(10, 0.014))


def friction_and_displacements(m, one, quick):
    """Rows of tendon friction (issue 11) and displacement actuation (issue 10) on paper-6, each beside a
    frictionless single call measured in the same run (the machine may be shared: best of several repeats).

    * a friction branch (``solve(m, T, friction=0.1)``, directions of monotone loading), single call (angles
      and tip) and a batch (rows/s);
    * a ``solve_path`` step: a load-unload cycle of 41 steps with friction 0.1, time per step;
    * a displacement solve (elastic tendons, 20 N/mm, 1 N pretension; no loads), single call and a batch.
    """
    out = {}
    rng = np.random.default_rng(3)
    number = 100 if quick else 2000
    vnlkit.solve(m, one).tip_pose
    out["fd_frictionless_single_s"] = _best(lambda: vnlkit.solve(m, one).tip_pose, 5, number)
    vnlkit.solve(m, one, friction=0.1).tip_pose
    out["friction_single_s"] = _best(lambda: vnlkit.solve(m, one, friction=0.1).tip_pose, 5, number)
    rows = 2_000 if quick else 100_000
    Tb = rng.uniform(0.2, 3.0, (rows, m.n_tendons))
    out["friction_rows"] = rows
    out["friction_batch_per_s"] = rows / _best(lambda: vnlkit.solve(m, Tb, friction=0.1).tip_pose, 2 if quick else 3, 1)
    ref = vnlkit.solve(m, Tb[:20], friction=0.1, kernel="numpy")
    out["friction_max_angle_diff_rad"] = float(np.abs(vnlkit.solve(m, Tb[:20], friction=0.1).joint_angles
                                                      - ref.joint_angles).max())
    up = np.linspace(0.0, 1.0, 21)
    Tp = one[None] * np.r_[up, up[-2::-1]][:, None] + 0.3
    vnlkit.solve_path(m, Tp, friction=0.1)
    out["path_steps"] = len(Tp)
    out["path_step_s"] = _best(lambda: vnlkit.solve_path(m, Tp, friction=0.1), 2 if quick else 5, 1) / len(Tp)
    mk = m.replace(tendon_stiffnesses=np.full(m.n_tendons, 2e4), tendon_pretensions=np.ones(m.n_tendons))
    d = np.array([1e-4, -1e-4, 0, 0, 2e-4, 0, -1e-4, 0])
    vnlkit.solve_displacements(mk, d).tip_pose
    out["displacement_single_s"] = _best(lambda: vnlkit.solve_displacements(mk, d).tip_pose, 5, number // 2)
    Db = rng.uniform(-5e-5, 5e-5, (rows, m.n_tendons))  # every tendon taut
    out["displacement_batch_per_s"] = rows / _best(lambda: vnlkit.solve_displacements(mk, Db).tip_pose,
                                                   2 if quick else 3, 1)
    f0 = out["fd_frictionless_single_s"]
    out["ratio_friction_single_vs_frictionless"] = out["friction_single_s"] / f0
    out["ratio_displacement_single_vs_frictionless"] = out["displacement_single_s"] / f0
    return out


def print_friction_and_displacements(out):
    f0 = out["fd_frictionless_single_s"]
    print(f"  friction branch, single call   {out['friction_single_s'] * 1e6:8.1f} us "
          f"({out['ratio_friction_single_vs_frictionless']:.1f} x the frictionless call, {f0 * 1e6:.1f} us, "
          f"in this run)")
    print(f"  friction branch, {out['friction_rows']} rows   {out['friction_batch_per_s'] / 1e3:8.1f} k configurations/s "
          f"(agrees with the numpy reference to {out['friction_max_angle_diff_rad']:.1e} rad)")
    print(f"  solve_path step (friction 0.1) {out['path_step_s'] * 1e3:8.3f} ms ({out['path_steps']}-step cycle)")
    print(f"  displacement solve, single     {out['displacement_single_s'] * 1e6:8.1f} us "
          f"({out['ratio_displacement_single_vs_frictionless']:.1f} x the frictionless call)")
    print(f"  displacement solve, batch      {out['displacement_batch_per_s'] / 1e3:8.1f} k configurations/s")


# ------------------------------------------------------------------ issue 14: ratios to the forward call
def _best_cpu(fn, repeat, number=1):
    """Best CPU time of this thread per call (immune to waiting for a core on a shared machine)."""
    best = np.inf
    for _ in range(repeat):
        t = time.thread_time()
        for _ in range(number):
            fn()
        best = min(best, (time.thread_time() - t) / number)
    return best


def forward_call_s(m, quick):
    """The forward call, best CPU time of repeats: ``vnlkit.solve`` of one tension row, angles and tip pose."""
    one = np.array(vnlkit.paper_cases("paper-6")[-1].tensions)
    vnlkit.solve(m, one).tip_pose
    return _best_cpu(lambda: vnlkit.solve(m, one).tip_pose, 5 if not quick else 2, 200 if quick else 5000)


def bench_tip_inverse(m, quick):
    """tensions_for_tip from a cold start (position; position and orientation) and warm-started along the
    1 kHz circle of examples/tip_control_1khz.py, each as a ratio to the forward call measured beside it
    (CPU times of this thread, best of repeats: waiting for a core on a shared machine does not count)."""
    forward = forward_call_s(m, quick)
    pose = vnlkit.solve(m, [1.0, 2.0, 3.0, 1.0, 2.0, 1.0, 0.5, 1.0]).tip_pose
    p, R = pose[:3, 3].copy(), pose[:3, :3].copy()
    vnlkit.tensions_for_tip(m, p)  # (loads the compiled code)
    n = 20 if quick else 200
    cold = _best_cpu(lambda: vnlkit.tensions_for_tip(m, p), 3 if quick else 5, n)
    cold_R = _best_cpu(lambda: vnlkit.tensions_for_tip(m, p, R), 3 if quick else 5, max(5, n // 4))
    steps = 100 if quick else 1000
    t = np.arange(steps) / 1000
    targets = p + 0.008 * np.stack([np.cos(2 * np.pi * t), np.sin(2 * np.pi * t), np.zeros(steps)], axis=1)

    def trajectory(warm):
        sol = vnlkit.tensions_for_tip(m, targets[0])
        for x in targets[1:]:
            sol = vnlkit.tensions_for_tip(m, x, initial=sol if warm else None)
        return sol

    warm_step = _best_cpu(lambda: trajectory(True), 3, 1) / steps
    cold_step = _best_cpu(lambda: trajectory(False), 2, 1) / steps
    vnlkit.tensions_for_tip(m, p + [0.0, 1e-3, 0.0], kernel="numpy", starts=1)  # (imports scipy)
    t0 = time.thread_time()
    vnlkit.tensions_for_tip(m, p, kernel="numpy", starts=1)
    scipy_s = time.thread_time() - t0
    return {"forward_call_s": forward, "tip_cold_s": cold, "tip_cold_orientation_s": cold_R,
            "tip_trajectory_warm_s": warm_step, "tip_trajectory_cold_s": cold_step, "tip_scipy_s": scipy_s,
            "ratio_tip_cold": cold / forward, "ratio_tip_cold_orientation": cold_R / forward,
            "ratio_tip_warm": warm_step / forward, "ratio_tip_trajectory_cold": cold_step / forward,
            "ratio_tip_scipy": scipy_s / forward}


def bench_forward_per_core(m, quick):
    """The forward batch (angles + tip pose) on one thread: wall time and this thread's CPU time, best of
    repeats (on a shared machine the CPU time is the per-core figure; the wall time also counts waiting)."""
    rows = 20_000 if quick else 1_000_000
    T = np.random.default_rng(1).uniform(0.2, 3.0, (rows, m.n_tendons))
    old = vnlkit._kernels._THREADS  # the cap in force (None: VNLKIT_NUM_THREADS or every core)
    vnlkit.set_num_threads(1)
    try:
        def run():
            r = vnlkit.solve(m, T)
            return r.joint_angles, r.tip_pose
        run()
        rep = 3 if quick else 9
        wall = _best(run, rep, 1)
        cpu = _best_cpu(run, rep, 1)
    finally:
        vnlkit.set_num_threads(old)
    return {"forward_rows": rows, "forward_per_core_wall_per_s": rows / wall, "forward_per_core_cpu_per_s": rows / cpu}


NUMPY_SNIPPET = """
import time, numpy as np, vnlkit

def hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024

m = vnlkit.load("paper-6")
T = np.random.default_rng(0).uniform(0.2, 3.0, ({rows}, 8))
vnlkit.solve(m, T[:10], kernel="numpy").tip_pose
base = hwm()
best = float("inf")
for _ in range({repeat}):
    t = time.thread_time()
    res = vnlkit.solve(m, T, kernel="numpy")
    res.joint_angles, res.tip_pose
    best = min(best, time.thread_time() - t)
    del res
print(base, hwm(), best)
"""

STREAM_SNIPPET = """
import numpy as np, vnlkit

def hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024

m = vnlkit.load("paper-6")
vnlkit.solve(m, np.ones((10, 8)))
chunk, n_chunks = {chunk}, {n_chunks}
def rows():  # the tensions made a chunk at a time (as from a file or a sensor log)
    for i in range(n_chunks):
        yield np.random.default_rng([7, i]).uniform(0.2, 3.0, (chunk, 8))
base = hwm()
reach = 0.0
valid = 0
for start, r in vnlkit.solve_chunks(m, rows(), chunk_rows=chunk):
    reach = max(reach, float(np.abs(r.tip_pose[:, :3, 3]).max()))
    valid += int(r.valid.sum())
# the same results: the last chunk solved alone, bit for bit
last = vnlkit.solve(m, np.random.default_rng([7, n_chunks - 1]).uniform(0.2, 3.0, (chunk, 8)))
same = bool(np.array_equal(last.tip_pose, r.tip_pose))
print(base, hwm(), reach, valid, same)
"""


def _subprocess(snippet):
    proc = subprocess.run([sys.executable, "-c", snippet], capture_output=True, text=True, check=True)
    return proc.stdout.split()


def bench_numpy_batch(quick):
    """The numpy path (``vnlkit.solve(kernel="numpy")``: vnlkit._batch_numpy's status, angles, tip pose) for
    10^6 rows in a fresh process: CPU time (best of repeats) and the peak resident memory above the process
    before it (the tensions already in it)."""
    rows = 20_000 if quick else 1_000_000
    base, peak, best = _subprocess(NUMPY_SNIPPET.format(rows=rows, repeat=2 if quick else 5))
    return {"numpy_rows": rows, "numpy_batch_cpu_per_s": rows / float(best),
            "numpy_batch_memory_bytes": int(peak) - int(base), "numpy_batch_process_peak_bytes": int(peak)}


def bench_stream(quick):
    """10^7 rows streamed through vnlkit.solve_chunks (10 chunks of 10^6), peak memory of the process."""
    chunk, n_chunks = (20_000, 3) if quick else (1_000_000, 10)
    base, peak, reach, valid, same = _subprocess(STREAM_SNIPPET.format(chunk=chunk, n_chunks=n_chunks))
    return {"stream_rows": chunk * n_chunks, "stream_peak_bytes": int(peak), "stream_valid_rows": int(valid),
            "stream_same_results": same == "True"}


OUTPUTS = ("tip_pose", "disk_poses", "contact_forces", "contact_moments", "hole_positions", "tendon_lengths")
FEASIBILITY = ("contact_normal_forces", "required_contact_friction", "clearance", "feasible")


def bench_every_output(m, quick):
    """Item 2: the geometric and contact outputs of one solve read (compiled: vnlkit._kernels_outputs), then
    those and the feasibility outputs (the clearance by the compiled GJK), single row and per row of a 1000-row
    batch, as ratios to the forward call and to the forward batch's row (CPU time of this thread, best of
    repeats; one thread, ``set_num_threads(1)``, so that no work runs on threads this clock does not see)."""
    forward = forward_call_s(m, quick)
    one = np.array(vnlkit.paper_cases("paper-6")[-1].tensions)
    T = np.random.default_rng(2).uniform(0.2, 3.0, (10 if quick else 1000, m.n_tendons))  # (quick: checks the script)
    old = vnlkit._kernels._THREADS
    vnlkit.set_num_threads(1)
    try:
        fwd_batch = _best_cpu(lambda: vnlkit.solve(m, T).tip_pose, 3, 5) / len(T)
        out = {"outputs_batch_rows": len(T), "forward_batch_row_s": fwd_batch}
        for key, names in (("outputs", OUTPUTS), ("outputs_feasibility", OUTPUTS + FEASIBILITY)):
            def read(tensions, names=names):
                r = vnlkit.solve(m, tensions)
                return [getattr(r, name) for name in names]

            read(one)
            read(T[:2])
            # (best of 15 short repeats: on a shared machine a repeat is often slowed by a neighbour throughout)
            single = _best_cpu(lambda: read(one), 2 if quick else 15, 2 if quick else 200)
            batch = _best_cpu(lambda: read(T), 2 if quick else 5, 1) / len(T)
            out.update({f"{key}_single_s": single, f"ratio_{key}_single": single / forward,
                        f"{key}_per_row_s": batch, f"ratio_{key}_per_row": batch / fwd_batch,
                        f"ratio_{key}_per_row_vs_forward_call": batch / forward})
    finally:
        vnlkit.set_num_threads(old)
    return out

def bench_loaded_ratio(m, quick):
    """Item 3, measured: a loaded solve (gravity + a tip force) for one row against the forward call, and a
    loaded batch (10^4 rows) per row against the forward call and against the forward batch per row (CPU
    time, best of repeats, one thread)."""
    forward = forward_call_s(m, quick)
    one = np.array(vnlkit.paper_cases("paper-6")[-1].tensions)
    loads = vnlkit.Loads(gravity=(0, 0, -9.81), tip_force=(0.02, 0.01, -0.01))
    T = np.random.default_rng(3).uniform(0.2, 3.0, (1000 if quick else 10_000, m.n_tendons))
    vnlkit.solve(m, one, loads=loads)
    single = _best_cpu(lambda: vnlkit.solve(m, one, loads=loads).joint_angles, 3, 20 if quick else 500)
    old = vnlkit._kernels._THREADS
    vnlkit.set_num_threads(1)
    try:
        vnlkit.solve(m, T[:10], loads=loads)
        batch = _best_cpu(lambda: vnlkit.solve(m, T, loads=loads).tip_pose, 2 if quick else 3, 1) / len(T)
        fwd = _best_cpu(lambda: vnlkit.solve(m, T).tip_pose, 3, 20) / len(T)
    finally:
        vnlkit.set_num_threads(old)
    return {"loaded_single_cpu_s": single, "ratio_loaded_single": single / forward,
            "loaded_per_row_cpu_s": batch, "ratio_loaded_per_row": batch / forward,
            "ratio_loaded_per_row_vs_forward_batch_row": batch / fwd}


def issue14(m, quick):
    """Every issue-14 row, each against the forward call (or the stated budget) measured in the same run."""
    out = {}
    out.update(bench_tip_inverse(m, quick))
    out.update(bench_forward_per_core(m, quick))
    out.update(bench_numpy_batch(quick))
    out.update(bench_stream(quick))
    out.update(bench_every_output(m, quick))
    out.update(bench_loaded_ratio(m, quick))
    return out


def print_issue14(out):
    print("  -- ratios to the forward call (one tension row, angles + tip pose, "
          f"{out['forward_call_s'] * 1e6:.2f} us in this run)")
    print(f"  tensions_for_tip, cold         {out['ratio_tip_cold']:8.1f} x  ({out['tip_cold_s'] * 1e6:.0f} us; "
          f"with orientation {out['ratio_tip_cold_orientation']:.1f} x; scipy path {out['ratio_tip_scipy']:.0f} x)")
    print(f"  ... along a 1 kHz circle       {out['ratio_tip_warm']:8.1f} x per step warm (initial=), "
          f"{out['ratio_tip_trajectory_cold']:.1f} x cold")
    print(f"  forward batch, one core        {out['forward_per_core_cpu_per_s'] / 1e6:8.2f} M configurations/s of CPU "
          f"time ({out['forward_per_core_wall_per_s'] / 1e6:.2f} M/s wall), {out['forward_rows']} rows")
    print(f"  numpy path (kernel='numpy')    {out['numpy_batch_cpu_per_s'] / 1e6:8.2f} M configurations/s of CPU "
          f"time, {out['numpy_batch_memory_bytes'] / 2**20:.0f} MiB for {out['numpy_rows']} rows")
    print(f"  every output read (item 2)     {out['ratio_outputs_single']:8.1f} x single row, "
          f"{out['ratio_outputs_per_row']:.1f} x the forward batch's row, "
          f"{out['ratio_outputs_per_row_vs_forward_call']:.2f} x the call per batch row (poses, contacts, holes, "
          f"lengths)")
    print(f"  ... with the feasibility ones  {out['ratio_outputs_feasibility_single']:8.1f} x single row, "
          f"{out['ratio_outputs_feasibility_per_row']:.0f} x the forward batch's row, "
          f"{out['ratio_outputs_feasibility_per_row_vs_forward_call']:.2f} x the call per batch row "
          f"(normal forces, friction, clearance, feasible)")
    print(f"  loaded solve (item 3)          {out['ratio_loaded_single']:8.1f} x single row, "
          f"{out['ratio_loaded_per_row']:.2f} x per batch row ({out['ratio_loaded_per_row_vs_forward_batch_row']:.0f} x "
          f"the forward batch's row)")
    print(f"  streamed batch (solve_chunks)  {out['stream_rows']:8d} rows, process peak "
          f"{out['stream_peak_bytes'] / 2**20:.0f} MiB, same results: {out['stream_same_results']}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="small sizes: checks the script, not the machine")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--only", choices=["issue14"], help="run only these rows (the forward call measured beside them)")
    args = ap.parse_args(argv)
    if args.only == "issue14":
        out = issue14(vnlkit.load("paper-6"), args.quick)
        if args.json:
            print(json.dumps(out, indent=2))
        else:
            print_issue14(out)
        return 0
    quick = args.quick
    m = vnlkit.load("paper-6")
    rng = np.random.default_rng(0)
    rows = 20_000 if quick else 1_000_000
    T = rng.uniform(0.2, 3.0, (rows, m.n_tendons))
    one = np.array(vnlkit.paper_cases("paper-6")[-1].tensions)
    out = {"machine": {"cpu": cpu_name(), "cores": os.cpu_count(), "python": platform.python_version(),
                       "numpy": np.__version__, "date": time.strftime("%Y-%m-%d")},
           "manipulator": "paper-6", "rows": rows}
    from vnlkit import _kernels

    out["kernel"] = "numba" if _kernels.AVAILABLE else "numpy (numba not installed)"

    def batch(kernel):
        def run():
            r = vnlkit.solve(m, T, kernel=kernel)
            return r.joint_angles, r.tip_pose
        run()
        return rows / _best(run, 2 if quick else 5, 1)

    out["batch_per_s"] = batch("auto")
    out["batch_numpy_per_s"] = batch("numpy")
    out["single_call_s"] = _best(lambda: vnlkit.solve(m, one).tip_pose, 3, 200 if quick else 20_000)
    n_peer = 50 if quick else 2000
    Tp = T[:n_peer]
    t = time.perf_counter()
    worst = 0.0
    for row in Tp:
        phi, _ = scipy_peer(m, row)
    peer = (time.perf_counter() - t) / n_peer
    ref = vnlkit.solve(m, Tp)
    worst = max(float(np.abs(scipy_peer(m, row)[0] - ref.joint_angles[i]).max()) for i, row in enumerate(Tp[:20]))
    out["scipy_peer_s"] = peer
    out["scipy_peer_max_angle_diff_rad"] = worst
    try:
        from vnlkit import sim

        n_mj = 5 if quick else 50
        t = time.perf_counter()
        for row in T[:n_mj]:
            sim.mujoco_equilibrium(m, row)
        out["mujoco_static_s"] = (time.perf_counter() - t) / n_mj
    except ImportError:
        out["mujoco_static_s"] = None
    loads = vnlkit.Loads(gravity=(0, 0, -9.81), tip_force=(0.02, 0.01, -0.01))
    vnlkit.solve(m, one, loads=loads)
    out["loaded_single_s"] = _best(lambda: vnlkit.solve(m, one, loads=loads).joint_angles, 3, 20 if quick else 1000)
    mem_rows = 20_000 if quick else 1_000_000
    proc = subprocess.run([sys.executable, "-c", MEMORY_SNIPPET.format(rows=mem_rows)], capture_output=True,
                          text=True, check=True)
    base, peak = (int(x) for x in proc.stdout.split())
    out["memory_rows"] = mem_rows
    out["memory_peak_bytes"] = peak
    out["memory_solve_bytes"] = peak - base
    mf = mixed_faces()
    g_rows = 20_000 if quick else 100_000
    Tg = T[:g_rows]

    def general():
        r = vnlkit.solve(mf, Tg)
        return r.joint_angles, r.tip_pose

    t = time.perf_counter()
    vnlkit.solve(mf, Tg[:1])
    out["faces_first_call_s"] = time.perf_counter() - t  # tables for the manipulator (+ loading or compiling)
    out["faces_rows"] = g_rows
    out["faces_batch_per_s"] = g_rows / _best(general, 2 if quick else 3, 1)
    n_ref = 5 if quick else 40
    t = time.perf_counter()
    ref = vnlkit.solve(mf, Tg[:n_ref], kernel="numpy")
    _ = ref.tip_pose  # computed lazily: part of the timed work
    out["faces_numpy_per_s"] = n_ref / (time.perf_counter() - t)
    fast = vnlkit.solve(mf, Tg[:n_ref])
    out["faces_max_angle_diff_rad"] = float(np.abs(fast.joint_angles - ref.joint_angles).max())
    out.update(friction_and_displacements(m, one, quick))
    out.update(issue14(m, quick))
    per_config = 1.0 / out["batch_per_s"]
    out["ratio_vs_scipy_per_config"] = peer / per_config
    out["ratio_single_call_vs_scipy"] = peer / out["single_call_s"]
    if out["mujoco_static_s"]:
        out["ratio_vs_mujoco_per_config"] = out["mujoco_static_s"] / per_config
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    mc = out["machine"]
    print(f"vnlkit benchmarks, {mc['date']}, {mc['cpu']} ({mc['cores']} cores), Python {mc['python']}, "
          f"numpy {mc['numpy']}; kernel: {out['kernel']}; paper-6 (9 joints, 8 tendons)")
    print(f"  batch, {rows} rows, one core   {out['batch_per_s'] / 1e6:8.2f} M configurations/s "
          f"(numpy path {out['batch_numpy_per_s'] / 1e6:.2f} M/s)")
    print(f"  single call (angles + tip)     {out['single_call_s'] * 1e6:8.2f} us")
    print(f"  general faces, {out['faces_rows']} rows      {out['faces_batch_per_s'] / 1e3:8.1f} k configurations/s "
          f"(numpy reference {out['faces_numpy_per_s']:.0f} /s, agrees to {out['faces_max_angle_diff_rad']:.1e} rad; "
          f"first call {out['faces_first_call_s']:.1f} s)")
    print(f"  scipy root + analytic Jacobian {peer * 1e6:8.1f} us per configuration "
          f"(agrees to {worst:.1e} rad)")
    if out["mujoco_static_s"]:
        print(f"  MuJoCo static solve            {out['mujoco_static_s'] * 1e3:8.2f} ms per configuration")
    print(f"  loaded solve (gravity + tip)   {out['loaded_single_s'] * 1e3:8.3f} ms")
    print_friction_and_displacements(out)
    print(f"  memory, {mem_rows}-row batch    {out['memory_solve_bytes'] / 2**20:8.0f} MiB for the solve "
          f"(process peak {out['memory_peak_bytes'] / 2**20:.0f} MiB)")
    print(f"  ratio vs scipy, per config     {out['ratio_vs_scipy_per_config']:8.0f} x (batch); "
          f"{out['ratio_single_call_vs_scipy']:.0f} x (single call)")
    if out["mujoco_static_s"]:
        print(f"  ratio vs MuJoCo, per config    {out['ratio_vs_mujoco_per_config']:8.0f} x")
    print_issue14(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
