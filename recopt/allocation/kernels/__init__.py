"""The allocation's kernels: plain-float functions (``math`` only, no Python objects on the
hot path) that numba compiles for the Allocator and the C export ports line by line.

- :mod:`.codes`: the one table of codes — a solve's result codes, the allocation's
  statuses and bound flags, the priority codes, and their messages.
- :mod:`.pipeline`: the one allocation pipeline every method runs through, with a model
  family's two hooks, ``model_at`` and ``solve_at``.
- :mod:`.linear_model`: the linear family's model (E and r polynomials in the angle, the
  hysteresis band) and its hooks around a method's box solve.
- :mod:`.box_qp`: the exact solution of the two-pressure box QP (method ``exact``).
- :mod:`.gauss_newton`: bounded Gauss–Newton for models nonlinear in pressure (method
  ``nonlinear``), its hooks and the tables it reads.
- :mod:`.seed_baselines`: the seed's Eq. 13 inversion and Eq. 2 delta-pressure law.

Only these files key numba's on-disk cache (:mod:`recopt.allocation._jit`).
"""
