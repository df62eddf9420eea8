/* ---- the nonlinear allocation: a line-by-line port of
 * recopt/allocation/kernels/spline_eval.py (the spline's evaluation at one angle: spans,
 * the per-demand cell cache, each chamber's curvature and exact range over an interval),
 * merit.py (the merit and how two compare), gauss_newton.py (local_solve: start grid,
 * Gauss-Newton with the exact box QP above as its step, halving line search,
 * Levenberg-Marquardt steps where it fails, second-order correction with a priority, one
 * restart for a slack chamber) and branch_and_bound.py (certify: the branch and bound over
 * pressure boxes that certifies the local end globally optimal or finds and polishes a
 * better one; solve, the code mapping), as the pipeline's model and solve hooks. The same
 * operations in the same order as the Python: the two agree bit for bit.
 * Bounded loops: @PU@_GRID^2 start sums, at most 2 x @PU@_MAX_ITER iterations of at most
 * @PU@_NL_HALVINGS + 1 + @PU@_NL_DAMPINGS trial points; then at most @PU@_NL_NODES boxes
 * bounded (each a box QP and the curvature over the pressure spans it touches) and
 * @PU@_NL_POLISH more such descents. No allocation: the waiting boxes are
 * @PU@_NL_LIVE x 6 doubles on the stack (more waiting, or the node budget spent: the
 * result is uncertified, code ITERATION_CAP). ---- */

/* the knot interval t[i] <= x < t[i+1] (3 <= i < n_basis), ends extended: the number of
 * interior knots at or below x (spline_eval.span) */
static int @P@_span(const double *t, int n_basis, double x) {
    int i = 3, m;
    for (m = 4; m < n_basis; ++m) i += x >= t[m];
    return i;
}

/* the same for a pressure, its loop bound a constant (the compiler unrolls it: the hot
 * path finds a pressure's span about ten times a demand) */
static int @P@_span_pressure(double p) {
    int i = 3, m;
    for (m = 4; m < @PU@_NP; ++m) i += p >= @P@_tp[m];
    return i;
}

#if @PU@_CERTIFY
/* a demand's evaluation state (spline_eval.demand): the angle's span and offset, the
 * hysteresis branch z (0: the centre; nonzero only with a band), and the cells' cubics in
 * u at that angle, each computed on its first use (filled) */
typedef struct {
    int it;
    double v, z;
    int filled[2][@PU@_NP - 3];
    double w[2][@PU@_NP - 3][12];
} @P@_demand;

static void @P@_start(double theta, @P@_demand *d) {
    int c, j;
    d->it = @P@_span(@P@_tt, @PU@_NT, theta);
    d->v = theta - @P@_tt[d->it];
    d->z = 0.0;
    for (c = 0; c < 2; ++c)
        for (j = 0; j < @PU@_NP - 3; ++j) d->filled[c][j] = 0;
}

/* chamber c's cubics in u on pressure span j + 3 at the demand's angle: w[0..3] the value's,
 * w[4..7] its d/dtheta's, w[8..11] = 3 w3, 2 w2, 3 w7, 2 w6; computed on the cell's first
 * use in the demand (spline_eval.cell) */
static const double *@P@_cell(@P@_demand *d, int c, int j) {
    int n;
    double *w = d->w[c][j], v = d->v, v2;
    if (!d->filled[c][j]) {
        const double (*a)[4] = @P@_cells[c][d->it - 3][j];
        v2 = v * v;
        for (n = 0; n < 4; ++n) {
            w[n] = (a[3][n] * v + a[2][n]) * v2 + (a[1][n] * v + a[0][n]);
            w[4 + n] = a[4][n] * v2 + (a[5][n] * v + a[1][n]);
        }
        w[8] = 3.0 * w[3];
        w[9] = 2.0 * w[2];
        w[10] = 3.0 * w[7];
        w[11] = 2.0 * w[6];
        d->filled[c][j] = 1;
    }
    return w;
}

#if @PU@_BAND
/* the demand on hysteresis branch z != 0 (spline_eval.branch_demand): every cell of the
 * angle's span filled at once, the model's cubics plus z times the band's */
static void @P@_branch_cells(@P@_demand *d, double z) {
    int c, j, n;
    double v = d->v, v2 = v * v, *w;
    d->z = z;
    for (c = 0; c < 2; ++c)
        for (j = 0; j < @PU@_NP - 3; ++j) {
            const double (*a)[4] = @P@_band_cells[c][d->it - 3][j];
            w = (double *)@P@_cell(d, c, j);
            for (n = 0; n < 4; ++n) {
                w[n] = w[n] + z * ((a[3][n] * v + a[2][n]) * v2 + (a[1][n] * v + a[0][n]));
                w[4 + n] = w[4 + n] + z * (a[4][n] * v2 + (a[5][n] * v + a[1][n]));
            }
            w[8] = 3.0 * w[3];
            w[9] = 2.0 * w[2];
            w[10] = 3.0 * w[7];
            w[11] = 2.0 * w[6];
        }
}
#endif
#else
/* the single-precision build's demand: the same cubics, but each chamber keeps only the
 * last @PU@_CELL_SLOTS cells it used (the stack budget), refilled on a miss, a branch's
 * band added as a cell is filled */
typedef struct {
    int it, next[2], evals; /* evals: the trial points evaluated so far (NL_EVALS) */
    double v, z;
    int span[2][@PU@_CELL_SLOTS];
    double w[2][@PU@_CELL_SLOTS][12];
} @P@_demand;

static void @P@_start(double theta, @P@_demand *d) {
    int c, s;
    d->it = @P@_span(@P@_tt, @PU@_NT, theta);
    d->v = theta - @P@_tt[d->it];
    d->z = 0.0;
    d->evals = 0;
    for (c = 0; c < 2; ++c) {
        d->next[c] = 0;
        for (s = 0; s < @PU@_CELL_SLOTS; ++s) d->span[c][s] = -1;
    }
}

static const double *@P@_cell(@P@_demand *d, int c, int j) {
    int n, s;
    double *w, v = d->v, v2 = v * v;
    const double (*a)[4] = @P@_cells[c][d->it - 3][j];
    for (s = 0; s < @PU@_CELL_SLOTS; ++s)
        if (d->span[c][s] == j) return d->w[c][s];
    s = d->next[c];
    d->next[c] = (s + 1) % @PU@_CELL_SLOTS;
    d->span[c][s] = j;
    w = d->w[c][s];
    for (n = 0; n < 4; ++n) {
        w[n] = (a[3][n] * v + a[2][n]) * v2 + (a[1][n] * v + a[0][n]);
        w[4 + n] = a[4][n] * v2 + (a[5][n] * v + a[1][n]);
    }
#if @PU@_BAND
    if (d->z < 0.0 || d->z > 0.0) {
        const double (*b)[4] = @P@_band_cells[c][d->it - 3][j];
        for (n = 0; n < 4; ++n) {
            w[n] = w[n] + d->z * ((b[3][n] * v + b[2][n]) * v2 + (b[1][n] * v + b[0][n]));
            w[4 + n] = w[4 + n] + d->z * (b[4][n] * v2 + (b[5][n] * v + b[1][n]));
        }
    }
#endif
    w[8] = 3.0 * w[3];
    w[9] = 2.0 * w[2];
    w[10] = 3.0 * w[7];
    w[11] = 2.0 * w[6];
    return w;
}

#if @PU@_BAND
/* the demand on hysteresis branch z != 0: its cells take the band as they are filled */
static void @P@_branch_cells(@P@_demand *d, double z) { d->z = z; }
#endif
#endif

/* chamber c's value, d/dp, d/dtheta and d2/dtheta dp at p (spline_eval.chamber) */
static void @P@_chamber(@P@_demand *d, int c, double p, double out[4]) {
    int ip = @P@_span_pressure(p);
    const double *w = @P@_cell(d, c, ip - 3);
    double u = p - @P@_tp[ip], u2;
    u2 = u * u; /* Estrin's form, as spline_eval.chamber */
    out[0] = (w[3] * u + w[2]) * u2 + (w[1] * u + w[0]);
    out[1] = w[8] * u2 + (w[9] * u + w[1]);
    out[2] = (w[7] * u + w[6]) * u2 + (w[5] * u + w[4]);
    out[3] = w[10] * u2 + (w[11] * u + w[5]);
}


#if @PU@_CERTIFY /* the ranges over intervals: the certificate's only */
/* Python's min and max of two: the first unless the second is below (above) it, so NaN
 * and equal values pick as there */
static double @P@_min2(double a, double b) { return b < a ? b : a; }
static double @P@_max2(double a, double b) { return b > a ? b : a; }
/* the part of [lo, hi] that pressure span j + 3 evaluates, as offsets from its knot, end
 * spans extended; empty (u0 > u1) where they do not meet (spline_eval._piece) */
static void @P@_piece(int j, double lo, double hi, double *u0, double *u1) {
    int i = j + 3;
    double a = i == 3 ? lo : @P@_max2(lo, @P@_tp[i]);
    double b = i == @PU@_NP - 1 ? hi : @P@_min2(hi, @P@_tp[i + 1]);
    *u0 = a - @P@_tp[i];
    *u1 = b - @P@_tp[i];
}


/* (least, most) widened by the range of f0 + f1 u + f2 u^2 + f3 u^3 over [u0, u1]: the
 * ends, then the roots of 3 f3 u^2 + 2 f2 u + f1 inside, found once: the one of larger
 * magnitude first (no cancellation), the other from the roots' product
 * (spline_eval._cubic_range) */
static void @P@_cubic_range(double f0, double f1, double f2, double f3, double u0, double u1,
                            double *least, double *most) {
    double v0 = ((f3 * u0 + f2) * u0 + f1) * u0 + f0;
    double v1 = ((f3 * u1 + f2) * u1 + f1) * u1 + f0;
    double a2 = 3.0 * f3, a1 = 2.0 * f2, a0 = f1, r1 = NAN, r2 = NAN, disc, q, val;
    *least = @P@_min2(*least, @P@_min2(v0, v1));
    *most = @P@_max2(*most, @P@_max2(v0, v1));
    if (a2 == 0.0) {
        if (a1 != 0.0) r1 = -a0 / a1;
    } else {
        disc = a1 * a1 - 4.0 * a2 * a0;
        if (disc >= 0.0) {
            q = -0.5 * (a1 + copysign(sqrt(disc), a1));
            r1 = q / a2;
            if (q != 0.0) r2 = a0 / q;
        }
    }
    if (u0 < r1 && r1 < u1) {
        val = ((f3 * r1 + f2) * r1 + f1) * r1 + f0;
        *least = @P@_min2(*least, val);
        *most = @P@_max2(*most, val);
    }
    if (u0 < r2 && r2 < u1) {
        val = ((f3 * r2 + f2) * r2 + f1) * r2 + f0;
        *least = @P@_min2(*least, val);
        *most = @P@_max2(*most, val);
    }
}

/* what the linearisation at m leaves of chamber c over [lo, hi], one pass over the spans:
 * out[0..1] the range of its value's leftover (fm, dm: value and d/dp at m), out[2..3] of
 * its d/dtheta's (gm, qm), out[4..5] where curved the bounds on |d2/dp2| of both
 * (spline_eval.leftovers) */
static void @P@_leftovers(@P@_demand *d, int c, double lo, double hi, double m, double fm,
                          double dm, double gm, double qm, int curved, double out[6]) {
    int i, last = @P@_span_pressure(hi);
    double u0, u1, du;
    const double *w;
    out[0] = HUGE_VAL;
    out[1] = -HUGE_VAL;
    out[2] = HUGE_VAL;
    out[3] = -HUGE_VAL;
    out[4] = 0.0;
    out[5] = 0.0;
    for (i = @P@_span_pressure(lo); i < last + 1; ++i) {
        @P@_piece(i - 3, lo, hi, &u0, &u1);
        if (u0 > u1) continue;
        w = @P@_cell(d, c, i - 3);
        if (curved) {
            out[4] = @P@_max2(@P@_max2(out[4], fabs(w[9] + 2.0 * w[8] * u0)),
                              fabs(w[9] + 2.0 * w[8] * u1));
            out[5] = @P@_max2(@P@_max2(out[5], fabs(w[11] + 2.0 * w[10] * u0)),
                              fabs(w[11] + 2.0 * w[10] * u1));
        }
        du = @P@_tp[i] - m;
        @P@_cubic_range(w[0] - fm - dm * du, w[1] - dm, w[2], w[3], u0, u1, &out[0], &out[1]);
        @P@_cubic_range(w[4] - gm - qm * du, w[5] - qm, w[6], w[7], u0, u1, &out[2], &out[3]);
    }
}

/* the least and greatest of a (chamber c's value) + b (its d/dtheta) over [lo, hi], each
 * span's cubic by cubic_range (spline_eval.combination_range) */
static void @P@_combination_range(@P@_demand *d, int c, double a, double b, double lo,
                                  double hi, double *least, double *most) {
    int i, last = @P@_span_pressure(hi);
    double u0, u1;
    const double *w;
    *least = HUGE_VAL;
    *most = -HUGE_VAL;
    for (i = @P@_span_pressure(lo); i < last + 1; ++i) {
        @P@_piece(i - 3, lo, hi, &u0, &u1);
        if (u0 > u1) continue;
        w = @P@_cell(d, c, i - 3);
        @P@_cubic_range(a * w[0] + b * w[4], a * w[1] + b * w[5], a * w[2] + b * w[6],
                        a * w[3] + b * w[7], u0, u1, least, most);
    }
}

#if @PU@_PRIORITY != @PU@_PRIORITY_NONE
/* the least and greatest of d/dp of chamber c's row (0: value, 4: d/dtheta) over
 * [lo, hi]: a quadratic per span (spline_eval.slope_range) */
static void @P@_slope_range(@P@_demand *d, int c, int row, double lo, double hi,
                            double *least, double *most) {
    int i, last = @P@_span_pressure(hi), k = row == 0 ? 8 : 10;
    double u0, u1;
    const double *w;
    *least = HUGE_VAL;
    *most = -HUGE_VAL;
    for (i = @P@_span_pressure(lo); i < last + 1; ++i) {
        @P@_piece(i - 3, lo, hi, &u0, &u1);
        if (u0 > u1) continue;
        w = @P@_cell(d, c, i - 3);
        @P@_cubic_range(w[row + 1], w[k + 1], w[k], 0.0, u0, u1, least, most);
    }
}
#endif



#if @PU@_PRIORITY != @PU@_PRIORITY_NONE
/* the least and greatest of chamber c's row (0: value, 4: d/dtheta) over [lo, hi]
 * (spline_eval.value_range) */
static void @P@_value_range(@P@_demand *d, int c, int row, double lo, double hi,
                            double *least, double *most) {
    if (row == 0)
        @P@_combination_range(d, c, 1.0, 0.0, lo, hi, least, most);
    else
        @P@_combination_range(d, c, 0.0, 1.0, lo, hi, least, most);
}
#endif

#endif /* @PU@_CERTIFY */

/* the a-th start-grid pressure from lo to hi (spline_eval.grid_pressure) */
static double @P@_grid_pressure(double lo, double hi, int a) {
    return lo + (hi - lo) * ((double)a / (@PU@_GRID - 1));
}

/* both chambers' value fv[c][a] and d/dtheta fd[c][a] at every fixed pressure a
 * (spline_eval.fixed), in one sweep over the demand's row of the table (its rows m < 6);
 * restrict (the outputs overlap nothing) lets a compiler do two pressures per instruction */
static void @P@_fixed_all(const @P@_demand *d, double (*restrict fv)[@PU@_GRID + 1],
                          double (*restrict fd)[@PU@_GRID + 1]) {
    double v = d->v;
    int c, a;
    for (c = 0; c < 2; ++c) {
        const double (*f)[@PU@_GRID + 1] = @P@_fixed[d->it - 3][c];
        for (a = 0; a < @PU@_GRID + 1; ++a) {
            fv[c][a] = ((f[3][a] * v + f[2][a]) * v + f[1][a]) * v + f[0][a];
            fd[c][a] = (f[4][a] * v + f[5][a]) * v + f[1][a];
        }
    }
#if @PU@_BAND
    if ((d->z < 0.0 || d->z > 0.0)) { /* on a branch: plus z times the band's (spline_eval.fixed_value) */
        double z = d->z;
        for (c = 0; c < 2; ++c) {
            const double (*b)[@PU@_GRID + 1] = @P@_band_fixed[d->it - 3][c];
            for (a = 0; a < @PU@_GRID + 1; ++a) {
                fv[c][a] = fv[c][a] + z * (((b[3][a] * v + b[2][a]) * v + b[1][a]) * v + b[0][a]);
                fd[c][a] = fd[c][a] + z * ((b[4][a] * v + b[5][a]) * v + b[1][a]);
            }
        }
    }
#endif
}

/* chamber c's d/dp and d2/dtheta dp at the a-th fixed pressure (spline_eval.fixed_slopes) */
static void @P@_fixed_slopes(const @P@_demand *d, int c, int a, double *dp, double *dtp) {
    const double (*f)[@PU@_GRID + 1] = @P@_fixed[d->it - 3][c];
    double v = d->v;
    *dp = ((f[9][a] * v + f[8][a]) * v + f[7][a]) * v + f[6][a];
    *dtp = (f[10][a] * v + f[11][a]) * v + f[7][a];
#if @PU@_BAND
    if ((d->z < 0.0 || d->z > 0.0)) {
        const double (*b)[@PU@_GRID + 1] = @P@_band_fixed[d->it - 3][c];
        *dp = *dp + d->z * (((b[9][a] * v + b[8][a]) * v + b[7][a]) * v + b[6][a]);
        *dtp = *dtp + d->z * ((b[10][a] * v + b[11][a]) * v + b[7][a]);
    }
#endif
}

/* the passive terms counted once (spline_eval.passive): the chambers at 0 bar, the last
 * fixed pressure */
static void @P@_passive(const double fv[2][@PU@_GRID + 1], const double fd[2][@PU@_GRID + 1],
                        double *base_t, double *base_k) {
    *base_t = 0.0;
    *base_k = 0.0;
    if (@PU@_PASSIVE_ONCE) {
        *base_t = 0.5 * (fv[1][@PU@_GRID] - fv[0][@PU@_GRID]);
        *base_k = 0.5 * (fd[1][@PU@_GRID] - fd[0][@PU@_GRID]);
    }
}

/* m = (tau, K, E11, E12, E21, E22) at (p1, p2) */
static void @P@_model(@P@_demand *d, double base_t, double base_k, double p1, double p2,
                      double m[6]) {
    double c1[4], c2[4];
    @P@_chamber(d, 0, p1, c1);
    @P@_chamber(d, 1, p2, c2);
    m[0] = c2[0] - c1[0] - base_t;
    m[1] = -(c2[2] - c1[2] - base_k);
    m[2] = -c1[1];
    m[3] = c2[1];
    m[4] = c1[3];
    m[5] = -c2[3];
}

/* _model with each chamber's last evaluation remembered (spline_eval.pair): memo = (p,
 * value, d/dp, d/dtheta, d2/dtheta dp) */
static void @P@_pair(@P@_demand *d, double base_t, double base_k, double p1, double p2,
                     double n1[5], double n2[5], double m[6]) {
    if (!(p1 <= n1[0] && p1 >= n1[0])) { /* not equal (also when the memo is NaN) */
        @P@_chamber(d, 0, p1, n1 + 1);
        n1[0] = p1;
    }
    if (!(p2 <= n2[0] && p2 >= n2[0])) {
        @P@_chamber(d, 1, p2, n2 + 1);
        n2[0] = p2;
    }
    m[0] = n2[1] - n1[1] - base_t;
    m[1] = -(n2[3] - n1[3] - base_k);
    m[2] = -n1[2];
    m[3] = n2[2];
    m[4] = n1[4];
    m[5] = -n2[4];
}

/* merit.merit_of: the merit of the errors e_tau and e_K */
static void @P@_merit_of(double et, double ek, double *f0, double *f1) {
    double ft = @PU@_W_TAU * et * et, fk = @PU@_W_K * ek * ek;
#if @PU@_PRIORITY == @PU@_PRIORITY_TORQUE
    *f0 = ft;
    *f1 = fk;
#elif @PU@_PRIORITY == @PU@_PRIORITY_STIFFNESS
    *f0 = fk;
    *f1 = ft;
#else
    *f0 = ft + fk;
    *f1 = 0.0;
#endif
}

static void @P@_merit(double tau, double k, double tau_d, double k_d, double *f0,
                      double *f1) {
    @P@_merit_of(tau - tau_d, k - k_d, f0, f1);
}

/* b0 -/+ its merit tolerance (merit.limits) */
static void @P@_limits(double b0, double *below, double *upto) {
    double tol = @PU@_NL_MERIT_TOL * (fabs(b0) + @PU@_NL_MERIT_FLOOR);
    *below = b0 - tol;
    *upto = b0 + tol;
}

static int @P@_better(double a0, double a1, double b0, double b1) {
    double below, upto;
    @P@_limits(b0, &below, &upto);
    return a0 < below || (a0 <= upto && a1 < b1);
}

#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
/* whether the full step s is predicted to lower the weighted merit m0 (of the residual d)
 * by no more than its tolerance (gauss_newton.no_gain): the line search would then find no
 * lower point */
static int @P@_no_gain(const double e[4], double d1, double d2, double s1, double s2,
                       double m0) {
    double f0, f1;
    @P@_merit_of(e[0] * s1 + e[1] * s2 - d1, e[2] * s1 + e[3] * s2 - d2, &f0, &f1);
    (void)f1;
    return !@P@_better(f0, 0.0, m0, 0.0);
}
#endif

/* the exact box QP of a linearisation (the linear pipeline's call) */
static int @P@_qp(const double e[4], double d1, double d2, const double box[4], double *p1,
                  double *p2) {
#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
    return @P@_solve_weighted(e, d1, d2, @PU@_W_TAU, @PU@_W_K, box, p1, p2);
#elif @PU@_PRIORITY == @PU@_PRIORITY_TORQUE
    return @P@_on_segment(e[0], e[1], d1, e[2], e[3], d2, box, p1, p2);
#else
    return @P@_on_segment(e[2], e[3], d2, e[0], e[1], d1, box, p1, p2);
#endif
}

#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
/* the Levenberg-Marquardt target p + s: s minimises the linearisation's objective in the
 * step (residual d) plus lam |s|^2 (Cramer's rule), clipped to the box (gauss_newton.damped) */
static void @P@_damped(const double e[4], double d1, double d2, double p1, double p2,
                       double lam, const double box[4], double *q1, double *q2) {
    double a = @PU@_W_TAU * e[0] * e[0] + @PU@_W_K * e[2] * e[2] + lam;
    double b = @PU@_W_TAU * e[0] * e[1] + @PU@_W_K * e[2] * e[3];
    double c = @PU@_W_TAU * e[1] * e[1] + @PU@_W_K * e[3] * e[3] + lam;
    double g1 = @PU@_W_TAU * e[0] * d1 + @PU@_W_K * e[2] * d2;
    double g2 = @PU@_W_TAU * e[1] * d1 + @PU@_W_K * e[3] * d2;
    double det = a * c - b * b;
    *q1 = @P@_clip(p1 + (c * g1 - b * g2) / det, box[0], box[1]);
    *q2 = @P@_clip(p2 + (a * g2 - b * g1) / det, box[2], box[3]);
}
#endif

/* gauss_newton.descend: Gauss-Newton from (p1, p2), whose merit is (m0, m1); its end */
typedef struct {
    double p1, p2, m0, m1, m[6];
    int code, converged;
} @P@_end;

static void @P@_descend(@P@_demand *d, double base_t, double base_k, double tau_d,
                        double k_d, const double box[4], double p1, double p2, double m0,
                        double m1, const double n1_start[5], const double n2_start[5],
                        @P@_end *out) {
    int a, iter, h, code = @PU@_CODE_SATURATED, converged = 0, accepted, spent = 0;
    double m[6], mc[6], ee[4], sbox[4], f0, f1, s1, s2, t1, t2, c1, c2, d1, d2;
#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
    double lam;
#endif
    double lo1 = box[0], hi1 = box[1], lo2 = box[2], hi2 = box[3];
    double n1[5], n2[5];
    for (a = 0; a < 5; ++a) {
        n1[a] = n1_start[a];
        n2[a] = n2_start[a];
    }
    @P@_pair(d, base_t, base_k, p1, p2, n1, n2, m);
    for (iter = 0; iter < @PU@_MAX_ITER; ++iter) {
        /* the QP of the linearisation in the step s = q - p: the residual as the demand, the
         * box shifted by p (gauss_newton.descend) */
        d1 = tau_d - m[0];
        d2 = k_d - m[1];
        ee[0] = m[2]; ee[1] = m[3]; ee[2] = m[4]; ee[3] = m[5];
        sbox[0] = lo1 - p1; sbox[1] = hi1 - p1; sbox[2] = lo2 - p2; sbox[3] = hi2 - p2;
        code = @P@_qp(ee, d1, d2, sbox, &s1, &s2);
        if (fabs(s1) <= @PU@_NL_STEP_TOL * (1.0 + fabs(p1)) &&
            fabs(s2) <= @PU@_NL_STEP_TOL * (1.0 + fabs(p2))) {
            converged = 1;
            break;
        }
#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
        if (code != @PU@_CODE_MET && @P@_no_gain(ee, d1, d2, s1, s2, m0)) {
            converged = 1; /* a stationary point on the box's boundary */
            break;
        }
#endif
        /* trial points: the step halved up to NL_HALVINGS times, then (weighted, demand
         * not met) Levenberg-Marquardt targets ever more damped (gauss_newton.descend) */
        t1 = s1; /* the step halved h times (exactly: by a power of two) */
        t2 = s2;
        accepted = 0;
#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
        lam = 0.0; /* the damping, set once the halvings have failed (0: none to try) */
#endif
        for (h = 0; h < @PU@_NL_HALVINGS + 1 + @PU@_NL_DAMPINGS; ++h) {
            if (h <= @PU@_NL_HALVINGS) {
                c1 = @P@_clip(p1 + t1, lo1, hi1);
                c2 = @P@_clip(p2 + t2, lo2, hi2);
                t1 *= 0.5;
                t2 *= 0.5;
            } else {
#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
                if (h == @PU@_NL_HALVINGS + 1 && code != @PU@_CODE_MET)
                    lam = @PU@_NL_DAMPING_START *
                          (@PU@_W_TAU * (ee[0] * ee[0] + ee[1] * ee[1]) +
                           @PU@_W_K * (ee[2] * ee[2] + ee[3] * ee[3]));
                if (!(lam > 0.0)) break;
                @P@_damped(ee, d1, d2, p1, p2, lam, box, &c1, &c2);
                lam *= @PU@_NL_DAMPING_GROWTH;
#else
                break;
#endif
            }
#if !@PU@_CERTIFY
            /* the single-precision build: at most NL_EVALS trial points per demand */
            if (d->evals >= @PU@_NL_EVALS) {
                spent = 1;
                break;
            }
            d->evals += 1;
#endif
            @P@_pair(d, base_t, base_k, c1, c2, n1, n2, mc);
#if @PU@_PRIORITY != @PU@_PRIORITY_NONE
            {
#if @PU@_PRIORITY == @PU@_PRIORITY_TORQUE
                double g1 = mc[2], g2 = mc[3], err = mc[0] - tau_d;
#else
                double g1 = mc[4], g2 = mc[5], err = mc[1] - k_d;
#endif
                double gg = g1 * g1 + g2 * g2;
#if !@PU@_CERTIFY
                if (gg > 0.0 && d->evals < @PU@_NL_EVALS) { /* the correction counts too */
                    d->evals += 1;
#else
                if (gg > 0.0) {
#endif
                    c1 = @P@_clip(c1 - err * g1 / gg, lo1, hi1);
                    c2 = @P@_clip(c2 - err * g2 / gg, lo2, hi2);
                    @P@_pair(d, base_t, base_k, c1, c2, n1, n2, mc);
                }
            }
#endif
            @P@_merit(mc[0], mc[1], tau_d, k_d, &f0, &f1);
            if (@P@_better(f0, f1, m0, m1)) {
                p1 = c1;
                p2 = c2;
                m0 = f0;
                m1 = f1;
                for (a = 0; a < 6; ++a) m[a] = mc[a];
                accepted = 1;
                break;
            }
        }
        if (!accepted) {
            converged = code != @PU@_CODE_MET && !spent;
            break;
        }
    }
    out->p1 = p1;
    out->p2 = p2;
    out->m0 = m0;
    out->m1 = m1;
    for (a = 0; a < 6; ++a) out->m[a] = m[a];
    out->code = code;
    out->converged = converged;
}

/* a chamber memo of _pair that matches no pressure (spline_eval.NO_MEMO) */
static const double @P@_no_memo[5] = {NAN, 0.0, 0.0, 0.0, 0.0};

/* the least start-grid pressure from lo to hi above p, NaN if none (gauss_newton.grid_above) */
static double @P@_grid_above(double lo, double hi, double p) {
    int a;
    double g;
    for (a = 0; a < @PU@_GRID; ++a) {
        g = @P@_grid_pressure(lo, hi, a);
        if (g > p) return g;
    }
    return NAN;
}

/* the demand's torque and stiffness scales: the magnitudes of the terms of each error at
 * the box's centre (branch_and_bound._scales) */
static void @P@_scales(@P@_demand *d, double base_t, double base_k, double tau_d,
                       double k_d, const double box[4], double *scale_t, double *scale_k) {
    double c1[4], c2[4];
    @P@_chamber(d, 0, 0.5 * (box[0] + box[1]), c1);
    @P@_chamber(d, 1, 0.5 * (box[2] + box[3]), c2);
    *scale_t = fabs(tau_d) + fabs(base_t) + fabs(c1[0]) + fabs(c2[0]);
    *scale_k = fabs(k_d) + fabs(base_k) + fabs(c1[2]) + fabs(c2[2]);
}

#if @PU@_CERTIFY /* the certificate (not in a single-precision build) */
/* ---- the global search: a line-by-line port of
 * recopt/allocation/kernels/branch_and_bound.py ---- */

/* a box's centre m1, m2, half-widths h1, h2, the errors et, ek and E at the centre, and
 * each chamber's curvature bounds on its side (branch_and_bound._box_terms) */
typedef struct {
    double m1, m2, h1, h2, et, ek, e11, e12, e21, e22, cv1, cd1, cv2, cd2;
    double rt_lo, rt_hi, rk_lo, rk_hi, share1[2], share2[2];
} @P@_terms;

static void @P@_box_terms(@P@_demand *d, double base_t, double base_k, double tau_d,
                          double k_d, double a1, double b1, double a2, double b2,
                          @P@_terms *t) {
    double c1[4], c2[4], l1[6], l2[6], v1_lo, v1_hi, v2_lo, v2_hi, k1_lo, k1_hi, k2_lo, k2_hi;
    t->m1 = 0.5 * (a1 + b1);
    t->m2 = 0.5 * (a2 + b2);
    t->h1 = 0.5 * (b1 - a1);
    t->h2 = 0.5 * (b2 - a2);
    @P@_chamber(d, 0, t->m1, c1);
    @P@_chamber(d, 1, t->m2, c2);
    t->et = c2[0] - c1[0] - base_t - tau_d;
    t->ek = -(c2[2] - c1[2] - base_k) - k_d;
    /* e_tau = c2 - c1 - ..., e_K = dc1/dtheta - dc2/dtheta + ...: each chamber's leftover
     * enters with its sign (branch_and_bound._box_terms); the curvature only where the
     * weighted tests read it */
    @P@_leftovers(d, 0, a1, b1, t->m1, c1[0], c1[1], c1[2], c1[3],
                  @PU@_PRIORITY == @PU@_PRIORITY_NONE, l1);
    @P@_leftovers(d, 1, a2, b2, t->m2, c2[0], c2[1], c2[2], c2[3],
                  @PU@_PRIORITY == @PU@_PRIORITY_NONE, l2);
    v1_lo = l1[0];
    v1_hi = l1[1];
    k1_lo = l1[2];
    k1_hi = l1[3];
    v2_lo = l2[0];
    v2_hi = l2[1];
    k2_lo = l2[2];
    k2_hi = l2[3];
    t->cv1 = l1[4];
    t->cd1 = l1[5];
    t->cv2 = l2[4];
    t->cd2 = l2[5];
    t->rt_lo = v2_lo - v1_hi;
    t->rt_hi = v2_hi - v1_lo;
    t->rk_lo = k1_lo - k2_hi;
    t->rk_hi = k1_hi - k2_lo;
    t->share1[0] = (v1_hi - v1_lo) * (v1_hi - v1_lo);
    t->share1[1] = (k1_hi - k1_lo) * (k1_hi - k1_lo);
    t->share2[0] = (v2_hi - v2_lo) * (v2_hi - v2_lo);
    t->share2[1] = (k2_hi - k2_lo) * (k2_hi - k2_lo);
    t->e11 = -c1[1];
    t->e12 = c2[1];
    t->e21 = c1[3];
    t->e22 = -c2[3];
}

/* the range of [x_lo, x_hi] times [y_lo, y_hi] (branch_and_bound._interval_product) */
static void @P@_interval_product(double x_lo, double x_hi, double y_lo, double y_hi,
                                 double *lo, double *hi) {
    double a = x_lo * y_lo, b = x_lo * y_hi, c = x_hi * y_lo, e = x_hi * y_hi;
    *lo = @P@_min2(@P@_min2(a, b), @P@_min2(c, e));
    *hi = @P@_max2(@P@_max2(a, b), @P@_max2(c, e));
}

#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
/* the range of [x - r, x + r] times [y - s, y + s] (branch_and_bound._product) */
static void @P@_product(double x, double r, double y, double s, double *lo, double *hi) {
    @P@_interval_product(x - r, x + r, y - s, y + s, lo, hi);
}

/* the range of half the weighted objective's gradient on a box, g[0..3] = lo, hi of
 * d/dp1, then of d/dp2 (branch_and_bound._gradient_range) */
static void @P@_gradient_range(const @P@_terms *t, double g[4]) {
    double h1 = t->h1, h2 = t->h2, cv1 = t->cv1, cd1 = t->cd1, cv2 = t->cv2, cd2 = t->cd2;
    double rt = fabs(t->e11) * h1 + fabs(t->e12) * h2 + 0.5 * (cv1 * h1 * h1 + cv2 * h2 * h2);
    double rk = fabs(t->e21) * h1 + fabs(t->e22) * h2 + 0.5 * (cd1 * h1 * h1 + cd2 * h2 * h2);
    double a_lo, a_hi, b_lo, b_hi, c_lo, c_hi, d_lo, d_hi;
    @P@_product(t->et, rt, t->e11, cv1 * h1, &a_lo, &a_hi);
    @P@_product(t->ek, rk, t->e21, cd1 * h1, &b_lo, &b_hi);
    @P@_product(t->et, rt, t->e12, cv2 * h2, &c_lo, &c_hi);
    @P@_product(t->ek, rk, t->e22, cd2 * h2, &d_lo, &d_hi);
    g[0] = @PU@_W_TAU * a_lo + @PU@_W_K * b_lo;
    g[1] = @PU@_W_TAU * a_hi + @PU@_W_K * b_hi;
    g[2] = @PU@_W_TAU * c_lo + @PU@_W_K * d_lo;
    g[3] = @PU@_W_TAU * c_hi + @PU@_W_K * d_hi;
}

/* the least square of [x - r, x + r] (branch_and_bound._least_square) */
static double @P@_least_square(double x, double r) {
    double g = fabs(x) - r;
    return g > 0.0 ? g * g : 0.0;
}

/* the least of g1 x + g2 y + d1 x^2 + 2 o x y + d2 y^2 over [l1, u1] x [l2, u2]: the
 * interior stationary point where positive definite, else the least over the four sides
 * (branch_and_bound._quadratic_least) */
static double @P@_quadratic_least(double g1, double g2, double d1, double d2, double o,
                                  double l1, double u1, double l2, double u2) {
    double least = HUGE_VAL, det = d1 * d2 - o * o, x, y, c, b, a, lo, hi, sv;
    int k;
    if (d1 > 0.0 && det > 0.0) {
        x = (o * g2 - d2 * g1) / (2.0 * det);
        y = (o * g1 - d1 * g2) / (2.0 * det);
        if (l1 <= x && x <= u1 && l2 <= y && y <= u2)
            return g1 * x + g2 * y + d1 * x * x + 2.0 * o * x * y + d2 * y * y;
    }
    for (k = 0; k < 4; ++k) { /* side k: c + b s + a s^2 in the free variable s */
        if (k < 2) {
            x = k == 0 ? l1 : u1;
            c = g1 * x + d1 * x * x;
            b = g2 + 2.0 * o * x;
            a = d2;
            lo = l2;
            hi = u2;
        } else {
            y = k == 2 ? l2 : u2;
            c = g2 * y + d2 * y * y;
            b = g1 + 2.0 * o * y;
            a = d1;
            lo = l1;
            hi = u1;
        }
        least = @P@_min2(least, @P@_min2(c + (b + a * lo) * lo, c + (b + a * hi) * hi));
        if (a > 0.0) {
            sv = -b / (2.0 * a);
            if (lo < sv && sv < hi) least = @P@_min2(least, c + (b + a * sv) * sv);
        }
    }
    return least;
}

/* a lower bound of the weighted objective on the box [u1, w1] x [u2, w2] that holds the
 * incumbent (its terms t), second order about it: f - f* = 2 n.D + |D|^2_W, the first part
 * from the incumbent's errors times the box's curvature bounds, the second a quadratic
 * form in the step; quadrant by quadrant (branch_and_bound._taylor) */
static double @P@_taylor(const @P@_end *end, double tau_d, double k_d, const @P@_terms *t,
                         double u1, double w1, double u2, double w2) {
    double h1 = t->h1, h2 = t->h2, cv1 = t->cv1, cd1 = t->cd1, cv2 = t->cv2, cd2 = t->cd2;
    double nt = @PU@_W_TAU * (end->m[0] - tau_d);
    double nk = @PU@_W_K * (end->m[1] - k_d);
    double g1 = 2.0 * (nt * end->m[2] + nk * end->m[4]);
    double g2 = 2.0 * (nt * end->m[3] + nk * end->m[5]);
    double d1 = (@PU@_W_TAU * @P@_least_square(t->e11, cv1 * h1) +
                 @PU@_W_K * @P@_least_square(t->e21, cd1 * h1) -
                 (fabs(nt) * cv1 + fabs(nk) * cd1));
    double d2 = (@PU@_W_TAU * @P@_least_square(t->e12, cv2 * h2) +
                 @PU@_W_K * @P@_least_square(t->e22, cd2 * h2) -
                 (fabs(nt) * cv2 + fabs(nk) * cd2));
    double a_lo, a_hi, b_lo, b_hi, o_lo, o_hi, o, least = HUGE_VAL, a1, b1, a2, b2;
    double l1 = u1 - end->p1, r1 = w1 - end->p1, l2 = u2 - end->p2, r2 = w2 - end->p2;
    int q;
    @P@_product(t->e11, cv1 * h1, t->e12, cv2 * h2, &a_lo, &a_hi);
    @P@_product(t->e21, cd1 * h1, t->e22, cd2 * h2, &b_lo, &b_hi);
    o_lo = @PU@_W_TAU * a_lo + @PU@_W_K * b_lo;
    o_hi = @PU@_W_TAU * a_hi + @PU@_W_K * b_hi;
    for (q = 0; q < 4; ++q) {
        a1 = (q & 1) == 0 ? l1 : 0.0;
        b1 = (q & 1) == 0 ? 0.0 : r1;
        a2 = (q & 2) == 0 ? l2 : 0.0;
        b2 = (q & 2) == 0 ? 0.0 : r2;
        if (a1 > b1 || a2 > b2) continue;
        /* d1 d2 >= 0 in quadrants 0 and 3: the off-diagonal's least value; else its
         * greatest */
        o = (q == 0 || q == 3) ? o_lo : o_hi;
        least = @P@_min2(least, @P@_quadratic_least(g1, g2, d1, d2, o, a1, b1, a2, b2));
    }
    return end->m0 + least;
}
/* a lower bound of the distance from the origin to the zonotope of centre c and
 * generators g1, g2, (rx, 0), (0, ry): the largest of -n.c - sum |n.g_i| over the edges'
 * normals and the directions to the vertices (branch_and_bound._distance) */
static double @P@_distance(double cx, double cy, double g1x, double g1y, double g2x,
                           double g2y, double rx, double ry) {
    double best = 0.0, nx, ny, norm, dd, a, spread, s1, s2, s3, s4, vx, vy, vv;
    int j, b;
    for (j = 0; j < 4; ++j) { /* +- the normal of each generator, one norm for both */
        if (j == 0) {
            nx = -g1y;
            ny = g1x;
        } else if (j == 1) {
            nx = -g2y;
            ny = g2x;
        } else if (j == 2) {
            nx = 0.0;
            ny = rx;
        } else {
            nx = -ry;
            ny = 0.0;
        }
        norm = sqrt(nx * nx + ny * ny);
        if (!(norm > 0.0)) continue;
        nx /= norm;
        ny /= norm;
        a = -(nx * cx + ny * cy);
        spread = fabs(nx * g1x + ny * g1y) + fabs(nx * g2x + ny * g2y) + fabs(nx * rx) +
                 fabs(ny * ry);
        best = @P@_max2(@P@_max2(best, a - spread), -a - spread);
    }
    for (b = 0; b < 16; ++b) { /* toward the origin from vertex c + sum +-g_i */
        s1 = (b & 1) ? 1.0 : -1.0;
        s2 = (b & 2) ? 1.0 : -1.0;
        s3 = (b & 4) ? 1.0 : -1.0;
        s4 = (b & 8) ? 1.0 : -1.0;
        vx = cx + s1 * g1x + s2 * g2x + s3 * rx;
        vy = cy + s1 * g1y + s2 * g2y + s4 * ry;
        vv = vx * vx + vy * vy;
        if (!(vv > best * best)) continue; /* its direction gives at most |v| <= best */
        norm = sqrt(vv);
        nx = -vx / norm;
        ny = -vy / norm;
        dd = -(nx * cx + ny * cy) - (fabs(nx * g1x + ny * g1y) + fabs(nx * g2x + ny * g2y) +
                                     fabs(nx * rx) + fabs(ny * ry));
        best = @P@_max2(best, dd);
    }
    return best;
}
#else
/* the least squared other error over the part of a box (half-widths h1, h2) where the
 * prioritised error's linearisation p0 + g.s is within band + rp, less the other's
 * remainder bound rs: from the polygon's vertices (branch_and_bound._band_bound) */
static double @P@_band_bound(double p0, double g1, double g2, double rp, double s0,
                             double f1, double f2, double rs, double band, double h1,
                             double h2) {
    double lim = band + rp, least = HUGE_VAL, most = -HUGE_VAL, x1, x2, edge, val, gap;
    int k, j;
    for (k = 0; k < 12; ++k) {
        if (k < 4) { /* the corners */
            x1 = k % 2 == 0 ? h1 : -h1;
            x2 = k < 2 ? h2 : -h2;
            if (fabs(p0 + g1 * x1 + g2 * x2) > lim) continue;
        } else { /* band edge (+/- lim) across side k: x1 = +/- h1 or x2 = +/- h2 */
            edge = k < 8 ? lim : -lim;
            j = k % 4;
            if (j < 2) {
                x1 = j == 0 ? h1 : -h1;
                if (g2 == 0.0) continue;
                x2 = (edge - p0 - g1 * x1) / g2;
                if (!(fabs(x2) <= h2)) continue;
            } else {
                x2 = j == 2 ? h2 : -h2;
                if (g1 == 0.0) continue;
                x1 = (edge - p0 - g2 * x2) / g1;
                if (!(fabs(x1) <= h1)) continue;
            }
        }
        val = s0 + f1 * x1 + f2 * x2;
        least = @P@_min2(least, val);
        most = @P@_max2(most, val);
    }
    if (least > most) return HUGE_VAL;
    gap = (least > 0.0 ? least : (most < 0.0 ? -most : 0.0)) - rs;
    return gap > 0.0 ? gap * gap : 0.0;
}
#endif

/* the least of nt e_tau + nk e_K over the box [a1, b1] x [a2, b2]: each chamber's least
 * of its cubic combination on its side (branch_and_bound._least_combination) */
static double @P@_least_combination(@P@_demand *d, double base_t, double base_k,
                                    double tau_d, double k_d, double nt, double nk,
                                    double a1, double b1, double a2, double b2) {
    double l1, m1, l2, m2;
    /* n.e = (-nt c1 + nk dc1/dtheta) + (nt c2 - nk dc2/dtheta) + nt (-base_t - tau_d)
     *       + nk (base_k - K_d) */
    @P@_combination_range(d, 0, -nt, nk, a1, b1, &l1, &m1);
    @P@_combination_range(d, 1, nt, -nk, a2, b2, &l2, &m2);
    return l1 + l2 + nt * (-base_t - tau_d) + nk * (base_k - k_d);
}

/* a lower bound of the merit on the box [a1, b1] x [a2, b2] from one linear combination of
 * the errors, exact in the chambers' nonlinearity: weak Lagrangian duality with the
 * incumbent's multiplier (branch_and_bound._dual) */
static double @P@_dual(@P@_demand *d, double base_t, double base_k, double tau_d,
                       double k_d, double band, const double box[4], const @P@_end *end,
                       double a1, double b1, double a2, double b2) {
    double et = end->m[0] - tau_d, ek = end->m[1] - k_d, m;
    (void)et;
    (void)ek;
#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
    double nt = @PU@_W_TAU * et, nk = @PU@_W_K * ek;
    (void)band;
    (void)box;
    m = @P@_least_combination(d, base_t, base_k, tau_d, k_d, nt, nk, a1, b1, a2, b2);
    if (!(m > 0.0)) return 0.0;
    return m * m / (nt * nt / @PU@_W_TAU + nk * nk / @PU@_W_K);
#else
    /* rows of E: grad e_tau = (E11, E12), grad e_K = (E21, E22) */
#if @PU@_PRIORITY == @PU@_PRIORITY_TORQUE
    double gp1 = end->m[2], gp2 = end->m[3], go1 = end->m[4], go2 = end->m[5];
    double s = ek >= 0.0 ? 1.0 : -1.0;
#else
    double gp1 = end->m[4], gp2 = end->m[5], go1 = end->m[2], go2 = end->m[3];
    double s = et >= 0.0 ? 1.0 : -1.0;
#endif
    int free1 = box[0] < end->p1 && end->p1 < box[1];
    int free2 = box[2] < end->p2 && end->p2 < box[3];
    double num, den, mu, nt, nk;
    if (!(free1 || free2)) free1 = free2 = 1;
    num = (free1 ? gp1 * go1 : 0.0) + (free2 ? gp2 * go2 : 0.0);
    den = (free1 ? gp1 * gp1 : 0.0) + (free2 ? gp2 * gp2 : 0.0);
    mu = den > 0.0 ? -s * num / den : 0.0;
#if @PU@_PRIORITY == @PU@_PRIORITY_TORQUE
    nt = mu;
    nk = s;
#else
    nt = s;
    nk = mu;
#endif
    m = @P@_least_combination(d, base_t, base_k, tau_d, k_d, nt, nk, a1, b1, a2, b2) -
        fabs(mu) * band;
    if (!(m > 0.0)) return 0.0;
#if @PU@_PRIORITY == @PU@_PRIORITY_TORQUE
    return @PU@_W_K * m * m;
#else
    return @PU@_W_TAU * m * m;
#endif
#endif
}

#if @PU@_PRIORITY != @PU@_PRIORITY_NONE
/* the exact ranges over [lo, hi] of chamber c's part of de_tau/dp_i and de_K/dp_i:
 * g[0..3] = tau_lo, tau_hi, K_lo, K_hi (branch_and_bound._error_slopes) */
static void @P@_error_slopes(@P@_demand *d, int c, double lo, double hi, double g[4]) {
    double v_lo, v_hi, k_lo, k_hi;
    @P@_slope_range(d, c, 0, lo, hi, &v_lo, &v_hi);
    @P@_slope_range(d, c, 4, lo, hi, &k_lo, &k_hi);
    if (c == 0) {
        g[0] = -v_hi;
        g[1] = -v_lo;
        g[2] = k_lo;
        g[3] = k_hi;
    } else {
        g[0] = v_lo;
        g[1] = v_hi;
        g[2] = -k_hi;
        g[3] = -k_lo;
    }
}

/* :error_slopes as the prioritised error's and the other error's: g[0..3] = gp_lo, gp_hi,
 * go_lo, go_hi (branch_and_bound._side_slopes) */
static void @P@_side_slopes(@P@_demand *d, int c, double lo, double hi, double g[4]) {
    double e[4];
    @P@_error_slopes(d, c, lo, hi, e);
#if @PU@_PRIORITY == @PU@_PRIORITY_TORQUE
    g[0] = e[0];
    g[1] = e[1];
    g[2] = e[2];
    g[3] = e[3];
#else
    g[0] = e[2];
    g[1] = e[3];
    g[2] = e[0];
    g[3] = e[1];
#endif
}

/* the monotonicity test along the band: -1 to drop the box, 0..3 for the one side (a1,
 * b1, a2, b2) on the allocation box's edge the band's level curves can leave by, 4 if no
 * conclusion (branch_and_bound._band_monotone) */
static int @P@_band_monotone(@P@_demand *d, const @P@_terms *t, const double box[4],
                             double a1, double b1, double a2, double b2) {
    double c, f1, f2, r_lo, r_hi, spread, s, g1[4], g2[4], x_lo, x_hi, y_lo, y_hi, d_lo,
        d_hi, sigma, d1_lo, d1_hi, d2_lo, d2_hi, lo_, hi_;
    int found = -1, count = 0, k, edge;
    if (!(a1 < b1 && a2 < b2)) return 4;
#if @PU@_PRIORITY == @PU@_PRIORITY_TORQUE /* e_o = e_K: its centre value, E's row, leftover */
    c = t->ek;
    f1 = t->e21;
    f2 = t->e22;
    r_lo = t->rk_lo;
    r_hi = t->rk_hi;
#else
    c = t->et;
    f1 = t->e11;
    f2 = t->e12;
    r_lo = t->rt_lo;
    r_hi = t->rt_hi;
#endif
    spread = fabs(f1) * t->h1 + fabs(f2) * t->h2;
    if (c - spread + r_lo > 0.0)
        s = 1.0;
    else if (c + spread + r_hi < 0.0)
        s = -1.0;
    else
        return 4; /* e_o may vanish in the box */
    @P@_side_slopes(d, 0, a1, b1, g1);
    @P@_side_slopes(d, 1, a2, b2, g2);
    @P@_interval_product(g1[0], g1[1], g2[2], g2[3], &x_lo, &x_hi);
    @P@_interval_product(g2[0], g2[1], g1[2], g1[3], &y_lo, &y_hi);
    d_lo = x_lo - y_hi;
    d_hi = x_hi - y_lo;
    /* s e_o falls along (gp2, -gp1) where s D > 0: sigma = s sign(D) */
    if (d_lo > 0.0)
        sigma = s;
    else if (d_hi < 0.0)
        sigma = -s;
    else
        return 4;
    if (sigma > 0.0) {
        d1_lo = g2[0];
        d1_hi = g2[1];
        d2_lo = -g1[1];
        d2_hi = -g1[0];
    } else {
        d1_lo = -g2[1];
        d1_hi = -g2[0];
        d2_lo = g1[0];
        d2_hi = g1[1];
    }
    for (k = 0; k < 4; ++k) {
        lo_ = k < 2 ? d1_lo : d2_lo;
        hi_ = k < 2 ? d1_hi : d2_hi;
        if (k % 2 == 0) { /* side a: reachable where d may be negative */
            if (!(lo_ < 0.0)) continue;
            edge = k == 0 ? a1 <= box[0] : a2 <= box[2];
        } else {
            if (!(hi_ > 0.0)) continue;
            edge = k == 1 ? b1 >= box[1] : b2 >= box[3];
        }
        if (edge) {
            count += 1;
            found = k;
        }
    }
    if (count == 0) return -1;
    return count == 1 ? found : 4;
}

/* with a priority, a lower bound of the other error's term over the band's part of the
 * box, first order in the band's width, about the incumbent's projection onto the box
 * (branch_and_bound._anchored) */
static double @P@_anchored(@P@_demand *d, double base_t, double base_k, double band,
                           const @P@_end *end, double tau_d, double k_d, double a1,
                           double b1, double a2, double b2) {
    double x1 = @P@_min2(@P@_max2(end->p1, a1), b1);
    double x2 = @P@_min2(@P@_max2(end->p2, a2), b2);
    double mc[6], ep, eo, least = HUGE_VAL, lo1, hi1, lo2, hi2, sigma, spread, lo, hi, g[4],
        sgn, g_min, si, eta;
    int q, c, ok, up;
    @P@_model(d, base_t, base_k, x1, x2, mc);
#if @PU@_PRIORITY == @PU@_PRIORITY_TORQUE
    ep = mc[0] - tau_d;
    eo = fabs(mc[1] - k_d);
#else
    ep = mc[1] - k_d;
    eo = fabs(mc[0] - tau_d);
#endif
    for (q = 0; q < 4; ++q) {
        lo1 = (q & 1) == 0 ? a1 : x1;
        hi1 = (q & 1) == 0 ? x1 : b1;
        lo2 = (q & 2) == 0 ? a2 : x2;
        hi2 = (q & 2) == 0 ? x2 : b2;
        if ((lo1 == hi1 && (q & 1) == 1) || (lo2 == hi2 && (q & 2) == 2)) continue;
        if ((lo1 == hi1 && a1 < b1) || (lo2 == hi2 && a2 < b2)) continue;
        sigma = 0.0;
        spread = 0.0;
        ok = 1;
        for (c = 0; c < 2; ++c) {
            lo = c == 0 ? lo1 : lo2;
            hi = c == 0 ? hi1 : hi2;
            if (lo == hi) continue;
            @P@_side_slopes(d, c, lo, hi, g);
            if (g[0] > 0.0) {
                sgn = 1.0;
                g_min = g[0];
            } else if (g[1] < 0.0) {
                sgn = -1.0;
                g_min = -g[1];
            } else {
                ok = 0;
                break;
            }
            up = lo == (c == 0 ? x1 : x2); /* the side runs up from the anchor */
            si = up ? sgn : -sgn;
            if (sigma != 0.0 && si != sigma) {
                ok = 0;
                break;
            }
            sigma = si;
            spread += @P@_max2(fabs(g[2]), fabs(g[3])) / g_min;
        }
        if (!ok) return 0.0;
        if (sigma == 0.0) { /* the anchor alone */
            if (fabs(ep) <= band) least = @P@_min2(least, eo);
            continue;
        }
        eta = band - sigma * ep;
        if (eta < 0.0) continue; /* no band point in the quadrant */
        least = @P@_min2(least, eo - spread * eta);
    }
    if (least == HUGE_VAL) return HUGE_VAL;
    if (!(least > 0.0)) return 0.0;
#if @PU@_PRIORITY == @PU@_PRIORITY_TORQUE
    return @PU@_W_K * least * least;
#else
    return @PU@_W_TAU * least * least;
#endif
}
#endif

/* a lower bound of the merit on the box [a1, b1] x [a2, b2], the side to split, the trial
 * point, the box it bounded (r: the face, after the monotonicity test) and that box's
 * terms (branch_and_bound._bound); weighted, the monotonicity test moves the box to a face
 * first (inf if that face is inside the allocation's box) */
static double @P@_bound(@P@_demand *d, double base_t, double base_k, double tau_d,
                        double k_d, double band, const double box[4], double a1, double b1,
                        double a2, double b2, int *side, double *c1, double *c2,
                        double r[4], @P@_terms *terms) {
    double lo1 = box[0], hi1 = box[1], lo2 = box[2], hi2 = box[3];
    double score1, score2, shift_t, shift_k, rt, rk, s1, s2, sbox[4], ee[4], lb;
    @P@_terms t;
#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
    double g[4];
    int pass;
#else
    (void)lo1;
    (void)hi1;
    (void)lo2;
    (void)hi2;
#endif
    @P@_box_terms(d, base_t, base_k, tau_d, k_d, a1, b1, a2, b2, &t);
#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
    (void)band;
    for (pass = 0; pass < 2; ++pass) {
        @P@_gradient_range(&t, g);
        if (a1 < b1 && (g[0] > 0.0 || g[1] < 0.0)) {
            if (g[0] > 0.0 ? a1 > lo1 : b1 < hi1) {
                *side = 0;
                *c1 = a1;
                *c2 = a2;
                r[0] = a1;
                r[1] = b1;
                r[2] = a2;
                r[3] = b2;
                *terms = t;
                return HUGE_VAL;
            }
            if (g[0] > 0.0)
                b1 = a1;
            else
                a1 = b1;
        } else if (a2 < b2 && (g[2] > 0.0 || g[3] < 0.0)) {
            if (g[2] > 0.0 ? a2 > lo2 : b2 < hi2) {
                *side = 0;
                *c1 = a1;
                *c2 = a2;
                r[0] = a1;
                r[1] = b1;
                r[2] = a2;
                r[3] = b2;
                *terms = t;
                return HUGE_VAL;
            }
            if (g[2] > 0.0)
                b2 = a2;
            else
                a2 = b2;
        } else {
            break;
        }
        @P@_box_terms(d, base_t, base_k, tau_d, k_d, a1, b1, a2, b2, &t);
    }
#else
    {
        int k = @P@_band_monotone(d, &t, box, a1, b1, a2, b2);
        if (k == -1) {
            *side = 0;
            *c1 = a1;
            *c2 = a2;
            r[0] = a1;
            r[1] = b1;
            r[2] = a2;
            r[3] = b2;
            *terms = t;
            return HUGE_VAL;
        }
        if (k < 4) {
            if (k == 0)
                b1 = a1;
            else if (k == 1)
                a1 = b1;
            else if (k == 2)
                b2 = a2;
            else
                a2 = b2;
            @P@_box_terms(d, base_t, base_k, tau_d, k_d, a1, b1, a2, b2, &t);
        }
    }
#endif
    score1 = @PU@_W_TAU * t.share1[0] + @PU@_W_K * t.share1[1];
    score2 = @PU@_W_TAU * t.share2[0] + @PU@_W_K * t.share2[1];
    *side = score1 >= score2 ? 0 : 1;
    if (score1 == 0.0 && score2 == 0.0) *side = t.h1 >= t.h2 ? 0 : 1;
    /* the leftover's range as a centre shift and a half-width */
    shift_t = 0.5 * (t.rt_lo + t.rt_hi);
    rt = 0.5 * (t.rt_hi - t.rt_lo);
    shift_k = 0.5 * (t.rk_lo + t.rk_hi);
    rk = 0.5 * (t.rk_hi - t.rk_lo);
    ee[0] = t.e11; ee[1] = t.e12; ee[2] = t.e21; ee[3] = t.e22;
    sbox[0] = -t.h1; sbox[1] = t.h1; sbox[2] = -t.h2; sbox[3] = t.h2;
    (void)@P@_qp(ee, -t.et, -t.ek, sbox, &s1, &s2);
    *c1 = @P@_min2(@P@_max2(t.m1 + s1, a1), b1);
    *c2 = @P@_min2(@P@_max2(t.m2 + s2, a2), b2);
    r[0] = a1;
    r[1] = b1;
    r[2] = a2;
    r[3] = b2;
    *terms = t;
#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
    {
        double st = sqrt(@PU@_W_TAU), sk = sqrt(@PU@_W_K);
        lb = @P@_distance(st * (t.et + shift_t), sk * (t.ek + shift_k), st * t.e11 * t.h1,
                          sk * t.e21 * t.h1, st * t.e12 * t.h2, sk * t.e22 * t.h2, st * rt,
                          sk * rk);
        return lb * lb;
    }
#elif @PU@_PRIORITY == @PU@_PRIORITY_TORQUE
    lb = @P@_band_bound(t.et + shift_t, t.e11, t.e12, rt, t.ek + shift_k, t.e21, t.e22, rk,
                        band, t.h1, t.h2);
    return @PU@_W_K * lb;
#else
    lb = @P@_band_bound(t.ek + shift_k, t.e21, t.e22, rk, t.et + shift_t, t.e11, t.e12, rt,
                        band, t.h1, t.h2);
    return @PU@_W_TAU * lb;
#endif
}

/* the prioritised error's magnitude at torque tau, stiffness k
 * (branch_and_bound._prioritised) */
static double @P@_prioritised(double tau, double k, double tau_d, double k_d) {
#if @PU@_PRIORITY == @PU@_PRIORITY_TORQUE
    (void)k;
    (void)k_d;
    return fabs(tau - tau_d);
#else
    (void)tau;
    (void)tau_d;
    return fabs(k - k_d);
#endif
}

/* whether merit (c0, c1) with prioritised error cp beats the incumbent's (i0, i1, ip)
 * (branch_and_bound._improves) */
static int @P@_improves(double band, double c0, double c1, double cp, double i0, double i1,
                        double ip) {
#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
    (void)band;
    (void)cp;
    (void)ip;
    return @P@_better(c0, c1, i0, i1);
#else
    int inside_c = cp <= band, inside_i = ip <= band;
    if (inside_c && inside_i) return c1 < i1;
    if (inside_c || inside_i) return inside_c;
    return @P@_better(c0, c1, i0, i1);
#endif
}

#if @PU@_PRIORITY != @PU@_PRIORITY_NONE
/* the least prioritised error over the box, from each chamber's range on its side
 * (branch_and_bound._least_prioritised) */
static double @P@_least_prioritised(@P@_demand *d, double base_t, double base_k,
                                    double tau_d, double k_d, const double box[4]) {
    double a_lo, a_hi, b_lo, b_hi, lo, hi;
#if @PU@_PRIORITY == @PU@_PRIORITY_TORQUE /* e_tau = c2 - c1 - base_t - tau_d */
    (void)base_k;
    (void)k_d;
    @P@_value_range(d, 0, 0, box[0], box[1], &a_lo, &a_hi);
    @P@_value_range(d, 1, 0, box[2], box[3], &b_lo, &b_hi);
    lo = b_lo - a_hi - base_t - tau_d;
    hi = b_hi - a_lo - base_t - tau_d;
#else /* e_K = dc1/dtheta - dc2/dtheta + base_k - K_d */
    (void)base_t;
    (void)tau_d;
    @P@_value_range(d, 0, 4, box[0], box[1], &a_lo, &a_hi);
    @P@_value_range(d, 1, 4, box[2], box[3], &b_lo, &b_hi);
    lo = a_lo - b_hi + base_k - k_d;
    hi = a_hi - b_lo + base_k - k_d;
#endif
    return lo > 0.0 ? lo : (hi < 0.0 ? -hi : 0.0);
}
#endif

/* a point as an end of _descend: code SATURATED, converged (branch_and_bound._end_at) */
static void @P@_end_at(@P@_demand *d, double base_t, double base_k, double p1, double p2,
                       double f0, double f1, @P@_end *out) {
    @P@_model(d, base_t, base_k, p1, p2, out->m);
    out->p1 = p1;
    out->p2 = p2;
    out->m0 = f0;
    out->m1 = f1;
    out->code = @PU@_CODE_SATURATED;
    out->converged = 1;
}

/* the bound a box must stay below to be worth splitting (branch_and_bound._cut) */
static double @P@_cut(double band, double floor_, const @P@_end *end, double inc_p) {
    double ub;
#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
    (void)band;
    (void)inc_p;
    ub = end->m0;
#else
    if (!(inc_p <= band)) return HUGE_VAL; /* no point of the band yet: keep every box */
    ub = end->m1;
#endif
    return ub - (@PU@_NL_CERT_REL * ub + floor_);
}

#if @PU@_PRIORITY != @PU@_PRIORITY_NONE
/* with a priority, one Newton step of the incumbent onto the band, toward +-least along
 * the prioritised error's gradient in the pressures not at a bound, clipped to the box;
 * kept if better (branch_and_bound._onto_band) */
static void @P@_onto_band(@P@_demand *d, double base_t, double base_k, double tau_d,
                          double k_d, double band, double least, const double box[4],
                          @P@_end *end, double *inc_p) {
#if @PU@_PRIORITY == @PU@_PRIORITY_TORQUE
    double ep = end->m[0] - tau_d, g1 = end->m[2], g2 = end->m[3];
#else
    double ep = end->m[1] - k_d, g1 = end->m[4], g2 = end->m[5];
#endif
    double gg, step, p1, p2, mc[6], f0, f1, cp;
    if (!(box[0] < end->p1 && end->p1 < box[1])) g1 = 0.0;
    if (!(box[2] < end->p2 && end->p2 < box[3])) g2 = 0.0;
    gg = g1 * g1 + g2 * g2;
    if (!(gg > 0.0)) return;
    step = (copysign(least, ep) - ep) / gg;
    p1 = @P@_min2(@P@_max2(end->p1 + step * g1, box[0]), box[1]);
    p2 = @P@_min2(@P@_max2(end->p2 + step * g2, box[2]), box[3]);
    @P@_model(d, base_t, base_k, p1, p2, mc);
    @P@_merit(mc[0], mc[1], tau_d, k_d, &f0, &f1);
    cp = @P@_prioritised(mc[0], mc[1], tau_d, k_d);
    if (@P@_improves(band, f0, f1, cp, end->m0, end->m1, *inc_p)) {
        @P@_end_at(d, base_t, base_k, p1, p2, f0, f1, end);
        *inc_p = cp;
    }
}
#endif

/* the branch and bound's state: the incumbent, its prioritised error, the polishes so far
 * and the waiting boxes (a1, b1, a2, b2, bound, side each) */
typedef struct {
    @P@_end end;
    double inc_p;
    int polishes, n_live;
    double boxes[@PU@_NL_LIVE][6];
} @P@_search;

/* bound the box [a1, b1] x [a2, b2]; if it may hold a better point, try its trial point
 * (polished by Gauss-Newton if better, up to NL_POLISH times in all) and, if it still may,
 * add it to the waiting boxes; returns whether a box had to be added to a full list
 * (branch_and_bound._visit) */
static int @P@_visit(@P@_demand *d, double base_t, double base_k, double tau_d, double k_d,
                     double band, double floor_, const double box[4], double a1, double b1,
                     double a2, double b2, @P@_search *s) {
    int side;
    double lb, lb0, c1, c2, mc[6], f0, f1, cp, qp, r[4];
    @P@_end q;
    @P@_terms t;
    lb0 = @P@_dual(d, base_t, base_k, tau_d, k_d, band, box, &s->end, a1, b1, a2, b2);
    if (!(lb0 < @P@_cut(band, floor_, &s->end, s->inc_p))) return 0;
    lb = @P@_bound(d, base_t, base_k, tau_d, k_d, band, box, a1, b1, a2, b2, &side, &c1, &c2,
                   r, &t);
    lb = @P@_max2(lb, lb0);
    if (!(lb < @P@_cut(band, floor_, &s->end, s->inc_p))) return 0;
#if @PU@_PRIORITY != @PU@_PRIORITY_NONE
    /* about the incumbent's projection, first order in the band's width
     * (branch_and_bound._anchored) */
    lb = @P@_max2(lb, @P@_anchored(d, base_t, base_k, band, &s->end, tau_d, k_d, r[0], r[1],
                                   r[2], r[3]));
    if (!(lb < @P@_cut(band, floor_, &s->end, s->inc_p))) return 0;
#else
    {
        /* about the incumbent, Taylor's theorem bounds the objective on the hull of the box
         * it bounded and the incumbent (branch_and_bound._taylor) */
        double x1 = s->end.p1, x2 = s->end.p2;
        double u1 = @P@_min2(r[0], x1), w1 = @P@_max2(r[1], x1);
        double u2 = @P@_min2(r[2], x2), w2 = @P@_max2(r[3], x2);
        if (w1 - u1 <= @PU@_NL_EXCLUSION * (r[1] - r[0]) &&
            w2 - u2 <= @PU@_NL_EXCLUSION * (r[3] - r[2])) {
            if (u1 != r[0] || w1 != r[1] || u2 != r[2] || w2 != r[3]) /* else its own */
                @P@_box_terms(d, base_t, base_k, tau_d, k_d, u1, w1, u2, w2, &t);
            lb = @P@_max2(lb, @P@_taylor(&s->end, tau_d, k_d, &t, u1, w1, u2, w2));
            if (!(lb < @P@_cut(band, floor_, &s->end, s->inc_p))) return 0;
        }
    }
#endif
    @P@_model(d, base_t, base_k, c1, c2, mc);
    @P@_merit(mc[0], mc[1], tau_d, k_d, &f0, &f1);
    cp = @P@_prioritised(mc[0], mc[1], tau_d, k_d);
#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
    if (r[0] == a1 && r[1] == b1 && r[2] == a2 && r[3] == b2 &&
        f0 < s->end.m0 * (1.0 + @PU@_NL_TRIAL_NEAR)) {
        /* a trial point about as good as the incumbent: Taylor's theorem about it, on the
         * box (branch_and_bound._visit) */
        @P@_end trial;
        int j;
        trial.p1 = c1;
        trial.p2 = c2;
        trial.m0 = f0;
        trial.m1 = f1;
        trial.code = @PU@_CODE_SATURATED;
        trial.converged = 1;
        for (j = 0; j < 6; ++j) trial.m[j] = mc[j];
        lb = @P@_max2(lb, @P@_taylor(&trial, tau_d, k_d, &t, a1, b1, a2, b2));
        if (!(lb < @P@_cut(band, floor_, &s->end, s->inc_p))) return 0;
    }
#endif
    if (@P@_improves(band, f0, f1, cp, s->end.m0, s->end.m1, s->inc_p)) {
        @P@_end_at(d, base_t, base_k, c1, c2, f0, f1, &s->end);
        s->inc_p = cp;
        if (s->polishes < @PU@_NL_POLISH) {
            s->polishes += 1;
            @P@_descend(d, base_t, base_k, tau_d, k_d, box, c1, c2, f0, f1, @P@_no_memo,
                        @P@_no_memo, &q);
            qp = @P@_prioritised(q.m[0], q.m[1], tau_d, k_d);
            if (@P@_improves(band, q.m0, q.m1, qp, f0, f1, cp)) {
                s->end = q;
                s->inc_p = qp;
            }
        }
        if (!(lb < @P@_cut(band, floor_, &s->end, s->inc_p))) return 0;
    }
    if (s->n_live == @PU@_NL_LIVE) return 1;
    s->boxes[s->n_live][0] = a1;
    s->boxes[s->n_live][1] = b1;
    s->boxes[s->n_live][2] = a2;
    s->boxes[s->n_live][3] = b2;
    s->boxes[s->n_live][4] = lb;
    s->boxes[s->n_live][5] = side;
    s->n_live += 1;
    return 0;
}

/* the branch and bound from the local search's end: whether that end (or a better point
 * found and polished, into end) is certified globally optimal to the tolerance, and met,
 * whether it meets the demand (branch_and_bound.certify). At most NL_NODES boxes bounded,
 * NL_POLISH descents, NL_LIVE boxes waiting. */
static int @P@_certify(@P@_demand *d, double base_t, double base_k, double tau_d,
                       double k_d, const double box[4], @P@_end *end, int *met) {
    double scale_t, scale_k, band, floor_, cut, best_lb, a1, b1, a2, b2, split, mid;
#if @PU@_PRIORITY != @PU@_PRIORITY_NONE
    double least;
#endif
    double h[4];
    int full, nodes, certified = 0, best, i, j, half;
    @P@_search s;
    @P@_scales(d, base_t, base_k, tau_d, k_d, box, &scale_t, &scale_k);
#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
    band = 0.0;
    floor_ = @PU@_NL_CERT_ABS * @PU@_NL_CERT_ABS *
             (@PU@_W_TAU * scale_t * scale_t + @PU@_W_K * scale_k * scale_k);
#else
    least = @P@_least_prioritised(d, base_t, base_k, tau_d, k_d, box);
    {
#if @PU@_PRIORITY == @PU@_PRIORITY_TORQUE
        band = least * (1.0 + @PU@_NL_BAND_REL) + @PU@_NL_BAND_ABS * scale_t;
        floor_ = @PU@_NL_CERT_ABS * @PU@_NL_CERT_ABS * @PU@_W_K * scale_k * scale_k;
#else
        band = least * (1.0 + @PU@_NL_BAND_REL) + @PU@_NL_BAND_ABS * scale_k;
        floor_ = @PU@_NL_CERT_ABS * @PU@_NL_CERT_ABS * @PU@_W_TAU * scale_t * scale_t;
#endif
    }
#endif
    s.end = *end;
    s.inc_p = @P@_prioritised(end->m[0], end->m[1], tau_d, k_d);
#if @PU@_PRIORITY != @PU@_PRIORITY_NONE
    for (i = 0; i < @PU@_NL_ONTO_BAND && !(s.inc_p <= band); ++i)
        @P@_onto_band(d, base_t, base_k, tau_d, k_d, band, least, box, &s.end, &s.inc_p);
#endif
    s.polishes = 0;
    s.n_live = 0;
    full = 0;
    /* an incumbent within the tolerance of zero needs no box: no bound is below zero */
    if (@P@_cut(band, floor_, &s.end, s.inc_p) > 0.0)
        full = @P@_visit(d, base_t, base_k, tau_d, k_d, band, floor_, box, box[0], box[1],
                         box[2], box[3], &s);
    nodes = 1;
    while (!full) {
        cut = @P@_cut(band, floor_, &s.end, s.inc_p);
        best = -1;
        best_lb = HUGE_VAL;
        for (i = 0; i < s.n_live; ++i)
            if (s.boxes[i][4] < best_lb) {
                best = i;
                best_lb = s.boxes[i][4];
            }
        if (best < 0 || !(best_lb < cut)) {
            certified = 1; /* every box left is within the tolerance of the incumbent */
            break;
        }
        if (nodes + 2 > @PU@_NL_NODES) break; /* the budget is spent: uncertified */
        a1 = s.boxes[best][0];
        b1 = s.boxes[best][1];
        a2 = s.boxes[best][2];
        b2 = s.boxes[best][3];
        split = s.boxes[best][5];
        s.n_live -= 1;
        for (j = 0; j < 6; ++j) s.boxes[best][j] = s.boxes[s.n_live][j];
        for (half = 0; half < 2; ++half) {
            if (split == 0.0) {
                mid = 0.5 * (a1 + b1);
                h[0] = half == 0 ? a1 : mid;
                h[1] = half == 0 ? mid : b1;
                h[2] = a2;
                h[3] = b2;
            } else {
                mid = 0.5 * (a2 + b2);
                h[0] = a1;
                h[1] = b1;
                h[2] = half == 0 ? a2 : mid;
                h[3] = half == 0 ? mid : b2;
            }
            full = @P@_visit(d, base_t, base_k, tau_d, k_d, band, floor_, box, h[0], h[1],
                             h[2], h[3], &s);
            nodes += 1;
            if (full) break;
        }
    }
    *met = fabs(s.end.m[0] - tau_d) <= @PU@_NL_CERT_ABS * scale_t &&
           fabs(s.end.m[1] - k_d) <= @PU@_NL_CERT_ABS * scale_k;
    *end = s.end;
    return certified;
}
#endif /* @PU@_CERTIFY */

/* gauss_newton.local_solve: the best point of the start grid, Gauss-Newton from it and
 * the slack restart; fv, fd: both chambers at the fixed pressures (@P@_fixed_all) */
static void @P@_local_solve(@P@_demand *d, double fv[2][@PU@_GRID + 1],
                            double fd[2][@PU@_GRID + 1], double base_t, double base_k,
                            double tau_d, double k_d, const double box[4], @P@_end *out) {
    int a, b, j, ch, ja, jb, best = 0, full[2];
    /* chamber c's d/dp fp and d2/dtheta dp fq at each grid pressure */
    double fp[2][@PU@_GRID], fq[2][@PU@_GRID], c[4], n[2][5];
    double lo1 = box[0], hi1 = box[1], lo2 = box[2], hi2 = box[3];
    double g0[@PU@_GRID * @PU@_GRID]; /* the primaries (the secondaries are recomputed) */
    double p1, p2, m0, m1, f0, f1, below, upto;
    @P@_end q;
    /* the start grid, each chamber on its side of the box: on the full side (no rate limit
     * this call) the fixed pressures' values, else the chamber at the side's own grid */
    for (ch = 0; ch < 2; ++ch) {
        double lo = box[2 * ch], hi = box[2 * ch + 1];
        full[ch] = lo <= @PU@_P_MIN && lo >= @PU@_P_MIN && hi <= @PU@_P_MAX &&
                   hi >= @PU@_P_MAX; /* equal to the full box, without == (float-equal) */
        if (full[ch]) continue; /* the slopes only at the start (below) */
        for (a = 0; a < @PU@_GRID; ++a) {
            @P@_chamber(d, ch, @P@_grid_pressure(lo, hi, a), c);
            fv[ch][a] = c[0];
            fp[ch][a] = c[1];
            fd[ch][a] = c[2];
            fq[ch][a] = c[3];
        }
    }
    /* the start (ja, jb): of the grid points whose primary merit is the least one to the
     * merit tolerance, the one with the least secondary, the first of equals
     * (gauss_newton.local_solve); the least primary row by row, in parallel chains without branches */
    m0 = HUGE_VAL;
    for (a = 0; a < @PU@_GRID; ++a) {
        double xa = fv[0][a] + base_t + tau_d, ya = fd[0][a] + base_k - k_d, least = HUGE_VAL;
        for (b = 0; b < @PU@_GRID; ++b) {
            j = a * @PU@_GRID + b;
            @P@_merit_of(fv[1][b] - xa, ya - fd[1][b], &g0[j], &f1);
            least = g0[j] < least ? g0[j] : least;
        }
        m0 = least < m0 ? least : m0;
    }
    @P@_limits(m0, &below, &upto);
#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
    m1 = 0.0; /* every secondary is 0: the first point within the tolerance */
    for (j = 0; j < @PU@_GRID * @PU@_GRID - 1; ++j)
        if (g0[j] <= upto) break;
    best = j;
#else
    m1 = HUGE_VAL;
    for (j = 0; j < @PU@_GRID * @PU@_GRID; ++j) {
        if (!(g0[j] <= upto)) continue;
        a = j / @PU@_GRID; /* the secondary as the first pass computed it */
        b = j % @PU@_GRID;
        @P@_merit_of(fv[1][b] - (fv[0][a] + base_t + tau_d), (fd[0][a] + base_k - k_d) -
                     fd[1][b], &f0, &f1);
        if (f1 < m1) {
            best = j;
            m1 = f1;
        }
    }
#endif
    ja = best / @PU@_GRID;
    jb = best % @PU@_GRID;
    m0 = g0[best];
    p1 = @P@_grid_pressure(lo1, hi1, ja);
    p2 = @P@_grid_pressure(lo2, hi2, jb);
    /* the start's linearisation from the same values, a chamber's slopes on a full side from
     * the fixed tables (its cells are often not needed again) */
    for (ch = 0; ch < 2; ++ch) {
        a = ch == 0 ? ja : jb;
        if (full[ch]) @P@_fixed_slopes(d, ch, a, &fp[ch][a], &fq[ch][a]);
        n[ch][0] = ch == 0 ? p1 : p2;
        n[ch][1] = fv[ch][a];
        n[ch][2] = fp[ch][a];
        n[ch][3] = fd[ch][a];
        n[ch][4] = fq[ch][a];
    }
    @P@_descend(d, base_t, base_k, tau_d, k_d, box, p1, p2, m0, m1, n[0], n[1], out);
    /* a chamber left slack (its column of E zero to RANK_TOL relative): one restart from
     * its next grid pressure up, the better end kept */
    if (out->code == @PU@_CODE_NOT_UNIQUE) {
        double up = NAN, s1 = NAN, s2 = NAN, ms[6];
        double flat = @PU@_RANK_TOL * @P@_max(@P@_max(fabs(out->m[2]), fabs(out->m[3])),
                                              @P@_max(fabs(out->m[4]), fabs(out->m[5])));
        if (fabs(out->m[2]) + fabs(out->m[4]) <= flat) {
            up = @P@_grid_above(lo1, hi1, out->p1);
            s1 = up;
            s2 = out->p2;
        } else if (fabs(out->m[3]) + fabs(out->m[5]) <= flat) {
            up = @P@_grid_above(lo2, hi2, out->p2);
            s1 = out->p1;
            s2 = up;
        }
        if (up >= up) { /* not NaN */
            @P@_model(d, base_t, base_k, s1, s2, ms);
            @P@_merit(ms[0], ms[1], tau_d, k_d, &f0, &f1);
            @P@_descend(d, base_t, base_k, tau_d, k_d, box, s1, s2, f0, f1, @P@_no_memo,
                        @P@_no_memo, &q);
            if (@P@_better(q.m0, q.m1, out->m0, out->m1)) *out = q;
        }
    }
}

/* branch_and_bound.solve, the family's solve hook: the local search, then its certificate;
 * returns the code, p and the linearisation there */
static int @P@_solve_at(double theta, double z, double tau_d, double k_d,
                        const double box[4], double *p1_out, double *p2_out, double e[4],
                        double r[2]) {
    double base_t, base_k, fv[2][@PU@_GRID + 1], fd[2][@PU@_GRID + 1], p1, p2;
    int certified, met, code;
    @P@_demand d;
    @P@_end g;
    @P@_start(theta, &d);
#if @PU@_BAND
    z = @P@_clip(z, -1.0, 1.0); /* the branch (branch_and_bound.solve_at) */
    if (z < 0.0 || z > 0.0) @P@_branch_cells(&d, z);
#else
    (void)z; /* no hysteresis band: every branch is the centre model */
#endif
    @P@_fixed_all(&d, fv, fd);
    @P@_passive((const double (*)[@PU@_GRID + 1])fv, (const double (*)[@PU@_GRID + 1])fd,
                &base_t, &base_k);
    @P@_local_solve(&d, fv, fd, base_t, base_k, tau_d, k_d, box, &g);
#if @PU@_CERTIFY
    certified = @P@_certify(&d, base_t, base_k, tau_d, k_d, box, &g, &met);
#else
    {
        /* no certificate (the single-precision build): the local end as it is. Met: both
         * errors within NL_CERT_ABS of their scales (as certify decides it); an end the
         * iteration cap stopped while it still moved is uncertified (ITERATION_LIMIT) */
        double scale_t, scale_k;
        @P@_scales(&d, base_t, base_k, tau_d, k_d, box, &scale_t, &scale_k);
        met = fabs(g.m[0] - tau_d) <= @PU@_NL_CERT_ABS * scale_t &&
              fabs(g.m[1] - k_d) <= @PU@_NL_CERT_ABS * scale_k;
        certified = met || g.converged;
    }
#endif
    p1 = g.p1;
    p2 = g.p2;
    if (!certified)
        code = @PU@_CODE_ITERATION_CAP;
    else if (met)
        code = @PU@_CODE_MET;
    else if (g.code == @PU@_CODE_NOT_UNIQUE)
        code = @PU@_CODE_NOT_UNIQUE;
    else
        code = @PU@_CODE_SATURATED;
    e[0] = g.m[2]; e[1] = g.m[3]; e[2] = g.m[4]; e[3] = g.m[5];
    r[0] = g.m[0] - (g.m[2] * p1 + g.m[3] * p2);
    r[1] = g.m[1] - (g.m[4] * p1 + g.m[5] * p2);
    *p1_out = p1;
    *p2_out = p2;
    return code;
}

static void @P@_linearisation(double theta, double p1, double p2, double m[6]) {
    double base_t, base_k, fv[2][@PU@_GRID + 1], fd[2][@PU@_GRID + 1];
    @P@_demand d;
    @P@_start(theta, &d);
    @P@_fixed_all(&d, fv, fd);
    @P@_passive((const double (*)[@PU@_GRID + 1])fv, (const double (*)[@PU@_GRID + 1])fd,
                &base_t, &base_k);
    @P@_model(&d, base_t, base_k, p1, p2, m);
}

void @P@_matrices(double theta, double p1, double p2, double E[4], double r[2]) {
    double m[6];
    @P@_linearisation(@P@_clip(theta, @PU@_THETA_LO, @PU@_THETA_HI), p1, p2, m);
    E[0] = m[2]; E[1] = m[3]; E[2] = m[4]; E[3] = m[5];
    r[0] = m[0] - (m[2] * p1 + m[3] * p2);
    r[1] = m[1] - (m[4] * p1 + m[5] * p2);
}

/* the family's model hook: torque and stiffness at a point */
static void @P@_model_at(double theta, double p1, double p2, double *tau, double *k) {
    double m[6];
    @P@_linearisation(theta, p1, p2, m);
    *tau = m[0];
    *k = m[1];
}

double @P@_torque(double theta, double p1, double p2) {
    double tau, k;
    @P@_model_at(@P@_clip(theta, @PU@_THETA_LO, @PU@_THETA_HI), p1, p2, &tau, &k);
    return tau;
}

double @P@_stiffness(double theta, double p1, double p2) {
    double tau, k;
    @P@_model_at(@P@_clip(theta, @PU@_THETA_LO, @PU@_THETA_HI), p1, p2, &tau, &k);
    return k;
}
