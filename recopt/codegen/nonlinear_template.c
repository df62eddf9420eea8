/* ---- the nonlinear allocation: a line-by-line port of
 * recopt/allocation/kernels/gauss_newton.py (start grid, Gauss-Newton with the exact box
 * QP above as its step, halving line search, Levenberg-Marquardt steps where it fails,
 * second-order correction with a priority, one restart for a slack chamber), as the
 * pipeline's model and solve hooks.
 * Bounded loops: @PU@_GRID^2 start sums, at most 2 x @PU@_MAX_ITER iterations of at most
 * @PU@_NL_HALVINGS + 1 + @PU@_NL_DAMPINGS trial points. ---- */

/* the knot interval t[i] <= x < t[i+1] (3 <= i < n_basis), ends extended: the number of
 * interior knots at or below x (nonlinear._span) */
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

/* a demand's evaluation state (nonlinear._demand): the angle's span and offset, and the
 * cells' cubics in u at that angle, each computed on its first use (filled) */
typedef struct {
    int it;
    double v;
    int filled[2][@PU@_NP - 3];
    double w[2][@PU@_NP - 3][12];
} @P@_demand;

static void @P@_start(double theta, @P@_demand *d) {
    int c, j;
    d->it = @P@_span(@P@_tt, @PU@_NT, theta);
    d->v = theta - @P@_tt[d->it];
    for (c = 0; c < 2; ++c)
        for (j = 0; j < @PU@_NP - 3; ++j) d->filled[c][j] = 0;
}

/* chamber c's value, d/dp, d/dtheta and d2/dtheta dp at p (nonlinear._chamber) */
static void @P@_chamber(@P@_demand *d, int c, double p, double out[4]) {
    int ip = @P@_span_pressure(p), n;
    double *w = d->w[c][ip - 3], u, u2, v = d->v, v2;
    if (!d->filled[c][ip - 3]) {
        const double (*a)[4] = @P@_cells[c][d->it - 3][ip - 3];
        v2 = v * v;
        for (n = 0; n < 4; ++n) {
            w[n] = (a[3][n] * v + a[2][n]) * v2 + (a[1][n] * v + a[0][n]);
            w[4 + n] = a[4][n] * v2 + (a[5][n] * v + a[1][n]);
        }
        w[8] = 3.0 * w[3];
        w[9] = 2.0 * w[2];
        w[10] = 3.0 * w[7];
        w[11] = 2.0 * w[6];
        d->filled[c][ip - 3] = 1;
    }
    u = p - @P@_tp[ip];
    u2 = u * u; /* Estrin's form, as nonlinear._chamber */
    out[0] = (w[3] * u + w[2]) * u2 + (w[1] * u + w[0]);
    out[1] = w[8] * u2 + (w[9] * u + w[1]);
    out[2] = (w[7] * u + w[6]) * u2 + (w[5] * u + w[4]);
    out[3] = w[10] * u2 + (w[11] * u + w[5]);
}

/* the a-th start-grid pressure from lo to hi (nonlinear._grid_pressure) */
static double @P@_grid_pressure(double lo, double hi, int a) {
    return lo + (hi - lo) * ((double)a / (@PU@_GRID - 1));
}

/* both chambers' value fv[c][a] and d/dtheta fd[c][a] at every fixed pressure a
 * (nonlinear._fixed), in one sweep over the demand's row of the table (its rows m < 6);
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
}

/* chamber c's d/dp and d2/dtheta dp at the a-th fixed pressure (nonlinear._fixed_slopes) */
static void @P@_fixed_slopes(const @P@_demand *d, int c, int a, double *dp, double *dtp) {
    const double (*f)[@PU@_GRID + 1] = @P@_fixed[d->it - 3][c];
    double v = d->v;
    *dp = ((f[9][a] * v + f[8][a]) * v + f[7][a]) * v + f[6][a];
    *dtp = (f[10][a] * v + f[11][a]) * v + f[7][a];
}

/* the passive terms counted once (nonlinear._passive): the chambers at 0 bar, the last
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

/* _model with each chamber's last evaluation remembered (nonlinear._pair): memo = (p,
 * value, d/dp, d/dtheta, d2/dtheta dp) */
static void @P@_pair(@P@_demand *d, double base_t, double base_k, double p1, double p2,
                     double n1[5], double n2[5], double m[6]) {
    if (!(p1 == n1[0])) {
        @P@_chamber(d, 0, p1, n1 + 1);
        n1[0] = p1;
    }
    if (!(p2 == n2[0])) {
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

/* nonlinear._merit_of: the merit of the errors e_tau and e_K */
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

/* b0 -/+ its merit tolerance (nonlinear._limits) */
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
 * by no more than its tolerance (nonlinear._no_gain): the line search would then find no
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
 * step (residual d) plus lam |s|^2 (Cramer's rule), clipped to the box (nonlinear._damped) */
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

/* nonlinear._descend: Gauss-Newton from (p1, p2), whose merit is (m0, m1); its end */
typedef struct {
    double p1, p2, m0, m1, m[6];
    int code, converged;
} @P@_end;

static void @P@_descend(@P@_demand *d, double base_t, double base_k, double tau_d,
                        double k_d, const double box[4], double p1, double p2, double m0,
                        double m1, const double n1_start[5], const double n2_start[5],
                        @P@_end *out) {
    int a, iter, h, code = @PU@_CODE_SATURATED, converged = 0, accepted;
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
         * box shifted by p (nonlinear._descend) */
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
         * not met) Levenberg-Marquardt targets ever more damped (nonlinear._descend) */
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
            @P@_pair(d, base_t, base_k, c1, c2, n1, n2, mc);
#if @PU@_PRIORITY != @PU@_PRIORITY_NONE
            {
#if @PU@_PRIORITY == @PU@_PRIORITY_TORQUE
                double g1 = mc[2], g2 = mc[3], err = mc[0] - tau_d;
#else
                double g1 = mc[4], g2 = mc[5], err = mc[1] - k_d;
#endif
                double gg = g1 * g1 + g2 * g2;
                if (gg > 0.0) {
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
            converged = code != @PU@_CODE_MET;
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

/* a chamber memo of _pair that matches no pressure (nonlinear._NO_MEMO) */
static const double @P@_no_memo[5] = {NAN, 0.0, 0.0, 0.0, 0.0};

/* the least start-grid pressure from lo to hi above p, NaN if none (nonlinear._grid_above) */
static double @P@_grid_above(double lo, double hi, double p) {
    int a;
    double g;
    for (a = 0; a < @PU@_GRID; ++a) {
        g = @P@_grid_pressure(lo, hi, a);
        if (g > p) return g;
    }
    return NAN;
}

/* recopt.allocation.kernels.gauss_newton.solve, the family's solve hook: returns the
 * code; p and the linearisation there */
static int @P@_solve_at(double theta, double z, double tau_d, double k_d,
                        const double box[4], double *p1_out, double *p2_out, double e[4],
                        double r[2]) {
    int a, b, j, ch, ja, jb, best = 0, full[2];
    /* chamber c's value fv, d/dtheta fd, d/dp fp and d2/dtheta dp fq at each grid pressure */
    double base_t, base_k, fv[2][@PU@_GRID + 1], fd[2][@PU@_GRID + 1], fp[2][@PU@_GRID],
        fq[2][@PU@_GRID], c[4], n[2][5];
    double lo1 = box[0], hi1 = box[1], lo2 = box[2], hi2 = box[3];
    double g0[@PU@_GRID * @PU@_GRID], g1[@PU@_GRID * @PU@_GRID], row[@PU@_GRID];
    double p1, p2, m0, m1, f0, f1, below, upto;
    @P@_demand d;
    @P@_end g, q;
    (void)z; /* a spline model has no hysteresis branches */
    @P@_start(theta, &d);
    @P@_fixed_all(&d, fv, fd);
    @P@_passive((const double (*)[@PU@_GRID + 1])fv, (const double (*)[@PU@_GRID + 1])fd,
                &base_t, &base_k);
    /* the start grid, each chamber on its side of the box: on the full side (no rate limit
     * this call) the fixed pressures' values, else the chamber at the side's own grid */
    for (ch = 0; ch < 2; ++ch) {
        double lo = box[2 * ch], hi = box[2 * ch + 1];
        full[ch] = lo == @PU@_P_MIN && hi == @PU@_P_MAX;
        if (full[ch]) continue; /* the slopes only at the start (below) */
        for (a = 0; a < @PU@_GRID; ++a) {
            @P@_chamber(&d, ch, @P@_grid_pressure(lo, hi, a), c);
            fv[ch][a] = c[0];
            fp[ch][a] = c[1];
            fd[ch][a] = c[2];
            fq[ch][a] = c[3];
        }
    }
    /* the start (ja, jb): of the grid points whose primary merit is the least one to the
     * merit tolerance, the one with the least secondary, the first of equals
     * (nonlinear.solve); the least primary row by row, in parallel chains without branches */
    for (a = 0; a < @PU@_GRID; ++a) {
        double xa = fv[0][a] + base_t + tau_d, ya = fd[0][a] + base_k - k_d, least = HUGE_VAL;
        for (b = 0; b < @PU@_GRID; ++b) {
            j = a * @PU@_GRID + b;
            @P@_merit_of(fv[1][b] - xa, ya - fd[1][b], &g0[j], &g1[j]);
            least = g0[j] < least ? g0[j] : least;
        }
        row[a] = least;
    }
    m0 = row[0];
    for (a = 1; a < @PU@_GRID; ++a) m0 = row[a] < m0 ? row[a] : m0;
    @P@_limits(m0, &below, &upto);
#if @PU@_PRIORITY == @PU@_PRIORITY_NONE
    m1 = 0.0; /* every secondary is 0: the first point within the tolerance */
    for (j = 0; j < @PU@_GRID * @PU@_GRID - 1; ++j)
        if (g0[j] <= upto) break;
    best = j;
#else
    m1 = HUGE_VAL;
    for (j = 0; j < @PU@_GRID * @PU@_GRID; ++j)
        if (g0[j] <= upto && g1[j] < m1) {
            best = j;
            m1 = g1[j];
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
        if (full[ch]) @P@_fixed_slopes(&d, ch, a, &fp[ch][a], &fq[ch][a]);
        n[ch][0] = ch == 0 ? p1 : p2;
        n[ch][1] = fv[ch][a];
        n[ch][2] = fp[ch][a];
        n[ch][3] = fd[ch][a];
        n[ch][4] = fq[ch][a];
    }
    @P@_descend(&d, base_t, base_k, tau_d, k_d, box, p1, p2, m0, m1, n[0], n[1], &g);
    /* a chamber left slack (its column of E zero to RANK_TOL relative): one restart from
     * its next grid pressure up, the better end kept */
    if (g.code == @PU@_CODE_NOT_UNIQUE) {
        double up = NAN, s1 = NAN, s2 = NAN, ms[6];
        double flat = @PU@_RANK_TOL * @P@_max(@P@_max(fabs(g.m[2]), fabs(g.m[3])),
                                              @P@_max(fabs(g.m[4]), fabs(g.m[5])));
        if (fabs(g.m[2]) + fabs(g.m[4]) <= flat) {
            up = @P@_grid_above(lo1, hi1, g.p1);
            s1 = up;
            s2 = g.p2;
        } else if (fabs(g.m[3]) + fabs(g.m[5]) <= flat) {
            up = @P@_grid_above(lo2, hi2, g.p2);
            s1 = g.p1;
            s2 = up;
        }
        if (up == up) {
            @P@_model(&d, base_t, base_k, s1, s2, ms);
            @P@_merit(ms[0], ms[1], tau_d, k_d, &f0, &f1);
            @P@_descend(&d, base_t, base_k, tau_d, k_d, box, s1, s2, f0, f1, @P@_no_memo,
                        @P@_no_memo, &q);
            if (@P@_better(q.m0, q.m1, g.m0, g.m1)) g = q;
        }
    }
    e[0] = g.m[2]; e[1] = g.m[3]; e[2] = g.m[4]; e[3] = g.m[5];
    r[0] = g.m[0] - (g.m[2] * g.p1 + g.m[3] * g.p2);
    r[1] = g.m[1] - (g.m[4] * g.p1 + g.m[5] * g.p2);
    *p1_out = g.p1;
    *p2_out = g.p2;
    return g.converged ? g.code : @PU@_CODE_ITERATION_CAP;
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
