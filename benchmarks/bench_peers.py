"""The strongest QP peers beside recopt, in one run: Python per-call times of DAQP,
quadprog and ProxQP (QP data precomputed, the solver alone) and of recopt's whole
``exact`` call; and in one C program, DAQP's C (``daqp_quadprog`` with the QP data given,
and DAQP's reused workspace) beside ``recopt_allocate`` (whole call, model evaluation
included), on the same demands of the fitted sREC model.

    python benchmarks/bench_peers.py                     # writes benchmarks/results/peers.md
    python benchmarks/bench_peers.py --daqp-src DIR      # DAQP's C source already at hand
    python benchmarks/bench_peers.py --quick             # seconds, prints only

DAQP's C source: ``--daqp-src`` (a checkout of github.com/darnstrom/daqp or an extracted
sdist: a folder with ``src/daqp.c`` and ``include/``, or with ``csrc/`` holding them), or
else the sdist of the installed daqp version, fetched with ``pip download daqp==<version>
--no-binary daqp --no-deps`` (pip prepares the sdist's metadata, which installs its
build requirements as wheels: under a minute; CI has pip but no other network, so this
is a benchmark script, not a test). DAQP is compiled with the same compiler and flags
as recopt's export (-O2 -ffp-contract=off, double precision).

The QP each solver gets: min ½pᵀHp + fᵀp over the box, H = 2Q/s, f = −2b/s with Q = EᵀWE,
b = EᵀW(d − r) at the demand's angle (E, r from recopt's model), s = max diag Q; in C, H
and f are precomputed per demand, so DAQP's figure excludes the model evaluation that
recopt's includes. Every C call starts cold (DAQP's constraint senses reset).
"""

from __future__ import annotations

import argparse
import glob
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

from recopt import Allocator, fit
from recopt.bench import demand_set, machine_info
from recopt.codegen import export_c, find_c_compiler
from recopt.plant import VirtualRig, virtual_srec

RESULTS = Path(__file__).parent / "results" / "peers.md"

_DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "api.h"
#include "utils.h"
#include "constants.h"
#include "recopt.h"
static const double TH[] = {@TH@};
static const double TQ[] = {@TQ@};
static const double KK[] = {@KK@};
static const double HH[] = {@H@};
static const double FF[] = {@F@};
static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e9 + t.tv_nsec;
}
int main(void) {
    const int n = (int)(sizeof TH / sizeof TH[0]), passes = @PASSES@, reps = @REPS@;
    double sum = 0.0, t0, H[4], f[2], bu[2] = {@HI@, @HI@}, bl[2] = {@LO@, @LO@};
    double x[2], lam[2], maxdp = 0.0;
    int sense[2] = {0, 0}, i, k, pass, failed = 0;
    DAQPProblem qp = {2, 2, 2, H, f, NULL, bu, bl, sense, NULL, 0, 0};
    DAQPResult res;
    DAQPWorkspace work = {0};
    recopt_allocation a;
    res.x = x;
    res.lam = lam;
    /* agreement: DAQP's C against recopt's C on every demand */
    for (i = 0; i < n; ++i) {
        double d1, d2;
        H[0] = HH[4 * i]; H[1] = HH[4 * i + 1]; H[2] = HH[4 * i + 2]; H[3] = HH[4 * i + 3];
        f[0] = FF[2 * i]; f[1] = FF[2 * i + 1]; sense[0] = sense[1] = 0;
        daqp_quadprog(&res, &qp, NULL);
        recopt_allocate(TH[i], TQ[i], KK[i], &a);
        if (res.exitflag <= 0) { ++failed; continue; }
        d1 = x[0] - a.p1; d2 = x[1] - a.p2;
        if (d1 < 0) d1 = -d1;
        if (d2 < 0) d2 = -d2;
        if (d1 > maxdp) maxdp = d1;
        if (d2 > maxdp) maxdp = d2;
    }
    fprintf(stderr, "%d %.3g\n", failed, maxdp);
    /* DAQP's workspace, set up once */
    if (setup_daqp(&qp, &work, NULL) < 0) return 1;
    for (pass = 0; pass < passes; ++pass) {
        t0 = now();
        for (k = 0; k < reps; ++k)
            for (i = 0; i < n; ++i) {
                H[0] = HH[4 * i]; H[1] = HH[4 * i + 1]; H[2] = HH[4 * i + 2];
                H[3] = HH[4 * i + 3]; f[0] = FF[2 * i]; f[1] = FF[2 * i + 1];
                sense[0] = sense[1] = 0;
                daqp_quadprog(&res, &qp, NULL);
                sum += x[0];
            }
        printf("%.3f ", (now() - t0) / ((double)reps * n));
        t0 = now();
        for (k = 0; k < reps; ++k)
            for (i = 0; i < n; ++i) {
                H[0] = HH[4 * i]; H[1] = HH[4 * i + 1]; H[2] = HH[4 * i + 2];
                H[3] = HH[4 * i + 3]; f[0] = FF[2 * i]; f[1] = FF[2 * i + 1];
                sense[0] = sense[1] = 0;
                daqp_update_ldp(DAQP_UPDATE_Rinv | DAQP_UPDATE_M | DAQP_UPDATE_v
                                | DAQP_UPDATE_d | DAQP_UPDATE_sense, &work, &qp);
                daqp_solve(&res, &work);
                sum += x[0];
            }
        printf("%.3f ", (now() - t0) / ((double)reps * n));
        t0 = now();
        for (k = 0; k < reps; ++k)
            for (i = 0; i < n; ++i) { recopt_allocate(TH[i], TQ[i], KK[i], &a); sum += a.p1; }
        printf("%.3f\n", (now() - t0) / ((double)reps * n));
    }
    fprintf(stderr, "%.17g\n", sum);
    return 0;
}
"""


def daqp_source(given: str | None, tmp: Path) -> Path:
    """A folder with DAQP's ``src/`` and ``include/``: the given one, or the installed
    version's sdist fetched with pip."""
    if given is None:
        from importlib.metadata import version

        v = version("daqp")
        subprocess.run([sys.executable, "-m", "pip", "download", f"daqp=={v}", "--no-binary",
                        "daqp", "--no-deps", "-d", str(tmp)], check=True)
        (sdist,) = glob.glob(str(tmp / "daqp-*.tar.gz"))
        with tarfile.open(sdist) as tar:
            tar.extractall(tmp, filter="data")
        root = tmp
    else:
        root = Path(given)
    for cand in [root, root / "csrc", *root.glob("*/csrc"), *root.glob("*")]:
        if (cand / "src" / "daqp.c").exists() and (cand / "include" / "api.h").exists():
            return cand
    raise SystemExit(f"no DAQP C source (src/daqp.c, include/api.h) under {root}")


def qp_data(model, alloc: Allocator, th, tq, kk) -> tuple[np.ndarray, np.ndarray]:
    """H (n, 4) row-major and f (n, 2) of each demand's QP, normalised as the backends do."""
    E, r = model.matrices(th)
    wt, wk = alloc.settings.weights
    d1, d2 = tq - r[:, 0], kk - r[:, 1]
    e11, e12, e21, e22 = E[:, 0, 0], E[:, 0, 1], E[:, 1, 0], E[:, 1, 1]
    q11 = wt * e11 * e11 + wk * e21 * e21
    q12 = wt * e11 * e12 + wk * e21 * e22
    q22 = wt * e12 * e12 + wk * e22 * e22
    b1 = wt * e11 * d1 + wk * e21 * d2
    b2 = wt * e12 * d1 + wk * e22 * d2
    s = 2.0 / np.maximum(q11, q22)
    return (np.stack([s * q11, s * q12, s * q12, s * q22], -1),
            np.stack([-s * b1, -s * b2], -1))


def python_times(model, th, tq, kk, H, F, repeats: int) -> dict[str, float]:
    """Median µs per call: each solver alone on precomputed data; recopt's whole call."""
    import daqp
    import quadprog
    from proxsuite import proxqp

    n = th.size
    lo, hi = np.full(2, 0.4), np.full(2, 6.0)
    Hs = [h.reshape(2, 2).copy() for h in H]
    Fs = [f.copy() for f in F]
    m = daqp.Model()
    sense = np.zeros(2, dtype=np.int32)
    m.setup(np.eye(2), np.zeros(2), np.zeros((0, 2)), hi, lo, sense)
    C = np.array([[1.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, -1.0]])
    b = np.array([0.4, 0.4, -6.0, -6.0])
    negF = [-f for f in Fs]
    qp = proxqp.dense.QP(2, 0, 0, True)
    for k, v in {"eps_abs": 1e-12, "eps_rel": 0.0, "check_duality_gap": True,
                 "eps_duality_gap_abs": 1e-12, "eps_duality_gap_rel": 0.0}.items():
        setattr(qp.settings, k, v)
    qp.init(np.eye(2), np.zeros(2), None, None, None, None, None, lo, hi,
            compute_preconditioner=False)
    qp_default = proxqp.dense.QP(2, 0, 0, True)  # ProxQP's own tolerances (eps_abs 1e-5)
    qp_default.init(np.eye(2), np.zeros(2), None, None, None, None, None, lo, hi)
    exact = Allocator(model)

    def t_daqp():
        for i in range(n):
            m.update(H=Hs[i], f=Fs[i], bupper=hi, blower=lo, sense=sense)
            m.solve()

    def t_quadprog():
        for i in range(n):
            quadprog.solve_qp(Hs[i], negF[i], C, b, 0)

    def t_proxsuite():
        for i in range(n):
            qp.update(H=Hs[i], g=Fs[i], l_box=lo, u_box=hi)
            qp.solve()

    def t_proxsuite_default():
        for i in range(n):
            qp_default.update(H=Hs[i], g=Fs[i], l_box=lo, u_box=hi)
            qp_default.solve()

    def t_exact():
        for i in range(n):
            exact.allocate(th[i], tq[i], kk[i])

    runs = {"DAQP (daqp.Model update + solve)": t_daqp,
            "quadprog (solve_qp)": t_quadprog,
            "ProxQP (dense QP update + solve; recopt's eps_abs 1e-12, duality gap)":
                t_proxsuite,
            "ProxQP at its default tolerances (eps_abs 1e-5: ~1e-5 bar off)":
                t_proxsuite_default,
            "recopt exact (whole allocate call)": t_exact}
    times: dict[str, list[float]] = {k: [] for k in runs}
    for _ in range(repeats):  # interleaved: a slow spell hits all alike
        for k, fn in runs.items():
            t0 = time.perf_counter()
            fn()
            times[k].append((time.perf_counter() - t0) / n * 1e6)
    return {k: float(np.median(v)) for k, v in times.items()}


def c_times(daqp_dir: Path, model, th, tq, kk, H, F, tmp: Path, passes: int,
            reps: int) -> tuple[dict[str, float], str]:
    """Median ns per call of the three C loops, and the agreement line."""
    cc = find_c_compiler()
    if cc is None:
        raise SystemExit("no C compiler")
    export_c(model, Allocator(model).settings, tmp, prefix="recopt")

    def fmt(a: np.ndarray) -> str:
        return ", ".join(repr(float(v)) for v in np.ravel(a))

    src = (_DRIVER.replace("@TH@", fmt(th)).replace("@TQ@", fmt(tq)).replace("@KK@", fmt(kk))
           .replace("@H@", fmt(H)).replace("@F@", fmt(F)).replace("@PASSES@", str(passes))
           .replace("@REPS@", str(reps)).replace("@LO@", "0.4").replace("@HI@", "6.0"))
    (tmp / "peers.c").write_text(src, encoding="utf-8")
    exe = tmp / "peers"
    daqp_c = sorted(str(p) for p in (daqp_dir / "src").glob("*.c"))
    subprocess.run([str(cc), "-std=c99", "-O2", "-ffp-contract=off", "-I",
                    str(daqp_dir / "include"), "-I", str(tmp), "-o", str(exe),
                    str(tmp / "peers.c"), str(tmp / "recopt.c"), *daqp_c, "-lm"],
                   check=True, capture_output=True)
    done = subprocess.run([str(exe)], check=True, capture_output=True, text=True)
    t = np.array([[float(x) for x in line.split()] for line in done.stdout.splitlines()])
    failed, maxdp = done.stderr.split("\n")[0].split()
    names = ("daqp_quadprog (QP data given; sets up, solves, frees)",
             "DAQP workspace reused (daqp_update_ldp + daqp_solve)",
             "recopt_allocate (whole call incl. model evaluation)")
    agree = f"DAQP's C failed on {failed} of {th.size}; max |Δp| against recopt's C {maxdp} bar"
    return {k: float(np.median(t[:, j])) for j, k in enumerate(names)}, agree


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--daqp-src", help="DAQP's C source (else the sdist, via pip)")
    ap.add_argument("--quick", action="store_true", help="small sizes, print only")
    ap.add_argument("--n", type=int, default=2000, help="demands (default 2000)")
    args = ap.parse_args(argv)
    n = 200 if args.quick else args.n
    model = fit(VirtualRig(virtual_srec(), seed=0).measure().torque_map)
    th, tq, kk, _ = demand_set(model, n, seed=0)
    alloc = Allocator(model)
    H, F = qp_data(model, alloc, th, tq, kk)
    info = machine_info()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    py = python_times(model, th, tq, kk, H, F, 3 if args.quick else 7)
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        src = daqp_source(args.daqp_src, tmp / "daqp")
        (tmp / "build").mkdir()
        ct, agree = c_times(src, model, th, tq, kk, H, F, tmp / "build",
                            5 if args.quick else 31, 2 if args.quick else 20)
    ref_py = py["recopt exact (whole allocate call)"]
    ref_c = ct["recopt_allocate (whole call incl. model evaluation)"]
    lines = ["# The strongest peers: DAQP, quadprog and ProxQP beside recopt", "",
             f"{n} demands on the fitted sREC model (half reachable, half not, a fifth at "
             "corners or edges), the box 0.4–6 bar, default weights; one run, one process "
             "per language. Medians over interleaved passes.", "",
             "| Python, per call | median µs | × recopt exact |", "|---|---:|---:|"]
    lines += [f"| {k} | {v:.2f} | {v / ref_py:.1f} |" for k, v in py.items()]
    lines += ["", "| C (one program, -O2 -ffp-contract=off), per call | median ns | "
              "× recopt_allocate |", "|---|---:|---:|"]
    lines += [f"| {k} | {v:.1f} | {v / ref_c:.1f} |" for k, v in ct.items()]
    lines += ["", f"Agreement: {agree}.", "",
              f"Machine: {info['cpu']}, {info['cores']} cores, Python {info['python']}, "
              f"numpy {info['numpy']}, numba {info['numba']}; {info['date']}; load average "
              f"{load:.1f} at the start (other processes share the cores: the absolute "
              "figures are slower than on an idle machine, the ratios less so). Generated by "
              "`python benchmarks/bench_peers.py` (DAQP's C from its pip sdist).", ""]
    report = "\n".join(lines)
    print(report)
    if not args.quick:
        RESULTS.write_text(report, encoding="utf-8")
        print(f"wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
