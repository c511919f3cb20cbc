/*
 * HPAMDController: c_k = sat(G y_k + sum_i K_i c_(k-i)), sampled at the
 * instants t_0 + k Δt, applied from the first communication point at least
 * max(h, τ) after its sample (FMI co-simulation has no direct feedthrough),
 * held.  The same law and timing as hpamd_fmu/controller_law.py and
 * control_design.multirate (see docs/FMU.md, "Timing").
 *
 * The variables are the groups of hpamd_variables.h (r sensors, k forces);
 * the parameters, from the gains to `step`, are one array in group order.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hpamd_core.h"
#include "hpamd_variables.h"

#define NAME "HPAMDController"
#define MAX_PENDING 64
#define ND 4 /* delays of the command gains */
#define MAX_SENSORS 240
#define MAX_FORCES 8

/* The run state's head; the doubles follow it in the same block. */
typedef struct {
    int32_t initialized, npending;
    int64_t next_sample; /* k of the next sample instant t0 + k Δt */
    double t0, time;     /* start time, current communication point */
    int32_t warned, unused; /* the step warning was given */
} run_head;

/* The loop's stability at the steps h = Δt/N of the build's table
 * (hpamd_fmu.stability): per step, Jacobi and Gauss-Seidel. */
enum { ST_STEP, ST_STABLE_J, ST_RADIUS_J, ST_DAMPING_J, ST_STABLE_GS, ST_RADIUS_GS,
       ST_DAMPING_GS, ST_COLUMNS };
static const char *const ST_LINES[ST_COLUMNS] = {
    "stability_steps", "stability_stable_jacobi", "stability_radius_jacobi",
    "stability_damping_jacobi", "stability_stable_gauss_seidel",
    "stability_radius_gauss_seidel", "stability_damping_gauss_seidel"};
#define MAX_ROWS 1000

typedef struct {
    int32_t r, k, npar;
    long par_of[HPAMD_CONTROLLER_NGROUPS]; /* offset of each parameter group in par */
    size_t size;                           /* bytes of the run state */
    double *block;                         /* the run state */
    run_head *run;
    double *in, *force, *par, *hist, *pend_time, *pend_value;
    int32_t nrows;
    double *table[ST_COLUMNS]; /* nrows each; NULL: no table */
    double checked_h;          /* the last step looked up in the table */
} controller;

#define DT(c) ((c)->par[(c)->par_of[HPAMD_CONTROLLER_DT]])
#define DELAY(c) ((c)->par[(c)->par_of[HPAMD_CONTROLLER_DELAY]])
#define STEP(c) ((c)->par[(c)->par_of[HPAMD_CONTROLLER_STEP]])
#define GAIN(c, j, i) ((c)->par[(c)->par_of[HPAMD_CONTROLLER_GAIN] + (j) * (c)->r + (i)])
#define LIMIT(c, j) ((c)->par[(c)->par_of[HPAMD_CONTROLLER_FORCE_LIMIT] + (j)])
#define COMMAND(c, d, j, l) \
    ((c)->par[(c)->par_of[HPAMD_CONTROLLER_COMMAND_GAIN] + ((d) * (c)->k + (j)) * (c)->k + (l)])

static void dims(const void *mv, int32_t *d) {
    const controller *c = (const controller *)mv;
    d[HPAMD_CONTROLLER_DIM_SENSORS] = c->r;
    d[HPAMD_CONTROLLER_DIM_FORCES] = c->k;
}

static void free_model(void *mv) {
    controller *c = (controller *)mv;
    if (!c) return;
    free(c->block);
    free(c->table[0]);
    free(c);
}

/* The stability table, if the build shipped one; every value checked. */
static int read_table(controller *c, hpamd_resource *r, const hpamd_env *env) {
    int n, col, i;
    if (!hpamd_resource_has(r, ST_LINES[ST_STEP])) return 0;
    n = hpamd_resource_count(r, ST_LINES[ST_STEP]);
    if (n < 1 || n > MAX_ROWS) {
        hpamd_logf(env, HPAMD_ERROR, "%s: '%s' must have 1 to %d steps",
                   hpamd_resource_path(r), ST_LINES[ST_STEP], MAX_ROWS);
        return -1;
    }
    c->table[0] = (double *)calloc((size_t)(n * ST_COLUMNS), sizeof(double));
    if (!c->table[0]) return -1;
    for (col = 0; col < ST_COLUMNS; ++col) {
        double *v = c->table[col] = c->table[0] + col * n;
        if (hpamd_resource_reals(r, ST_LINES[col], n, v) != 0) return -1;
        for (i = 0; i < n; ++i) {
            int ok = col == ST_STEP ? (isfinite(v[i]) && v[i] > 0)
                     : (col == ST_STABLE_J || col == ST_STABLE_GS) ? (v[i] == 0 || v[i] == 1)
                     : (col == ST_RADIUS_J || col == ST_RADIUS_GS) ? (isfinite(v[i]) && v[i] >= 0)
                     : isfinite(v[i]);
            if (!ok) {
                hpamd_logf(env, HPAMD_ERROR, "%s: value %d of '%s' is not valid",
                           hpamd_resource_path(r), i + 1, ST_LINES[col]);
                return -1;
            }
        }
    }
    c->nrows = n;
    return 0;
}

static void *load(hpamd_resource *r, const hpamd_env *env) {
    controller *c = (controller *)calloc(1, sizeof *c);
    int32_t d[HPAMD_CONTROLLER_NDIMS];
    size_t n;
    int g;
    if (!c) return NULL;
    if (hpamd_resource_int(r, "sensors", 1, MAX_SENSORS, &c->r) != 0 ||
        hpamd_resource_int(r, "forces", 1, MAX_FORCES, &c->k) != 0) {
        free(c);
        return NULL;
    }
    dims(c, d);
    for (g = HPAMD_CONTROLLER_GAIN; g < HPAMD_CONTROLLER_NGROUPS; ++g)
        c->par_of[g] = hpamd_group_start(&hpamd_controller_layout, d, g) -
                       hpamd_group_start(&hpamd_controller_layout, d, HPAMD_CONTROLLER_GAIN);
    c->npar = (int32_t)(hpamd_group_start(&hpamd_controller_layout, d,
                                          HPAMD_CONTROLLER_NGROUPS) -
                        hpamd_group_start(&hpamd_controller_layout, d, HPAMD_CONTROLLER_GAIN));
    n = sizeof(run_head) / sizeof(double) + (size_t)(c->r + c->k + c->npar + ND * c->k +
                                                     MAX_PENDING + MAX_PENDING * c->k);
    c->block = (double *)calloc(n, sizeof(double));
    if (!c->block) {
        free(c);
        return NULL;
    }
    c->size = n * sizeof(double);
    c->run = (run_head *)(void *)c->block;
    c->in = c->block + sizeof(run_head) / sizeof(double);
    c->force = c->in + c->r;
    c->par = c->force + c->k;
    c->hist = c->par + c->npar;
    c->pend_time = c->hist + ND * c->k;
    c->pend_value = c->pend_time + MAX_PENDING;
    if (read_table(c, r, env) != 0) {
        free_model(c);
        return NULL;
    }
    return c;
}

static double *real(void *mv, int group, int index) {
    controller *c = (controller *)mv;
    if (group == HPAMD_CONTROLLER_SENSOR) return c->in + index;
    if (group == HPAMD_CONTROLLER_FORCE) return c->force + index;
    return c->par + c->par_of[group] + index;
}

static int32_t *no_boolean(void *mv, int group, int index) {
    (void)mv; (void)group; (void)index;
    return NULL;
}

static char *no_string(void *mv, int group, int index) {
    (void)mv; (void)group; (void)index;
    return NULL;
}

static const char *tunable_problem(const void *mv, int group, int index, double v) {
    (void)mv; (void)index;
    if (group == HPAMD_CONTROLLER_FORCE_LIMIT)
        return (isnan(v) || !(v > 0)) ? "must be positive (inf for none)" : NULL;
    return isfinite(v) ? NULL : "must be a finite number";
}

/* Every problem with the parameters (all of them, not only the first). */
static void check(const void *mv, hpamd_problems *pr, const hpamd_env *env) {
    const controller *c = (const controller *)mv;
    double dt = DT(c), delay = DELAY(c), step = STEP(c);
    int g, i, count = pr->count;
    for (g = HPAMD_CONTROLLER_GAIN; g < HPAMD_CONTROLLER_NGROUPS; ++g) {
        int n = (int)(g + 1 < HPAMD_CONTROLLER_NGROUPS ? c->par_of[g + 1] : c->npar) -
                (int)c->par_of[g];
        for (i = 0; i < n; ++i) {
            double v = c->par[c->par_of[g] + i];
            if (g == HPAMD_CONTROLLER_FORCE_LIMIT ? (isnan(v) || !(v > 0)) : !isfinite(v))
                hpamd_problem(pr, env, NAME, g == HPAMD_CONTROLLER_FORCE_LIMIT
                              ? "%s must be positive (inf for none), got %g N"
                              : "%s must be a finite number, got %g", hpamd_name(env, g, i), v);
        }
    }
    if (isfinite(dt) && !(dt > 0))
        hpamd_problem(pr, env, NAME, "dt must be positive, got %g s", dt);
    if (isfinite(delay) && delay < 0)
        hpamd_problem(pr, env, NAME, "delay must be non-negative, got %g s", delay);
    if (isfinite(step) && !(step > 0))
        hpamd_problem(pr, env, NAME, "step must be positive, got %g s", step);
    if (pr->count == count) {
        double ratio = dt / step, k = floor(ratio + 0.5);
        char b1[32], b2[32];
        if (k < 1 || fabs(ratio - k) > HPAMD_TIME_RTOL * fmax(1.0, ratio))
            hpamd_problem(pr, env, NAME, "step %s s does not divide dt %s s (ratio %.12g)",
                          hpamd_num(b1, step), hpamd_num(b2, dt), ratio);
        if (delay >= (MAX_PENDING - 2) * dt)
            hpamd_problem(pr, env, NAME, "delay %s s must be less than %d sample periods",
                          hpamd_num(b1, delay), MAX_PENDING - 2);
    }
}

static int initialize(void *mv, double start_time, const hpamd_env *env) {
    controller *c = (controller *)mv;
    (void)env;
    c->run->t0 = c->run->time = start_time;
    c->run->next_sample = 0;
    c->run->npending = 0;
    memset(c->hist, 0, sizeof(double) * (size_t)(ND * c->k));
    c->run->initialized = 1;
    c->run->warned = 0;
    c->checked_h = 0.0;
    return HPAMD_OK;
}

/* HPAMD_WARNING (logged) the first time a step of the table whose loop is
 * unstable under Jacobi coupling is taken; the text is that of
 * hpamd_fmu.stability.warning_text. */
static int step_warning(controller *c, double h, const hpamd_env *env) {
    double largest = 0.0;
    char b1[32], b2[32], b3[32], b4[32], other[160];
    int i, row = -1;
    if (c->run->warned || c->nrows == 0 || h == c->checked_h) return HPAMD_OK;
    c->checked_h = h;
    for (i = 0; i < c->nrows; ++i) {
        if (fabs(c->table[ST_STEP][i] - h) <= 1e-9 * h) row = i;
        if (c->table[ST_STABLE_J][i] != 0 && c->table[ST_STEP][i] > largest)
            largest = c->table[ST_STEP][i];
    }
    if (row < 0 || c->table[ST_STABLE_J][row] != 0) return HPAMD_OK;
    c->run->warned = 1;
    if (c->table[ST_STABLE_GS][row] != 0)
        snprintf(other, sizeof other, "Gauss-Seidel coupling, structure first: stable at this "
                 "step");
    else
        snprintf(other, sizeof other, "Gauss-Seidel coupling, structure first: unstable too, "
                 "spectral radius %.6g", c->table[ST_RADIUS_GS][row]);
    if (largest > 0.0) snprintf(b4, sizeof b4, "%s", hpamd_num(b3, largest));
    hpamd_logf(env, HPAMD_WARNING, NAME ": the co-simulated loop is unstable with the "
               "communication step h = %s s (Jacobi coupling, delay %s s): spectral radius "
               "%.6g per dt = %s s, smallest damping ratio %.4g; the response will grow; "
               "%s%s%s (%s)", hpamd_num(b1, h), hpamd_num(b2, DELAY(c)),
               c->table[ST_RADIUS_J][row], hpamd_num(b3, DT(c)), c->table[ST_DAMPING_J][row],
               largest > 0.0 ? "the largest stable step is " : "no step of the table is stable",
               largest > 0.0 ? b4 : "", largest > 0.0 ? " s" : "", other);
    return HPAMD_WARNING;
}

/* Σ g_i x_i without spurious overflow: when the plain sum is not finite,
 * the terms are summed as mantissas scaled to the largest exponent, so that
 * the result is the correctly signed huge value (or ±inf past DBL_MAX). */
static double safe_sum(int n, const double *g, const double *x) {
    double s = 0.0;
    int i, e, emax = INT32_MIN;
    for (i = 0; i < n; ++i) {
        int eg, ey;
        double m = frexp(g[i], &eg) * frexp(x[i], &ey);
        if (m != 0.0 && eg + ey > emax) emax = eg + ey;
    }
    if (emax == INT32_MIN) return 0.0;
    for (i = 0; i < n; ++i) {
        int eg, ey;
        double m = frexp(g[i], &eg) * frexp(x[i], &ey);
        if (m != 0.0) {
            e = eg + ey - emax;
            s += e < -1100 ? 0.0 : ldexp(m, e);
        }
    }
    return ldexp(s, emax);
}

/* "name = value, ..." of the sensors (for a message). */
static void list_inputs(const controller *c, const hpamd_env *env, char *buf, size_t cap) {
    size_t used = 0;
    int i;
    buf[0] = '\0';
    for (i = 0; i < c->r && used < cap; ++i)
        used += (size_t)snprintf(buf + used, cap - used, "%s%s = %g", i ? ", " : "",
                                 hpamd_name(env, HPAMD_CONTROLLER_SENSOR, i), c->in[i]);
}

/* "actuator_force kept at 1 N, ..." (for a message). */
static void list_kept(const controller *c, const hpamd_env *env, char *buf, size_t cap) {
    size_t used = 0;
    int j;
    char b[32];
    buf[0] = '\0';
    for (j = 0; j < c->k && used < cap; ++j)
        used += (size_t)snprintf(buf + used, cap - used, "%s%s kept at %s N", j ? ", " : "",
                                 hpamd_name(env, HPAMD_CONTROLLER_FORCE, j),
                                 hpamd_num(b, c->force[j]));
}

/* The saturated command of force j from the sensors and the past commands;
 * HPAMD_DISCARD (logged) if it overflows and there is no limit. */
static int command(const controller *c, int j, double t, double *u, const hpamd_env *env) {
    double lim = LIMIT(c, j), s, cmd;
    int i, d, l;
    char b1[32];
    /* Left to right, as the python kind: G y, then the command terms. */
    s = GAIN(c, j, 0) * c->in[0];
    for (i = 1; i < c->r; ++i) s += GAIN(c, j, i) * c->in[i];
    cmd = COMMAND(c, 0, j, 0) * c->hist[0];
    for (d = 0; d < ND; ++d)
        for (l = 0; l < c->k; ++l)
            if (d || l) cmd += COMMAND(c, d, j, l) * c->hist[d * c->k + l];
    s += cmd;
    if (!isfinite(s)) {
        double g[MAX_SENSORS + ND * MAX_FORCES], x[MAX_SENSORS + ND * MAX_FORCES];
        int n = 0;
        for (i = 0; i < c->r; ++i, ++n) {
            g[n] = GAIN(c, j, i);
            x[n] = c->in[i];
        }
        for (d = 0; d < ND; ++d)
            for (l = 0; l < c->k; ++l, ++n) {
                g[n] = COMMAND(c, d, j, l);
                x[n] = c->hist[d * c->k + l];
            }
        s = safe_sum(n, g, x);
    }
    s = s > lim ? lim : (s < -lim ? -lim : s);
    if (!isfinite(s)) {
        char kept[512];
        list_kept(c, env, kept, sizeof kept);
        hpamd_logf(env, HPAMD_DISCARD, NAME ": the command at t = %s s overflows and %s is "
                   "inf: step discarded, %s", hpamd_num(b1, t),
                   hpamd_name(env, HPAMD_CONTROLLER_FORCE_LIMIT, j), kept);
        return HPAMD_DISCARD;
    }
    *u = s;
    return HPAMD_OK;
}

static int do_step(void *mv, double t, double h, const hpamd_env *env) {
    controller *c = (controller *)mv;
    run_head *run = c->run;
    double dt = DT(c), tol, ratio, k, ts;
    int at_sample, i, j;
    char b1[32], b2[32], b3[32], b4[32];
    if (!run->initialized) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": doStep before a successful initialisation");
        return HPAMD_ERROR;
    }
    if (!isfinite(t) || !isfinite(h) || !(h > 0)) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": doStep(t = %g s, h = %g s): the time must be "
                   "finite and the step positive and finite", t, h);
        return HPAMD_ERROR;
    }
    tol = 1e-6 * h;
    if (fabs(t - run->time) > tol) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": doStep at t = %s s, expected %s s (steps must "
                   "follow each other)", hpamd_num(b1, t), hpamd_num(b2, run->time));
        return HPAMD_ERROR;
    }
    ratio = dt / h;
    k = floor(ratio + 0.5);
    if (k < 1 || fabs(ratio - k) > HPAMD_TIME_RTOL * fmax(1.0, ratio)) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": communication step h = %s s does not divide "
                   "dt %s s (ratio %.12g): step refused", hpamd_num(b1, h),
                   hpamd_num(b2, dt), ratio);
        return HPAMD_ERROR;
    }
    ts = run->t0 + (double)run->next_sample * dt;
    at_sample = fabs(t - ts) <= tol;
    if (!at_sample && t + h > ts + tol) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": the step from t = %s s with h = %s s passes the "
                   "sample instant %s s (dt %s s): step refused", hpamd_num(b1, t),
                   hpamd_num(b2, h), hpamd_num(b3, ts), hpamd_num(b4, dt));
        return HPAMD_ERROR;
    }
    for (i = 0; i < c->r; ++i)
        if (!isfinite(c->in[i])) {
            char inputs[1024], kept[512];
            list_inputs(c, env, inputs, sizeof inputs);
            list_kept(c, env, kept, sizeof kept);
            hpamd_logf(env, HPAMD_ERROR, NAME ": non-finite input at t = %s s (%s); step "
                       "refused, %s", hpamd_num(b1, t), inputs, kept);
            return HPAMD_ERROR;
        }
    if (at_sample) {
        double u[MAX_FORCES];
        int status;
        if (run->npending >= MAX_PENDING) {
            hpamd_logf(env, HPAMD_ERROR, NAME ": more than %d commands in flight", MAX_PENDING);
            return HPAMD_ERROR;
        }
        for (j = 0; j < c->k; ++j)
            if ((status = command(c, j, t, &u[j], env)) != HPAMD_OK) return status;
        c->pend_time[run->npending] = ts;
        memcpy(c->pend_value + run->npending * c->k, u, sizeof(double) * (size_t)c->k);
        run->npending++;
        memmove(c->hist + c->k, c->hist, sizeof(double) * (size_t)((ND - 1) * c->k));
        memcpy(c->hist, u, sizeof(double) * (size_t)c->k);
        run->next_sample++;
    }
    run->time = t + h;
    /* Apply every command whose delay has elapsed at the new point, within the
     * sample instants' tolerance (a host that adds up its steps, as Ecos does,
     * is 1e-12 s early after 11,621 steps of 1 ms). */
    while (run->npending > 0 &&
           run->time - c->pend_time[0] >= DELAY(c) - 1e-6 * h) {
        memcpy(c->force, c->pend_value, sizeof(double) * (size_t)c->k);
        memmove(c->pend_time, c->pend_time + 1, sizeof(double) * (size_t)(run->npending - 1));
        memmove(c->pend_value, c->pend_value + c->k,
                sizeof(double) * (size_t)((run->npending - 1) * c->k));
        run->npending--;
    }
    return step_warning(c, h, env);
}

static void *state(void *mv, size_t *size) {
    controller *c = (controller *)mv;
    *size = c->size;
    return c->block;
}

static int check_state(const void *mv, const void *bytes, const hpamd_env *env) {
    const controller *c = (const controller *)mv;
    const run_head *run = (const run_head *)bytes;
    const double *d = (const double *)bytes, *force = d + ((const double *)c->force - c->block);
    const double *pend = d + (c->pend_time - c->block);
    int i, bad = (run->initialized != 0 && run->initialized != 1) ||
                 (run->warned != 0 && run->warned != 1) || run->npending < 0 ||
                 run->npending > MAX_PENDING || run->next_sample < 0 || !isfinite(run->t0) ||
                 !isfinite(run->time);
    for (i = 0; i < c->k && !bad; ++i) bad = !isfinite(force[i]);
    for (i = 0; !bad && i < run->npending * (c->k + 1); ++i)
        bad = i < run->npending ? !isfinite(pend[i])
                                : !isfinite(pend[MAX_PENDING + i - run->npending]);
    if (bad) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": serialized state is inconsistent");
        return HPAMD_ERROR;
    }
    return HPAMD_OK;
}

static int restored(void *mv, const hpamd_env *env) {
    (void)env;
    ((controller *)mv)->checked_h = 0.0; /* the only thing derived from the run state */
    return HPAMD_OK;
}

const hpamd_model_ops hpamd_controller_ops = {
    NAME, 0x43544c33u /* "CTL3" */, &hpamd_controller_layout, load, free_model, dims, real,
    no_boolean, no_string, tunable_problem, check, initialize, do_step, state, check_state,
    restored};
