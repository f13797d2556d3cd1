"""The point-vortex convection kernel: vortex-pair evaluations per second, side by side.

Cases (same targets and sources, all in one run): the project's blocked kernel on 1 and 2 threads; a
straightforward numba double loop (complex arithmetic, target-outer) on 1 thread and parallel over
targets; a pure-numpy broadcast version. A pair is one target against one source (a vortex or an
image); a step with N free vortices evaluates 2 N^2 pairs. The machine bound: a pair costs one
division, so the CPUs x the divisions per second of one, measured in the same run by a loop of
packed divisions with nothing else but their loads and sum (as the compiler emits it for this CPU;
float64 and float32 apart). The bound printed before, cores x clock x 8 lanes / 16 cycles, assumed
one CPU's division throughput; the kernel exceeded it on a later one. Then whole section steps per
second at 150, 500, 2000 and 8000 vortices.
"""

from __future__ import annotations

import math
import os
import time

import numba
import numpy as np
from numba import njit, prange

from fmav_mujoco.aero import vortex_kernels as vk
from fmav_mujoco.aero.vortex2d import PlateState, VortexSection


def _naive(tz, d2, sz, sg, out):
    for j in prange(tz.size):
        s = 0.0 + 0.0j
        for k in range(sz.size):
            d = tz[j] - sz[k]
            s += sg[k] * d.conjugate() / (d.real * d.real + d.imag * d.imag + d2[j])
        out[j] = s


# distinct names: two dispatchers of one function would share (and clobber) one numba cache file
naive_serial = njit(cache=True)(vk._variant(_naive, "naive_serial"))
naive_parallel = njit(cache=True, parallel=True)(vk._variant(_naive, "naive_parallel"))


def numpy_pairs(tz, d2, sz, sg, out, chunk=256):
    for j0 in range(0, tz.size, chunk):
        d = tz[j0:j0 + chunk, None] - sz[None, :]
        out[j0:j0 + chunk] = np.sum(sg * d.conj() / (d.real**2 + d.imag**2 + d2[j0:j0 + chunk, None]), axis=1)


@njit(cache=True, fastmath=False, error_model="numpy")
def _divide_only(x, acc, passes):
    """acc_i += 1 / (x_i + shift_p) for passes p = 0 .. passes-1: one division per element and pass,
    beside it only the loads, store and adds of the sum (the denominator changes every pass, so no
    division can be hoisted). The numpy error model leaves out the zero test that would keep the loop
    scalar, as in the pair kernel; LLVM packs the divisions as it does there (vdivpd / vdivps on zmm
    here)."""
    one = x.dtype.type(1.0)  # a float64 literal would promote float32 rows to float64 division
    for p in range(passes):
        shift = x.dtype.type(0.1 + 0.125 * (p % 8))
        for i in range(x.size):
            acc[i] += one / (x[i] + shift)


def division_rate(dtype=np.float64, size: int = 1024, repeat_time: float = 0.05, repeats: int = 5) -> float:
    """Divisions per second on one core, float64 or float32: ``_divide_only`` over ``size`` elements
    (in L1 cache, random in [1, 2)), the best of ``repeats`` timed calls of at least ``repeat_time`` s
    each (a bound is the best the core does; a mean would fold the machine's noise into it). The
    loop's loads and adds share the core with the divisions, so on a machine where they and not the
    divider set the pace the bound is low; a kernel far below it is not division-bound."""
    x = (1.0 + np.random.default_rng(1).random(size)).astype(dtype)
    acc = np.zeros(size, dtype)
    _divide_only(x, acc, 1)
    passes = 64
    while True:  # passes enough for one call to take repeat_time
        t0 = time.perf_counter()
        _divide_only(x, acc, passes)
        if time.perf_counter() - t0 >= repeat_time:
            break
        passes *= 2
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        _divide_only(x, acc, passes)
        best = min(best, time.perf_counter() - t0)
    if not np.all(np.isfinite(acc)):
        raise RuntimeError("division benchmark produced a non-finite sum")
    return size * passes / best


def _rate(fn, pairs, min_time=0.3):
    fn()
    reps, t = 0, 0.0
    t0 = time.perf_counter()
    while t < min_time:
        fn()
        reps += 1
        t = time.perf_counter() - t0
    return reps * pairs / t


def run(quick: bool = False) -> dict[str, float]:
    n = 1000 if quick else 4000
    rng = np.random.default_rng(0)
    tz = rng.normal(size=n) + 1j * rng.normal(size=n)
    sz = np.concatenate([tz, 1.0 / tz.conj()])
    sg = np.concatenate([rng.normal(size=n), -rng.normal(size=n)])
    d2 = np.full(n, 1e-4)
    tx, ty = np.ascontiguousarray(tz.real), np.ascontiguousarray(tz.imag)
    sx, sy = np.ascontiguousarray(sz.real), np.ascontiguousarray(sz.imag)
    ox, oy = np.zeros(n), np.zeros(n)
    # the fast tier's single-precision pair sums (VortexAero(precision="single"))
    s2 = np.zeros(2 * n)  # the sources' own cores: none, as for the naive loops (only merged vortices have one)
    single = [a.astype(np.float32) for a in (tx, ty, d2, sx, sy, sg, s2)]
    ox32, oy32 = np.zeros(n, np.float32), np.zeros(n, np.float32)
    out = np.zeros(n, dtype=np.complex128)
    pairs = n * sz.size
    threads = numba.config.NUMBA_NUM_THREADS
    rates: dict[str, float] = {}
    used: dict[str, tuple[int, bool]] = {}  # a case's threads and whether it runs in float32

    def measure(name, fn, n_pairs, nt, f32=False, min_time=0.3):
        rates[name] = _rate(fn, n_pairs, min_time)
        used[name] = (nt, f32)

    for nt in sorted({1, min(2, threads)}):
        numba.set_num_threads(nt)
        measure(f"blocked kernel, {nt} thread(s)",
                lambda: vk.pair_sums(tx, ty, d2, sx, sy, sg, s2, n, 2 * n, ox, oy), pairs, nt)
        measure(f"blocked kernel, float32, {nt} thread(s)",
                lambda: vk.pair_sums(*single, n, 2 * n, ox32, oy32), pairs, nt, f32=True)
    numba.set_num_threads(threads)
    measure("naive numba loop, 1 thread", lambda: naive_serial(tz, d2, sz, sg, out), pairs, 1)
    measure(f"naive numba loop, parallel ({threads})", lambda: naive_parallel(tz, d2, sz, sg, out), pairs, threads)
    numpy_n = min(n, 1000)
    measure("pure numpy", lambda: numpy_pairs(tz[:numpy_n], d2[:numpy_n], sz, sg, out[:numpy_n]),
            numpy_n * sz.size, 1, min_time=0.2)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    div = {False: division_rate(np.float64), True: division_rate(np.float32)}
    print(f"\nvortex pair kernel: {n} targets x {sz.size} sources; machine bound, one division per pair: "
          f"{div[False]:.3g} float64 / {div[True]:.3g} float32 divisions/s on one core (measured) x {cores} CPUs")
    print(f"{'case':<36} {'pairs/s':>10} {'x naive 1 thread':>17} {'of bound':>9}")
    base = rates["naive numba loop, 1 thread"]
    for k, v in rates.items():
        nt, f32 = used[k]
        bound = min(nt, cores) * div[f32]
        print(f"{k:<36} {v:10.3g} {v / base:17.2f} {v / bound:9.2f}")
    print("(of bound: against the divisions per second of the CPUs the case runs on, in its precision; on a "
          "machine with two hardware threads per core the bound of two threads is too high)")

    print("\nsection steps per second (forward Euler, both edges shedding, no merging)")
    print(f"{'vortices':>9} {'steps/s':>10} {'pairs/s':>10}")
    for nv in (150, 500, 2000) if quick else (150, 500, 2000, 8000):
        sec = VortexSection(1.0, 0.01, lev="kutta", capacity=nv + 64)
        sec.start(PlateState(0j, -math.radians(30), -1 + 0j, 0.0))
        # a synthetic wake of nv vortices behind the plate
        sec.z[:nv] = 1.0 + 3 * rng.random(nv) + 1j * (rng.random(nv) - 0.5)
        sec.gam[:nv] = 0.01 * rng.normal(size=nv)
        sec.st[vk.S_N] = nv
        sec.st[vk.S_LAST_TE] = -1
        sec.st[vk.S_LAST_LE] = -1
        state = PlateState(-0.01 + 0j, -math.radians(30), -1 + 0j, 0.0)
        z0, g0, st0 = sec.z.copy(), sec.gam.copy(), sec.st.copy()

        def one_step():
            sec.z[:], sec.gam[:], sec.st[:] = z0, g0, st0
            sec._kin = PlateState(0j, -math.radians(30), -1 + 0j, 0.0).as_array()
            sec.step(state)

        sps = _rate(one_step, 1, min_time=0.3)
        print(f"{nv:9d} {sps:10.1f} {sps * 2 * (nv + 2) ** 2:10.3g}")
    return rates


if __name__ == "__main__":
    run()
