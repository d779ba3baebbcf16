"""The compiled kernels behind :mod:`reference.fused` (numba; imported only when used).

Kept apart so that ``import reference`` never imports numba: :mod:`reference.fused` imports
this module on the first call, and says how to install numba if it is missing.
"""

from __future__ import annotations

import os

# numba's default OpenMP layer lets idle threads spin after each parallel loop. On these
# 2-core machines the spinning thread competed with the next sweep: a 2-thread sweep of
# the 10^5-state benchmark MDP took 24 ms against 8 ms on one thread, and 2.5 ms with
# passive waiting. setdefault: a user's own setting wins; it has an effect only if no
# OpenMP runtime is loaded yet in this process.
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

import numba  # noqa: E402
import numpy as np  # noqa: E402
from llvmlite import ir  # noqa: E402
from numba import prange, types  # noqa: E402
from numba.core import cgutils  # noqa: E402
from numba.extending import intrinsic  # noqa: E402

#: How far ahead of the current nonzero the sweep asks for P's data and indices, in
#: nonzeros: 1024 nonzeros are 8 KiB of data and 4 KiB of uint32 indices, about 32 states of
#: the benchmark MDP (4 actions, 8 successors). Without it the hardware prefetcher fell
#: behind the two streams while the random reads of V kept the core's misses busy: timed in
#: turns on the 2-core machine, a sweep of the 10^6-state benchmark MDP took 20.6-21.0 ms
#: without and 14.6 ms with (10^5 states: 2.04 ms and 1.26-1.31 ms); 256 and 4096 did no
#: better than 1024.
PREFETCH_AHEAD = 1024

#: Bytes per cache line on x86-64 and on ARM's Neoverse cores.
_LINE = 64


@intrinsic
def _prefetch(typingctx, arr, index):
    """Ask the cache for the line holding ``arr[index]`` (LLVM's ``llvm.prefetch``, a read,
    kept in every cache level). A hint only: it never faults and changes no value."""
    sig = types.void(arr, index)

    def codegen(context, builder, signature, args):
        array = context.make_array(signature.args[0])(context, builder, args[0])
        byte_ptr = ir.IntType(8).as_pointer()
        address = builder.bitcast(builder.gep(array.data, [args[1]]), byte_ptr)
        i32 = ir.IntType(32)
        fn = cgutils.get_or_insert_function(
            builder.module,
            ir.FunctionType(ir.VoidType(), [byte_ptr, i32, i32, i32]),
            "llvm.prefetch.p0i8",
        )
        # rw = 0 (read), locality = 3 (keep), cache type = 1 (data)
        builder.call(fn, [address, i32(0), i32(3), i32(1)])
        return context.get_dummy_value()

    return sig, codegen


@numba.njit(inline="always", nogil=True)
def _prefetch_ahead(  # pragma: no cover - compiled
    data: np.ndarray, indices: np.ndarray, start: int, stop: int
) -> None:
    """Prefetch the lines of data[start:stop] and indices[start:stop] (clipped to the arrays)."""
    stop = min(stop, data.size)
    for j in range(start, stop, _LINE // data.itemsize):
        _prefetch(data, j)  # type: ignore[call-arg]  # numba's intrinsic drops typingctx
    for j in range(start, stop, _LINE // indices.itemsize):
        _prefetch(indices, j)  # type: ignore[call-arg]


@numba.njit(parallel=True, cache=True, nogil=True)
def sweep_kernel(  # pragma: no cover - compiled; pinned by tests/test_fused_sweep.py
    data: np.ndarray,
    indices: np.ndarray,
    indptr: np.ndarray,
    R: np.ndarray,
    gamma: float,
    V: np.ndarray,
    V_new: np.ndarray,
    policy: np.ndarray,
    want_policy: bool,
    n_chunks: int,
) -> float:
    """One fused Bellman optimality sweep over the CSR rows of P; returns ||V_new - V||_inf.

    For each state s (in ``n_chunks`` contiguous blocks of states, run in parallel), the A
    rows s*A .. s*A + A - 1 are read once: Q(s, a) = R(s, a) + sum_j data[j] (gamma V)[indices[j]]
    summed in storage order from 0, as scipy's CSR product sums ``P @ (gamma * V)``, so each
    Q(s, a) has the same bits as :func:`reference.bellman.lookahead`'s. V_new(s) = max_a Q(s, a)
    (the first best action on ties, as ``np.argmax``, written to ``policy`` if ``want_policy``),
    and each block keeps the largest |V_new(s) - V(s)| it saw; the blocks' maxima are reduced
    at the end. Before its rows, each state asks the cache for the lines of data and indices
    that the rows ``PREFETCH_AHEAD`` nonzeros on will read (a hint: no value changes).
    """
    S, A = R.shape
    size = (S + n_chunks - 1) // n_chunks
    block_residual = np.zeros(n_chunks)
    for c in prange(n_chunks):
        residual = 0.0
        for s in range(c * size, min(S, (c + 1) * size)):
            # the lines of P that state s + ~32 will read: asked for now, read then
            _prefetch_ahead(
                data,
                indices,
                indptr[s * A] + PREFETCH_AHEAD,
                indptr[(s + 1) * A] + PREFETCH_AHEAD,
            )
            best = -np.inf
            best_a = 0
            for a in range(A):
                row = s * A + a
                acc = 0.0
                for j in range(indptr[row], indptr[row + 1]):
                    acc += data[j] * (gamma * V[indices[j]])
                q = acc + R[s, a]
                # strictly: the first best action stays (np.argmax's ties)
                better = q > best
                # selects, not branches: a mispredicted
                best_a = a if better else best_a
                # branch per action costs more than the row
                best = q if better else best
            V_new[s] = best
            if want_policy:
                policy[s] = best_a
            residual = max(residual, abs(best - V[s]))
        block_residual[c] = residual
    return block_residual.max()


def num_threads() -> int:
    """The number of threads numba runs a parallel loop on (``numba.set_num_threads``)."""
    return int(numba.get_num_threads())
