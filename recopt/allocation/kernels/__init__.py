"""The allocation's kernels: plain-float functions (``math`` only, no Python objects on the
hot path) that numba compiles for the Allocator and the C export ports line by line.

- :mod:`.codes`: the one table of codes — a solve's result codes, the allocation's
  statuses and bound flags, the priority codes, and their messages.
- :mod:`.pipeline`: the one allocation pipeline every method runs through, with a model
  family's two hooks, ``model_at`` and ``solve_at``.
- :mod:`.linear_model`: the linear family's model (E and r polynomials in the angle, the
  hysteresis band) and its hooks around a method's box solve.
- :mod:`.box_qp`: the exact solution of the two-pressure box QP (method ``exact``).
- :mod:`.spline_eval`: a spline model at one angle, as the hot path reads it (its tables,
  a chamber's value and slopes, its curvature and range over a pressure interval).
- :mod:`.merit`: the nonlinear allocation's objective and how two values compare.
- :mod:`.gauss_newton`: bounded Gauss–Newton from a start grid, the local search for
  models nonlinear in pressure.
- :mod:`.branch_and_bound`: its certificate — the global optimum by branch and bound —
  and the family's hooks (method ``nonlinear``).
- :mod:`.seed_baselines`: the seed's Eq. 13 inversion and Eq. 2 delta-pressure law.

Only these files key numba's on-disk cache (:mod:`recopt.allocation._jit`).
"""
