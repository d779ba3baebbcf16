"""Planning-at-scale benchmark: ``make bench`` (not collected by pytest: not a test_*.py file).

Every figure is a ratio or a growth rate measured side by side in this one process, so the
machine's speed cancels out:

1. one value-iteration sweep vs one raw CSR product ``P @ V`` on the same random sparse MDP
   (S = 10^5, A = 4, 8 successors per (s, a)); target <= 1.3x;
2. our sweep vs pymdptoolbox 4.0b3's ValueIteration sweep on the same matrices (target:
   ours >= 1.5x faster), and the set-up time of both as S grows;
3. the reference vs the notes' dictionary-and-loop value iteration on the 5x5 GridWorld
   and on a 100x100 grid;
4. a full solve to tol 1e-6 with gamma = 0.95 at S = 10^6 (A = 4, 8 successors): seconds
   and peak memory as a multiple of the bytes of P (targets: < 120 s, < 2.5x);
5. seconds per sweep for S = 10^3 ... 10^6 and the fitted growth exponent (target ~1);
6. the memory limit: the machine's memory bandwidth (a STREAM triad, in numpy and in numba
   on one and on all threads), the bytes a sweep must move, and the fused sweep of
   ``reference.fused`` (one compiled pass over P on every core) against one raw
   single-threaded CSR product at 10^5 and 10^6 states (target <= 1.0x), its achieved
   bandwidth (target >= 50% of the triad's) and its growth exponent from 10^4 to 10^6
   states (target: no worse than the raw product's).

Run ``python tests/bench_planning.py --quick`` for a smaller version (S <= 10^5).
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp

import reference as ref
import reference.fused as ref_fused
from reference import TabularMDP
from reference.envs import notes_gridworld


def best_of(fn: Callable[[], Any], repeats: int = 7) -> float:
    """The fastest of ``repeats`` timings of fn() in seconds (the least disturbed run)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def seconds_per_sweep(mdp: TabularMDP, sweeps: int = 20) -> float:
    """Seconds per sweep of ``value_iteration`` itself: exactly ``sweeps`` sweeps are run (a
    tolerance too small to stop earlier, then the ValueError for max_iterations)."""

    def run() -> None:
        try:
            ref.value_iteration(mdp, tol=1e-300, max_iterations=sweeps)
        except ValueError:
            pass

    return best_of(run, repeats=3) / sweeps


def raw_product_seconds(mdp: TabularMDP) -> float:
    P, V = mdp.P_matrix, np.random.default_rng(0).random(mdp.n_states)
    return best_of(lambda: P @ V, repeats=15)


def bytes_of(P: Any) -> int:
    return int(P.data.nbytes + P.indices.nbytes + P.indptr.nbytes)


# ---------------------------------------------------------------------- the notes' version
def dict_model(
    mdp: TabularMDP,
) -> tuple[dict[int, dict[int, list[tuple[float, int]]]], dict[int, dict[int, float]]]:
    """The MDP as the notes' dictionaries: P[s][a] = [(p, s'), ...], R[s][a]."""
    P2 = mdp.to_sparse().P_matrix
    A = mdp.n_actions
    P: dict[int, dict[int, list[tuple[float, int]]]] = {}
    R: dict[int, dict[int, float]] = {}
    for s in range(mdp.n_states):
        P[s], R[s] = {}, {}
        for a in range(A):
            lo, hi = P2.indptr[s * A + a], P2.indptr[s * A + a + 1]
            P[s][a] = list(
                zip(P2.data[lo:hi].tolist(), P2.indices[lo:hi].tolist(), strict=True)
            )
            R[s][a] = float(mdp.R[s, a])
    return P, R


def dict_loop_sweep(P: dict, R: dict, V: dict, gamma: float) -> dict:
    """One sweep of value iteration written with dictionaries and loops."""
    new = {}
    for s in P:
        new[s] = max(R[s][a] + gamma * sum(p * V[t] for p, t in P[s][a]) for a in P[s])
    return new


def dict_loop_seconds_per_sweep(mdp: TabularMDP, sweeps: int = 5) -> float:
    P, R = dict_model(mdp)
    V = {s: 0.0 for s in P}

    def run() -> None:
        W = V
        for _ in range(sweeps):
            W = dict_loop_sweep(P, R, W, mdp.gamma)

    return best_of(run, repeats=3) / sweeps


# ---------------------------------------------------------------------- pymdptoolbox
def pymdptoolbox_sweep_seconds(mdp: TabularMDP, sweeps: int = 20) -> float | None:
    """Seconds per iteration of pymdptoolbox's ValueIteration.run loop on the same matrices.

    pymdptoolbox's constructor validates a sparse P by building dense (S, S) arrays, which
    needs S^2 * 8 bytes (75 GB at S = 10^5), so the object is assembled directly with the
    attributes its constructor would set; the timed loop is the library's own ``run``.
    """
    try:
        import mdptoolbox.mdp as mdp_toolbox
    except ImportError:
        return None
    A = mdp.n_actions
    P2 = mdp.P_matrix
    vi = object.__new__(mdp_toolbox.ValueIteration)
    vi.S, vi.A, vi.discount = mdp.n_states, A, mdp.gamma
    vi.P = tuple(sp.csr_matrix(P2[a::A]) for a in range(A))
    vi.R = tuple(np.ascontiguousarray(mdp.R[:, a]) for a in range(A))
    vi.verbose, vi.max_iter, vi.thresh, vi.epsilon = False, sweeps, 0.0, 1e-300

    def run() -> None:
        vi.V, vi.iter = np.zeros(mdp.n_states), 0
        vi.run()

    return best_of(run, repeats=3) / sweeps


def pymdptoolbox_setup_seconds(mdp: TabularMDP) -> float | None:
    try:
        import mdptoolbox.mdp as mdp_toolbox
    except ImportError:
        return None
    A = mdp.n_actions
    P = [sp.csr_matrix(mdp.P_matrix[a::A]) for a in range(A)]
    start = time.perf_counter()
    mdp_toolbox.ValueIteration(P, mdp.R, mdp.gamma, epsilon=1e-6)
    return time.perf_counter() - start


def our_setup_seconds(mdp: TabularMDP) -> float:
    start = time.perf_counter()
    TabularMDP(mdp.P_matrix, mdp.R, mdp.gamma)
    return time.perf_counter() - start


# ---------------------------------------------------------------------- the memory limit
def paired_best(fns: dict[str, Callable[[], Any]], rounds: int = 9) -> dict[str, float]:
    """The fastest time of each fn, timed in turns (one call of each per round), so that a
    slow spell of a shared machine hits all of them and not only the one running then."""
    best = {name: np.inf for name in fns}
    for _ in range(rounds):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - start)
    return best


def _with_threads(fn: Callable[[], Any], threads: int) -> Callable[[], Any]:
    """fn run on ``threads`` numba threads (restoring the previous number after)."""
    import numba

    def run() -> Any:
        before = numba.get_num_threads()
        numba.set_num_threads(threads)
        try:
            return fn()
        finally:
            numba.set_num_threads(before)

    return run


def triad_functions(n: int = 2**25) -> tuple[dict[str, Callable[[], Any]], int]:
    """STREAM's triad a = b + s c on arrays of n doubles, as functions to time, and the bytes
    one triad moves.

    n = 2^25 makes each array 256 MiB, eight times the 32 MiB L3 cache of these machines.
    The bytes are counted as STREAM counts them, 3 * 8 * n per triad (two arrays read, one
    written; the cache's write-allocate read of a is not counted). numpy needs two passes
    (s c into a, then a += b), so its figure understates the machine; the numba triad is one
    pass, on one thread and on all of them. Returns ({"numpy": ..., "numba, 1 thread": ...,
    "numba, N threads": ...}, bytes); with numba missing, only numpy's.
    """
    a, b, c = np.zeros(n), np.ones(n), np.full(n, 2.0)

    def numpy_triad() -> None:
        np.multiply(c, 3.0, out=a)
        np.add(a, b, out=a)

    fns: dict[str, Callable[[], Any]] = {"numpy": numpy_triad}
    if ref_fused.numba_available():
        kernel = _triad_kernel()
        kernel(a, b, c, 3.0)  # compile
        threads = _numba_threads()
        fns["numba, 1 thread"] = _with_threads(lambda: kernel(a, b, c, 3.0), 1)
        fns[f"numba, {threads} threads"] = lambda: kernel(a, b, c, 3.0)
    return fns, 3 * 8 * n


def _numba_threads() -> int:
    import numba

    return int(numba.get_num_threads())


def _triad_kernel() -> Callable[..., None]:
    import numba

    @numba.njit(parallel=True, nogil=True)
    def triad(a: np.ndarray, b: np.ndarray, c: np.ndarray, scalar: float) -> None:
        for i in numba.prange(a.size):
            a[i] = b[i] + scalar * c[i]

    return triad


@functools.cache
def _gather_kernel() -> Callable[..., float]:
    import numba

    @numba.njit(parallel=True, nogil=True)
    def gather(V: np.ndarray, indices: np.ndarray, n_chunks: int) -> float:
        size = (indices.size + n_chunks - 1) // n_chunks
        sums = np.zeros(n_chunks)
        for c in numba.prange(n_chunks):
            total = 0.0
            for j in range(c * size, min(indices.size, (c + 1) * size)):
                total += V[indices[j]]
            sums[c] = total
        return sums.sum()

    return gather


def gather_function(mdp: TabularMDP) -> Callable[[], Any]:
    """The random reads of a sweep alone: sum V[indices[j]] over P's column indices, on all
    threads, with no data, R or max (compiled before it is returned). A diagnosis: no sweep
    of ``mdp`` reads V at its successors faster than this, however it streams the rest."""
    indices = ref_fused._CSR(mdp).indices
    V = np.random.default_rng(0).random(mdp.n_states)
    kernel = _gather_kernel()
    chunks = 4 * _numba_threads()
    kernel(V, indices, chunks)  # compile
    return lambda: kernel(V, indices, chunks)


def sweep_bytes(mdp: TabularMDP) -> int:
    """The bytes one sweep must move: P's data, indices and indptr, R, V and V_new.

    V is counted once, S * 8 bytes: a lower bound (each value of V read once; the gathers
    V[indices] may read a value many times, and each from its own cache line, when V does
    not stay in the cache). So the bandwidth a sweep achieves, these bytes over its time,
    is a lower bound too.
    """
    S, SA = mdp.n_states, mdp.n_states * mdp.n_actions
    return bytes_of(mdp.P_matrix) + SA * 8 + 2 * S * 8


def raw_product_bytes(mdp: TabularMDP) -> int:
    """The bytes of one raw product P @ V: P, V once (a lower bound, as above) and the SA results."""
    S, SA = mdp.n_states, mdp.n_states * mdp.n_actions
    return bytes_of(mdp.P_matrix) + S * 8 + SA * 8


def neighbour_mdp(mdp: TabularMDP) -> TabularMDP:
    """``mdp`` with the successors of state s moved to s, s+1, ..., s+k-1 (mod S): the same
    probabilities, rewards and number of nonzeros, but reads of V that the cache serves.

    A diagnosis, not a benchmark model: its sweep moves the same bytes as ``mdp``'s, so the
    difference between the two is what the random reads of V cost.
    """
    P = mdp.P_matrix
    S = mdp.n_states
    rows = np.repeat(np.arange(P.shape[0]), np.diff(P.indptr))
    # position of each nonzero within its row
    offset = np.arange(P.nnz) - P.indptr[rows]
    indices = ((rows // mdp.n_actions + offset) % S).astype(P.indices.dtype)
    return TabularMDP(
        sp.csr_array((P.data, indices, P.indptr), shape=P.shape), mdp.R, mdp.gamma
    )


def memory_limit(
    mdp: TabularMDP,
    sweeps: int = 10,
    rounds: int = 7,
    also: dict[str, Callable[[], Any]] | None = None,
) -> dict[str, float]:
    """Seconds of one raw product, one readable sweep and one fused sweep (all threads and
    one), timed in turns; each sweep time is that of ``sweeps`` sweeps of value iteration
    itself, divided by ``sweeps``. The functions of ``also`` (the triads) are timed in the
    same turns, one call each, so that the machine's state (a shared host, where the
    hypervisor puts the two cores) is the same for the sweeps and for their limit."""
    P, V = mdp.P_matrix, np.random.default_rng(0).random(mdp.n_states)

    def fused() -> None:
        try:
            ref_fused.fused_value_iteration(mdp, tol=1e-300, max_iterations=sweeps)
        except ValueError:
            pass

    def readable() -> None:
        try:
            ref.value_iteration(mdp, tol=1e-300, max_iterations=sweeps)
        except ValueError:
            pass

    fused()  # compile (or load numba's cache) before timing
    fns: dict[str, Callable[[], Any]] = {
        "raw": lambda: [P @ V for _ in range(sweeps)],
        "readable": readable,
        "fused": fused,
        "fused, 1 thread": _with_threads(fused, 1),
    }
    calls = {name: sweeps for name in fns}
    for name, fn in (also or {}).items():
        fns[name], calls[name] = fn, 1
    return {name: t / calls[name] for name, t in paired_best(fns, rounds).items()}


# ---------------------------------------------------------------------- the measurements
def growth_exponent(sizes: list[int], seconds: list[float]) -> float:
    """Slope of log(seconds) against log(size): 1 means linear growth."""
    return float(np.polyfit(np.log(sizes), np.log(seconds), 1)[0])


def scaling(sizes: list[int]) -> list[tuple[int, float, float]]:
    """(S, seconds per sweep, seconds per raw product) for random sparse MDPs of each size."""
    rows = []
    for S in sizes:
        mdp = ref.random_sparse_mdp(S, 4, 8, np.random.default_rng(S))
        rows.append(
            (
                S,
                seconds_per_sweep(mdp, sweeps=10 if S >= 10**6 else 20),
                raw_product_seconds(mdp),
            )
        )
    return rows


def full_solve(S: int) -> dict[str, float]:
    """Build, then solve to tol 1e-6 with gamma = 0.95, tracing memory (tracemalloc sees
    numpy's and scipy's allocations)."""
    tracemalloc.start()
    start = time.perf_counter()
    mdp = ref.random_sparse_mdp(S, 4, 8, np.random.default_rng(0), gamma=0.95)
    build_seconds = time.perf_counter() - start
    _, build_peak = tracemalloc.get_traced_memory()
    tracemalloc.reset_peak()
    base, _ = tracemalloc.get_traced_memory()
    start = time.perf_counter()
    sol = ref.value_iteration(mdp, tol=1e-6)
    solve_seconds = time.perf_counter() - start
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    P_bytes = bytes_of(mdp.P_matrix)
    return {
        "S": S,
        "sweeps": sol.iterations,
        "build_seconds": build_seconds,
        "solve_seconds": solve_seconds,
        "P_bytes": P_bytes,
        "solve_peak_over_P": peak / P_bytes,  # everything alive at the peak, P included
        "solve_extra_over_P": (peak - base) / P_bytes,
        "build_peak_over_P": build_peak / P_bytes,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="sizes up to 10^5 only")
    args = parser.parse_args(argv)
    big = 10**5 if args.quick else 10**6
    lines: list[tuple[str, str, str, str]] = []

    print("1. sweep vs raw CSR product (S = 10^5, A = 4, 8 successors)")
    mdp = ref.random_sparse_mdp(10**5, 4, 8, np.random.default_rng(0), gamma=0.95)
    sweep, raw = seconds_per_sweep(mdp), raw_product_seconds(mdp)
    lines.append(
        ("sweep / raw P @ V", f"{sweep / raw:.2f}x", "<= 1.3x", _ok(sweep / raw <= 1.3))
    )
    print(f"   sweep {sweep * 1e3:.2f} ms, raw product {raw * 1e3:.2f} ms")

    print("2. vs pymdptoolbox 4.0b3")
    theirs = pymdptoolbox_sweep_seconds(mdp)
    if theirs is None:
        lines.append(
            ("pymdptoolbox sweep / ours", "not installed", ">= 1.5x", "skipped")
        )
    else:
        lines.append(
            (
                "pymdptoolbox sweep / ours",
                f"{theirs / sweep:.2f}x",
                ">= 1.5x",
                _ok(theirs / sweep >= 1.5),
            )
        )
        print(f"   pymdptoolbox {theirs * 1e3:.2f} ms per sweep")
        setup_sizes = [1000, 2000, 4000]
        ours_t, theirs_t = [], []
        for S in setup_sizes:
            small = ref.random_sparse_mdp(S, 4, 8, np.random.default_rng(S))
            ours_t.append(best_of(lambda small=small: our_setup_seconds(small), 3))
            theirs_t.append(pymdptoolbox_setup_seconds(small) or np.nan)
            ours_ms, theirs_ms = ours_t[-1] * 1e3, theirs_t[-1] * 1e3
            print(
                f"   set-up at S = {S}: ours {ours_ms:.2f} ms, pymdptoolbox {theirs_ms:.1f} ms"
            )
        e_ours, e_theirs = (
            growth_exponent(setup_sizes, ours_t),
            growth_exponent(setup_sizes, theirs_t),
        )
        lines.append(
            (
                "set-up growth exponent, ours",
                f"{e_ours:.2f}",
                "~1 (linear)",
                _ok(e_ours < 1.3),
            )
        )
        lines.append(
            (
                "set-up growth exponent, pymdptoolbox",
                f"{e_theirs:.2f}",
                "(for comparison)",
                "",
            )
        )

    print("3. vs the notes' dictionary-and-loop value iteration")
    for name, small in (
        ("5x5 GridWorld", notes_gridworld().mdp),
        ("100x100 grid", ref.grid_world_mdp(100, 100, slip=0.2, gamma=0.95)),
    ):
        loop, ours = (
            dict_loop_seconds_per_sweep(small),
            seconds_per_sweep(small, sweeps=50),
        )
        lines.append(
            (f"dict-and-loop / ours, {name}", f"{loop / ours:.0f}x", "(speed-up)", "")
        )

    print(f"4. full solve at S = {big}, tol 1e-6, gamma 0.95")
    solve = full_solve(big)
    mib = solve["P_bytes"] / 2**20
    print(
        f"   {solve['sweeps']} sweeps; build {solve['build_seconds']:.1f} s; P is {mib:.0f} MiB"
    )
    lines.append(
        (
            f"full solve seconds (S = {big})",
            f"{solve['solve_seconds']:.1f} s",
            "< 120 s",
            _ok(solve["solve_seconds"] < 120),
        )
    )
    lines.append(
        (
            "solve peak memory / bytes of P",
            f"{solve['solve_peak_over_P']:.2f}x",
            "< 2.5x",
            _ok(solve["solve_peak_over_P"] < 2.5),
        )
    )
    lines.append(
        (
            "build peak memory / bytes of P",
            f"{solve['build_peak_over_P']:.2f}x",
            "(construction)",
            "",
        )
    )

    print("5. scaling")
    sizes = [10**3, 10**4, 10**5] + ([10**6] if not args.quick else [])
    rows = scaling(sizes)
    for S, s_sweep, s_raw in rows:
        print(
            f"   S = {S:>8}: {s_sweep * 1e3:9.3f} ms per sweep ({s_sweep / s_raw:.2f}x raw)"
        )
    exponent = growth_exponent([r[0] for r in rows][1:], [r[1] for r in rows][1:])
    lines.append(
        (
            "sweep time growth exponent (S >= 10^4)",
            f"{exponent:.2f}",
            "~1",
            _ok(0.8 <= exponent <= 1.2),
        )
    )
    # The raw product's own exponent shows what the memory hierarchy adds: once V no longer
    # fits in cache, its random gathers make every sparse product superlinear in S.
    raw_exponent = growth_exponent([r[0] for r in rows][1:], [r[2] for r in rows][1:])
    lines.append(
        (
            "raw product growth exponent (S >= 10^4)",
            f"{raw_exponent:.2f}",
            "(the limit)",
            "",
        )
    )

    print("6. the memory limit: bandwidth, bytes per sweep, the fused sweep")
    if not ref_fused.numba_available():
        print(
            "   numba is not installed (pip install numba): the fused sweep is skipped"
        )
        lines.append(
            ("fused sweep (reference.fused)", "no numba", "<= 1.0x raw", "skipped")
        )
    else:
        memory_limit_section(
            lines, [10**4, 10**5] + ([10**6] if not args.quick else [])
        )

    width = max(len(r[0]) for r in lines)
    print()
    print(f"{'measure':<{width}}  {'measured':>13}  {'target':<16}  result")
    for name, value, target, result in lines:
        print(f"{name:<{width}}  {value:>13}  {target:<16}  {result}")
    return 0


def memory_limit_section(
    lines: list[tuple[str, str, str, str]], sizes: list[int]
) -> None:
    """Section 6 of :func:`main`: prints its measurements and adds its rows to ``lines``."""
    triads, triad_bytes = triad_functions()
    print(
        "   the machine's bandwidth, STREAM's triad, is timed in turns with the sweeps of each "
        "size; the largest triad is the limit"
    )
    rows = []
    for S in sizes:
        mdp = ref.random_sparse_mdp(S, 4, 8, np.random.default_rng(S), gamma=0.95)
        t = memory_limit(
            mdp,
            sweeps=5 if S >= 10**6 else 10,
            also={**triads, "gather": gather_function(mdp)},
        )
        bandwidth = {name: triad_bytes / t[name] for name in triads}
        limit_name = max(bandwidth, key=lambda name: bandwidth[name])
        limit = bandwidth[limit_name]
        moved, raw_moved = sweep_bytes(mdp), raw_product_bytes(mdp)
        rows.append((S, t, limit))
        print(
            f"   S = {S:>8}: STREAM triad "
            + ", ".join(f"{name} {bw / 1e9:.1f} GB/s" for name, bw in bandwidth.items())
        )
        print(
            f"   {'':>14}{moved / 2**20:6.1f} MiB per sweep; ms per raw P @ V {t['raw'] * 1e3:8.2f}, "
            f"readable sweep {t['readable'] * 1e3:8.2f}, fused {t['fused'] * 1e3:8.2f} "
            f"(1 thread {t['fused, 1 thread'] * 1e3:8.2f})"
        )
        print(
            f"   {'':>14}bandwidth, % of the triad's ({limit_name}): "
            f"raw {raw_moved / t['raw'] / limit:4.0%}, "
            f"readable {moved / t['readable'] / limit:4.0%}, fused {moved / t['fused'] / limit:4.0%} "
            f"(1 thread {moved / t['fused, 1 thread'] / limit:4.0%})"
        )
        if S >= 10**5:
            ratio = t["fused"] / t["raw"]
            lines.append(
                (
                    f"fused sweep / raw P @ V (S = {S})",
                    f"{ratio:.2f}x",
                    "<= 1.0x",
                    _ok(ratio <= 1.0),
                )
            )
            lines.append(
                (
                    f"readable sweep / raw P @ V (S = {S})",
                    f"{t['readable'] / t['raw']:.2f}x",
                    "(for comparison)",
                    "",
                )
            )
    big_S, big, limit = rows[-1]
    big_mdp = ref.random_sparse_mdp(
        big_S, 4, 8, np.random.default_rng(big_S), gamma=0.95
    )
    mdp_bytes = sweep_bytes(big_mdp)
    fraction = mdp_bytes / big["fused"] / limit
    near = memory_limit(
        neighbour_mdp(big_mdp), sweeps=5 if big_S >= 10**6 else 10, also=triads
    )
    near_limit = max(triad_bytes / near[name] for name in triads)
    near_fraction = mdp_bytes / near["fused"] / near_limit
    print(
        f"   diagnosis at S = {big_S}: successors s, ..., s+7 instead of random ones (same bytes): "
        f"fused {near['fused'] * 1e3:.2f} ms, {near_fraction:.0%} of the triad's bandwidth"
    )
    floor = big["gather"]
    print(
        f"   diagnosis at S = {big_S}: the random reads of V alone (sum of V over P's indices) "
        f"take {floor * 1e3:.2f} ms, {floor / big['fused']:.0%} of the fused sweep's time; "
        f"a sweep that took only that long would move {mdp_bytes / floor / limit:.0%} "
        "of the triad's bandwidth"
    )
    lines.append(
        (
            f"fused sweep bandwidth / triad's (S = {big_S})",
            f"{fraction:.0%}",
            ">= 50%",
            _ok(fraction >= 0.5),
        )
    )
    lines.append(
        (
            f"  the same, successors s..s+7 (S = {big_S})",
            f"{near_fraction:.0%}",
            "(diagnosis)",
            "",
        )
    )
    lines.append(
        (
            f"  the random reads of V alone, as a sweep (S = {big_S})",
            f"{mdp_bytes / floor / limit:.0%}",
            "(diagnosis)",
            "",
        )
    )
    lines.append(
        (
            f"readable sweep bandwidth / triad's (S = {big_S})",
            f"{mdp_bytes / big['readable'] / limit:.0%}",
            "(for comparison)",
            "",
        )
    )
    S_fit = [r[0] for r in rows]
    e_fused = growth_exponent(S_fit, [r[1]["fused"] for r in rows])
    e_raw = growth_exponent(S_fit, [r[1]["raw"] for r in rows])
    span = f"{S_fit[0]:.0e}-{S_fit[-1]:.0e}".replace("e+0", "e")
    lines.append(
        (
            f"fused sweep growth exponent ({span})",
            f"{e_fused:.2f}",
            f"<= raw's {e_raw:.2f}",
            _ok(e_fused <= e_raw),
        )
    )
    lines.append(
        (f"raw product growth exponent ({span})", f"{e_raw:.2f}", "(same run)", "")
    )


def _ok(flag: bool) -> str:
    return "met" if flag else "MISSED"


if __name__ == "__main__":
    sys.exit(main())
