"""The lifted engine: the closed-loop recursion ``z_{k+1} = A z_k + F_1 w_{k+1} +
F_0 w_k`` evaluated a block of steps at a time with matrix products.
"""

from __future__ import annotations

import numpy as np

from .validation import (
    check_finite_array,
)

__all__ = ["lifted_recursion", "UNSTABLE_RADIUS", "lifted_operators",
           "lifted_recursion_cases", "step_recursion", "recursion", "RECURSION_ENGINES",
           "LIFTED_MAX_STATES", "LIFTED_MAX_STATES_CASES", "step_recursion_inputs"]


#: Spectral radius above which a closed loop counts as unstable.  The
#: AMD's rigid-body pole sits at z = 1; 1e-6 of growth a step is a factor
#: 1.003 over El Centro, far from the overflow of a truly unstable loop.
UNSTABLE_RADIUS = 1.0 + 1e-6

#: Steps per block of :func:`lifted_recursion`.  16 keeps each matrix
#: product below the size at which OpenBLAS starts threads: on a busy
#: 2-core machine a threaded 1e6-flop product can take 50x longer.
_BLOCK = 16

#: Systems lifted together by :func:`lifted_recursion` (see there).
RECURSION_CHUNK = 16


def _powers(A: np.ndarray, L: int) -> np.ndarray:
    """``A^0 .. A^L`` for a stack ``A`` (N, n, n) -> (N, L+1, n, n)."""
    N, n, _ = A.shape
    powers = np.empty((N, L + 1, n, n))
    powers[:, 0] = np.eye(n)
    powers[:, 1] = A
    # By doubling, A^(j+m) = A^j A^m for j = 1..m: one batched product per
    # doubling rather than one per power (the overhead of 16 small calls is
    # most of their cost).
    m = 1
    while m < L:
        top = min(2 * m, L)
        np.matmul(powers[:, 1:top - m + 1], powers[:, m:m + 1], out=powers[:, m + 1:top + 1])
        m = top
    return powers


def _pick(array: np.ndarray, index: np.ndarray | None) -> np.ndarray:
    return array if index is None else array[index]


def _scan_powers(ops: dict, count: int) -> list:
    """``(A_L^(2^j))ᵀ`` (S, n, n) for ``j < count``, squared once per ``ops`` and kept."""
    powers = ops.get("scan_powers") or [ops["A_L"].transpose(0, 2, 1)]
    if len(powers) < count:
        # A new list, stored whole: threads that share ``ops`` never see a
        # list being extended.
        powers = list(powers)
        while len(powers) < count:
            powers.append(powers[-1] @ powers[-1])
        ops["scan_powers"] = powers
    return powers[:count]


def _vector_recursion(ops: dict, index: np.ndarray | None, g: np.ndarray, s0: np.ndarray
                      ) -> np.ndarray:
    """``s[k+1] = M s[k] + g[k]``, ``s[0] = s0``, ``M = A_L``: returns ``s[0..K]``, (N, K+1, n).

    ``M`` of the systems ``index`` (None: every system of ``ops``, in order).
    A Hillis-Steele prefix scan: with ``y = [s0, g[0], ..., g[K-1]]``, the
    pass ``d = 2^j`` adds ``M^d y[k-d]`` to every ``y[k]`` (k >= d), so
    after ``ceil(log2(K+1))`` passes ``y[k] = s[k]``.  Each pass is one
    batched product (each system's its own), where stepping would be K
    products of a few µs of Python each (measured: the 194 block starts of
    an El Centro response 50 µs against 110 µs for 12 states, 200 against
    310 µs for 42).  Accurate as the step loop: against a long-double step
    loop 7e-15 (paper's frame) and 1e-14 (20 storeys) relative to the peak.
    """
    N, K, n = g.shape
    y = np.empty((N, K + 1, n))
    y[:, 0] = s0
    y[:, 1:] = g
    passes = max(1, int(K).bit_length())  # 2^passes > K
    for j, power in enumerate(_scan_powers(ops, passes)):
        d = 1 << j
        # The product is taken before the sum: y[k-d] is the previous pass's.
        y[:, d:] += y[:, :-d] @ _pick(power, index)
    return y


def lifted_recursion(A, F1, F0, w, block: int = _BLOCK, z0=None, ops: dict | None = None
                     ) -> np.ndarray:
    """Solve ``z[k] = A z[k-1] + F1 w[k] + F0 w[k-1]``, ``z[0] = z0``, for a batch.

    Parameters
    ----------
    A : array_like, shape (N, n, n) or (n, n)
    F1, F0 : array_like, shape (N, n) or (n,)
    w : array_like, shape (T,)
        The input, common to the batch.
    block : int
        Steps per block (see Notes).
    z0 : array_like, shape (N, n) or (n,), optional
        Initial state (default 0: at rest).
    ops : dict, optional
        :func:`lifted_operators` of ``A``, ``F1``, ``F0`` with ``block`` steps,
        made beforehand (for the same system under several inputs).

    Returns
    -------
    ndarray, shape (N, T, n) (or (T, n) for unbatched ``A``)

    Notes
    -----
    Why hand-written and not a library call: ``control.forced_response`` and
    ``scipy.signal.dlsim`` step through time in Python (about 3 µs a step),
    and a diagonalised ``scipy.signal.lfilter`` per mode fails for a
    defective ``A`` (the free AMD of the uncontrolled structure is a Jordan
    block at z = 1) and loses digits with ill-conditioned eigenvectors.
    Lifting is exact for any ``A``.

    With ``ξ[k] = z[k] - F1 w[k]`` the recursion is causal,
    ``ξ[k] = A ξ[k-1] + b w[k-1]`` with ``b = A F1 + F0`` and
    ``ξ[0] = z0 - F1 w[0]``.  Over a block of ``L`` steps from ``k0``::

        z[k0 + j] = A^j ξ[k0] + Σ_{c<j} A^(j-1-c) b w[k0 + c] + F1 w[k0 + j],

    for ``j = 1..L``.  The block starts ``ξ[k0]`` obey the same kind of
    recursion with ``A^L``, its input the forced part of each block's last
    state (one product of the (blocks x L+1) inputs with L+1 x n Markov
    parameters); a prefix scan solves it (one product per doubling of the
    lag).  Then every state of every block is one product: the rows ``[w[k0
    .. k0+L], ξ[k0]]`` (blocks x L+1+n) times the block-Toeplitz matrix of
    Markov parameters stacked on the free maps ``[A; A²; ...; A^L]``ᵀ (L+1+n
    x L·n).  The result equals the step loop to round-off (tested to 1e-9,
    and to 1e-13 against a long-double step loop).
    """
    # Read only, never written: not copied (a call's arrays are its loop's).
    A = check_finite_array("A", A, copy=False)
    single = A.ndim == 2
    if single:
        A = A[None]
    F1 = np.atleast_2d(check_finite_array("F1", F1, copy=False))
    F0 = np.atleast_2d(check_finite_array("F0", F0, copy=False))
    w = check_finite_array("w", w, ndim=1, copy=False)
    if A.ndim != 3:
        raise ValueError(f"A must be (n, n) or (N, n, n), got shape {A.shape}")
    N, n, _ = A.shape
    if A.shape[2] != n or F1.shape != (N, n) or F0.shape != (N, n):
        raise ValueError(f"shapes do not match: A {A.shape}, F1 {F1.shape}, F0 {F0.shape}")
    if int(block) != block or block < 1:
        raise ValueError(f"block must be a positive integer, got {block!r}")
    z_init = np.zeros((N, n)) if z0 is None else np.broadcast_to(
        check_finite_array("z0", z0, copy=False), (N, n))
    T = w.size
    n_blocks = max(1, -(-(T - 1) // int(block)))
    z = np.empty((N, n_blocks * int(block) + 1, n))
    z[:, 0] = z_init
    xi0 = z_init - F1 * w[0]
    # A few systems at a time: each system's products are its own, so the
    # numbers do not depend on the chunk, and the intermediate arrays stay in
    # cache (measured: 64 El Centro responses 1.6x faster in chunks of 16).
    if ops is not None:
        if ops["A_L"].shape[0] != N or ops["block"] != int(block):
            raise ValueError(f"ops are for {ops['A_L'].shape[0]} systems in blocks of "
                             f"{ops['block']}, not {N} in blocks of {int(block)}")
        _lifted(ops, None, w[None, :], xi0, out=z[:, 1:])
    for lo in range(0, N if ops is None else 0, RECURSION_CHUNK):
        part = slice(lo, lo + RECURSION_CHUNK)
        chunk = lifted_operators(A[part], F1[part], F0[part], int(block))
        _lifted(chunk, None, w[None, :], xi0[part], out=z[part, 1:])
    z = z[:, :T]
    return z[0] if single else z


def lifted_operators(A, F1, F0, block: int = _BLOCK) -> dict:
    """The block-lifted maps of ``z[k] = A z[k-1] + F1 w[k] + F0 w[k-1]`` per system.

    Parameters
    ----------
    A : array_like, shape (S, n, n)
    F1, F0 : array_like, shape (S, n)
    block : int
        Steps per block ``L``.

    Returns
    -------
    dict
        ``block_map`` (S, L+1+n, L·n): the inputs ``w[k0 .. k0+L]`` and the
        block start ``ξ[k0]``, side by side, -> the next ``L`` states (its
        first L+1 rows the block-Toeplitz matrix of the forced part, the
        feedthrough ``F1 w`` included; its last n rows the free maps
        ``[A; ...; A^L]``ᵀ); ``end_map`` (S, L+1, n): the inputs -> the forced
        part of the block's last state; ``A_L`` (S, n, n): ``A^L``; ``F1``
        (S, n); ``block``.  See :func:`lifted_recursion` for the algebra.
    """
    A = check_finite_array("A", A, ndim=3, copy=False)  # only read
    F1 = check_finite_array("F1", F1, ndim=2)  # a copy: the operators keep it
    F0 = check_finite_array("F0", F0, ndim=2, copy=False)
    S, n, _ = A.shape
    if A.shape[2] != n or F1.shape != (S, n) or F0.shape != (S, n):
        raise ValueError(f"shapes do not match: A {A.shape}, F1 {F1.shape}, F0 {F0.shape}")
    if int(block) != block or block < 1:
        raise ValueError(f"block must be a positive integer, got {block!r}")
    L = int(block)
    powers = _powers(A, L)
    b = (A @ F1[:, :, None])[:, :, 0] + F0
    markov = (powers[:, :L] @ b[:, None, :, None])[..., 0]  # (S, L, n): A^m b
    # block_map[s, c, j, :]: weight of w[k0 + c] (c = 0..L) in z[k0 + j + 1],
    # A^(j-c) b for c <= j, F1 for c = j + 1; block_map[s, L+1+q, j, i]:
    # weight of ξ[k0]_q, (A^(j+1))[i, q].
    block_map = np.zeros((S, L + 1 + n, L, n))
    for j in range(L):
        block_map[:, :j + 1, j] = markov[:, j::-1]
        block_map[:, j + 1, j] = F1
    block_map[:, L + 1:] = powers[:, 1:].transpose(0, 3, 1, 2)
    return {"block_map": block_map.reshape(S, L + 1 + n, L * n),
            "end_map": block_map[:, :L + 1, L - 1].copy(), "A_L": powers[:, L].copy(),
            "F1": F1, "block": L}


def _lifted(ops: dict, index: np.ndarray | None, W: np.ndarray, xi0: np.ndarray,
            out: np.ndarray | None = None) -> np.ndarray:
    """``z[1] .. z[R]`` (K, R, n), ``R = L·max(1, ceil((T-1)/L))``, of every case.

    Case ``k`` is system ``index[k]`` of ``ops`` (``index`` None: system
    ``k``) under the input ``W[k]`` (or ``W[0]`` for all when ``W`` has one
    row) from ``ξ[0] = xi0[k]``; rows past
    ``z[T-1]`` continue with ``w = 0``.  ``out`` (a view may do) receives the
    result.  The one lifted computation of :func:`lifted_recursion` and
    :func:`lifted_recursion_cases`.
    """
    K = ops["A_L"].shape[0] if index is None else index.size
    L = ops["block"]
    n = ops["A_L"].shape[1]
    T = W.shape[1]
    n_blocks = max(1, -(-(T - 1) // L))
    w_pad = np.zeros((W.shape[0], n_blocks * L + 1))
    w_pad[:, :T] = W
    # Row of a block: its inputs w[k0 .. k0 + L], then its start ξ[k0].
    operand = np.empty((K, n_blocks, L + 1 + n))
    inputs = operand[:, :, :L + 1]
    inputs[:, :, :L] = w_pad[:, :-1].reshape(-1, n_blocks, L)
    inputs[:, :, L] = w_pad[:, L::L]
    # Block starts ξ[k0]: z[k0 + L] less its feedthrough F1 w[k0 + L].
    ends = (inputs[:, :-1] @ _pick(ops["end_map"], index)
            - w_pad[:, L:n_blocks * L:L][..., None] * _pick(ops["F1"], index)[:, None])
    operand[:, :, L + 1:] = _vector_recursion(ops, index, ends, xi0)
    body = np.empty((K, n_blocks * L, n)) if out is None else out
    # Forced and free parts in one product, written in place (a view).
    np.matmul(operand, _pick(ops["block_map"], index), out=body.reshape(K, n_blocks, L * n))
    return body


def lifted_recursion_cases(ops: dict, index, W) -> np.ndarray:
    """States of a batch of cases, each a system of ``ops`` under its own input.

    Parameters
    ----------
    ops : dict
        :func:`lifted_operators` of ``S`` systems.
    index : array_like of int, shape (K,)
        System of each case.
    W : array_like, shape (K, T)
        Input of each case (T >= 2).

    Returns
    -------
    ndarray, shape (K, R, n) with ``R = L·ceil((T-1)/L) >= T - 1``
        ``z[1] .. z[R]`` (C-contiguous; rows past ``z[T-1]`` continue with
        ``w = 0``).  ``z[0]`` is exactly zero (``ξ[0] + F1 w[0] = 0``) and not
        stored.

    Notes
    -----
    :func:`lifted_recursion`'s computation with one input per case: case
    ``k``'s forced part is its own product in numpy's batched ``matmul``, so a
    case's result does not depend on the other cases of its batch.
    """
    index = np.asarray(index, dtype=int)
    W = check_finite_array("W", W, ndim=2)
    K, T = W.shape
    if index.shape != (K,):
        raise ValueError(f"index must have {K} entries, got shape {index.shape}")
    if T < 2:
        raise ValueError("inputs must have at least 2 samples")
    return _lifted(ops, index, W, -ops["F1"][index] * W[:, :1])


#: Largest state size for which :func:`recursion` lifts: the lifted engine's
#: cost grows faster with the size than a step loop's (a matrix-vector
#: product and a few µs of Python a step).  Measured single-threaded over El
#: Centro (3,119 steps), a new system's lifting with its operators against
#: the step loop: 24 against 36 ms at 202 states, 38 against 48 ms at 250,
#: 72 against 75 ms at 302 (with the operators kept, 11, 16 and 28 ms).
LIFTED_MAX_STATES = 256

#: The same limit for a batch of cases with one input each
#: (:func:`lifted_recursion_cases`, a study's cases): each case's forced part is
#: then its own product (and its operators a copy), so lifting saves less, and
#: the step loop shares its Python overhead over the batch.  Measured
#: single-threaded with 16 cases of El Centro, lifted against stepped: 42
#: against 65 ms at 82 states, 109 against 130 ms at 142, 219 against 273 ms at
#: 202, 300 against 277 ms at 250; 160 keeps the copies of the operators of a
#: batch below 50 MB.
LIFTED_MAX_STATES_CASES = 160

#: ``"auto"`` (by state size), ``"lifted"`` or ``"step"``.
RECURSION_ENGINES = ("auto", "lifted", "step")


def step_recursion(A, F1, F0, w, z0=None) -> np.ndarray:
    """:func:`lifted_recursion`'s recursion stepped one sample at a time (same arguments).

    ``w`` may also be ``(N, T)``: one input per member of the batch (a
    study's cases).

    Written as a loop (vectorised over the batch) because python-control's
    ``forced_response`` and ``scipy.signal.dlsim`` take one system and a
    (T, inputs) input each; stepping the causal form ``ξ[k] = A ξ[k-1] + b
    w[k-1]`` costs one matrix-vector product a step.

    Parameters
    ----------
    A : array_like, shape (N, n, n) or (n, n)
    F1, F0 : array_like, shape (N, n) or (n,)
    w : array_like, shape (T,) or (N, T)
        One input for the batch, or one per member.
    z0 : array_like, shape (N, n) or (n,), optional
        Initial state (default 0: at rest).

    Returns
    -------
    ndarray, shape (N, T, n) (or (T, n) for unbatched ``A``)
    """
    A = check_finite_array("A", A)
    single = A.ndim == 2
    A = A[None] if single else A
    F1 = np.atleast_2d(check_finite_array("F1", F1))
    F0 = np.atleast_2d(check_finite_array("F0", F0))
    w = check_finite_array("w", w)
    N, n, _ = A.shape
    if F1.shape != (N, n) or F0.shape != (N, n):
        raise ValueError(f"shapes do not match: A {A.shape}, F1 {F1.shape}, F0 {F0.shape}")
    if w.ndim not in (1, 2) or (w.ndim == 2 and w.shape[0] != N):
        raise ValueError(f"w must be (T,) or ({N}, T), got shape {w.shape}")
    w = w[:, :, None] if w.ndim == 2 else w[None, :, None]  # (N or 1, T, 1)
    z_init = np.zeros((N, n)) if z0 is None else np.broadcast_to(
        check_finite_array("z0", z0, copy=False), (N, n))
    b = np.einsum("nij,nj->ni", A, F1) + F0
    AT = A.transpose(0, 2, 1)
    T = w.shape[1]
    xi = np.empty((N, T, n))
    x = z_init - F1 * w[:, 0]
    xi[:, 0] = x
    for k in range(1, T):
        x = (x[:, None, :] @ AT)[:, 0] + b * w[:, k - 1]
        xi[:, k] = x
    z = xi + w * F1[:, None, :]
    z[:, 0] = z_init
    return z[0] if single else z


def step_recursion_inputs(A, F1, F0, W) -> np.ndarray:
    """:func:`step_recursion` of one system ``(n, n)`` under several inputs ``W`` (M, T).

    From rest; returns ``(M, T, n)``.  The inputs share ``A``, so each step is
    one matrix-matrix product (M x n by n x n), which reads ``A`` once for all
    of them: for a tall building about 2x faster than M matrix-vector products.

    Parameters
    ----------
    A : array_like, shape (n, n)
    F1, F0 : array_like, shape (n,)
    W : array_like, shape (M, T)
        The inputs.

    Returns
    -------
    ndarray, shape (M, T, n)
    """
    A = check_finite_array("A", A, ndim=2)
    F1 = check_finite_array("F1", F1, ndim=1)
    F0 = check_finite_array("F0", F0, ndim=1)
    W = check_finite_array("W", W, ndim=2)
    n = A.shape[0]
    if A.shape != (n, n) or F1.shape != (n,) or F0.shape != (n,):
        raise ValueError(f"shapes do not match: A {A.shape}, F1 {F1.shape}, F0 {F0.shape}")
    M, T = W.shape
    b = A @ F1 + F0
    AT = np.ascontiguousarray(A.T)
    xi = np.empty((M, T, n))
    x = -W[:, :1] * F1
    xi[:, 0] = x
    for k in range(1, T):
        x = x @ AT + W[:, k - 1:k] * b
        xi[:, k] = x
    z = xi + W[:, :, None] * F1
    z[:, 0] = 0.0
    return z


def recursion(A, F1, F0, w, z0=None, engine: str = "auto", ops: dict | None = None
              ) -> np.ndarray:
    """``z[k] = A z[k-1] + F1 w[k] + F0 w[k-1]`` by the engine that suits the size.

    ``"auto"``: :func:`lifted_recursion` up to :data:`LIFTED_MAX_STATES`
    states (the paper's 12), :func:`step_recursion` above; arguments and
    result as :func:`lifted_recursion` (``ops``: the lifted engine's
    operators, made beforehand).

    Parameters
    ----------
    A : array_like, shape (N, n, n) or (n, n)
    F1, F0 : array_like, shape (N, n) or (n,)
    w : array_like, shape (T,)
        The input, common to the batch.
    z0 : array_like, shape (N, n) or (n,), optional
        Initial state (default 0: at rest).
    engine : {"auto", "lifted", "step"}
        Which engine (:data:`RECURSION_ENGINES`).
    ops : dict, optional
        :func:`lifted_operators` of the systems, made beforehand.

    Returns
    -------
    ndarray, shape (N, T, n) (or (T, n) for unbatched ``A``)
    """
    if engine not in RECURSION_ENGINES:
        raise ValueError(f"engine must be one of {', '.join(map(repr, RECURSION_ENGINES))}; "
                         f"got {engine!r}")
    n = np.shape(A)[-1]
    if engine == "step" or (engine == "auto" and n > LIFTED_MAX_STATES):
        return step_recursion(A, F1, F0, w, z0)
    return lifted_recursion(A, F1, F0, w, z0=z0, ops=ops)

