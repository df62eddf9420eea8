"""Method ``quadprog``: Goldfarb–Idnani's dual active-set method (``quadprog.solve_qp``).

quadprog solves min ½xᵀGx − aᵀx subject to Cᵀx ≥ b for a strictly convex G, from
scratch on every call (it keeps no state, so an answer depends on its inputs only). The
constraint matrix of the box, C = [I, −I] (x ≥ lo, −x ≥ −hi), is built once; per call G
= 2Q/s, a = 2b/s and b = (lo, −hi) are written into preallocated arrays. s is the largest
diagonal entry of Q, so the data are O(1) whatever the weights' or the model's scale.

quadprog needs G positive definite, and Q = EᵀWE is only semidefinite where E has rank
one. Where the smaller eigenvalue of G is below 1e-12 of its trace, a ridge of 1e-12 ×
trace(G) is added to its diagonal: the minimiser then lies on the flat valley of the
objective (its objective exceeds the optimum by less than 1e-12 relative to the size of
G times ‖p‖², ≲ 1e-10 here), near the valley's least-norm point (the point ``exact``
chooses). Elsewhere G is passed as it is. The chambers that quadprog's active set (its
``iact``) puts on a bound are returned at that bound exactly (its x meets an active
bound to round-off only: ~1e-9 bar where G is nearly singular). A chamber whose box has
no width (a rate limit from outside the box) is an equality constraint, as quadprog's
``meq`` intends. A ValueError from quadprog (inconsistent constraints, G not positive
definite) is a failure (status FAILED).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .._method import Kind, MethodImpl

if TYPE_CHECKING:
    from ...model import ModelLike
    from .._settings import AllocatorSettings
from ._qp_backend import QPBackend, SolverFailed, hessian_and_gradient, weights_params

OPTIONS: tuple[str, ...] = ()
#: Relative ridge on a G whose smaller eigenvalue is below it (of the trace).
RIDGE = 1e-12


class QuadprogBackend(QPBackend):
    """``quadprog.solve_qp`` on the box QP with its constraint matrix built once."""

    def __init__(self) -> None:
        super().__init__()
        import quadprog

        self._solve_qp = quadprog.solve_qp
        self._G = np.eye(2)
        self._a = np.zeros(2)
        # columns: p₁ ≥ lo₁, p₂ ≥ lo₂, −p₁ ≥ −hi₁, −p₂ ≥ −hi₂
        self._C = np.array([[1.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, -1.0]])
        self._b = np.zeros(4)
        # a zero-width box: p_i = lo_i first (quadprog's equalities come first), then the
        # other chamber's two bounds
        self._C_eq = (np.array([[1.0, 0.0, 0.0], [0.0, 1.0, -1.0]]),
                      np.array([[0.0, 1.0, -1.0], [1.0, 0.0, 0.0]]))
        self._b3 = np.zeros(3)

    def pressures(self, params: Any, e11: float, e12: float, e21: float, e22: float,
                  d1: float, d2: float, lo1: float, hi1: float, lo2: float,
                  hi2: float) -> tuple[float, float]:
        """quadprog's own answer, before the pipeline's safety clip."""
        q11, q12, q22, b1, b2 = hessian_and_gradient(params, e11, e12, e21, e22, d1, d2)
        s = max(q11, q22)
        s = 2.0 / s if s > 0.0 else 1.0
        g11, g12, g22 = s * q11, s * q12, s * q22
        tr = g11 + g22
        if tr <= 0.0:  # E = 0 or zero weights: every point is optimal; take the lowest
            g11 = g22 = 1.0
            g12 = 0.0
            b1 = b2 = 0.0
        else:
            # smaller eigenvalue λ₂ = det/λ₁ ≥ det/trace: regularise where it may vanish
            if g11 * g22 - g12 * g12 < RIDGE * tr * tr:
                g11 += RIDGE * tr
                g22 += RIDGE * tr
        G = self._G
        G[0, 0], G[0, 1], G[1, 0], G[1, 1] = g11, g12, g12, g22
        self._a[0], self._a[1] = s * b1, s * b2
        try:
            if lo1 == hi1 or lo2 == hi2:
                return self._solve_fixed(lo1, hi1, lo2, hi2)
            self._b[:] = (lo1, lo2, -hi1, -hi2)
            x, _, _, _, _, active = self._solve_qp(G, self._a, self._C, self._b, 0)
        except ValueError as e:
            raise SolverFailed(str(e)) from e
        p1, p2 = float(x[0]), float(x[1])
        # the active set's bounds exactly: the dual method's x meets an active bound only
        # to round-off, ~1e-9 bar where G is nearly singular
        for j in active:  # 1-based column numbers of C
            if j == 1:
                p1 = lo1
            elif j == 2:
                p2 = lo2
            elif j == 3:
                p1 = hi1
            elif j == 4:
                p2 = hi2
        return p1, p2

    def _solve_fixed(self, lo1: float, hi1: float, lo2: float,
                     hi2: float) -> tuple[float, float]:
        """A box of zero width in one chamber (or both): that chamber as an equality, the
        other's active bound exactly."""
        if lo1 == hi1 and lo2 == hi2:
            return lo1, lo2
        if lo1 == hi1:
            self._b3[:] = (lo1, lo2, -hi2)
            x, _, _, _, _, active = self._solve_qp(self._G, self._a, self._C_eq[0], self._b3, 1)
            p2 = lo2 if 2 in active else hi2 if 3 in active else float(x[1])
            return lo1, p2
        self._b3[:] = (lo2, lo1, -hi1)
        x, _, _, _, _, active = self._solve_qp(self._G, self._a, self._C_eq[1], self._b3, 1)
        p1 = lo1 if 2 in active else hi1 if 3 in active else float(x[0])
        return p1, lo2


def build(settings: AllocatorSettings, model: ModelLike) -> MethodImpl:
    """quadprog with the box's constraint matrix built once."""
    backend = QuadprogBackend()
    return MethodImpl(Kind.PYTHON, weights_params(settings), solve=backend.solve,
                      backend=backend)
