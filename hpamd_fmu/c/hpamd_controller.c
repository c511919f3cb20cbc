/*
 * HPAMDController core: c_k = sat(G y_k + sum_i K_i c_(k-i)), sampled at the
 * instants t_0 + k Δt, applied from the first communication point at least
 * max(h, τ) after its sample (FMI co-simulation has no direct feedthrough),
 * held.  The same law and timing as hpamd_fmu/controller_law.py and
 * control_design.multirate (see docs/FMU.md, "Timing").
 *
 * Dimensions (r sensors, k forces) and sensor names come from the resource
 * file.  Value references (hpamd_fmu.interface): 0..r-1 the sensors, r..r+k-1
 * actuator_force[_j], then the k x r gains (row by row), the k force limits,
 * the command gains of delays 1..4 (k x k each) (all tunable), dt, delay,
 * step (fixed).  The paper's pair (r = 2, k = 1): 0 roof_velocity,
 * 1 amd_velocity, 2 actuator_force, 3 gain_roof_velocity, 4 gain_amd_velocity,
 * 5 force_limit, 6..9 command_gain_1..4, 10 dt, 11 delay, 12 step.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "hpamd_core.h"

#define NAME "HPAMDController"
#define MAX_PENDING 64
#define MAXR HPAMD_MAX_SENSORS
#define MAXK HPAMD_MAX_AMDS
#define ND HPAMD_DELAYS
#define NPAR_MAX (MAXK * MAXR + MAXK + ND * MAXK * MAXK + 3)

typedef struct {
    int32_t r, k, npar;
    char sensor[MAXR][HPAMD_NAME_CAP];
    double in[MAXR];       /* the sensors */
    double force[MAXK];    /* actuator_force[_j] */
    double par[NPAR_MAX];  /* gains, limits, command gains, dt, delay, step */
    int32_t initialized;
    int32_t npending;
    int64_t next_sample;          /* k of the next sample instant t0 + k Δt */
    double t0, time;              /* start time, current communication point */
    double hist[ND][MAXK];        /* c_(k-1), .. (saturated) */
    double pend_time[MAX_PENDING];  /* sample instants of the commands in flight */
    double pend_value[MAX_PENDING][MAXK];
} controller;

/* Parameter offsets in par[]. */
static int p_gain(const controller *c, int j, int i) { return j * c->r + i; }
static int p_limit(const controller *c, int j) { return c->k * c->r + j; }
static int p_command(const controller *c, int d, int j, int l) {
    return c->k * c->r + c->k + (d * c->k + j) * c->k + l;
}
static int p_dt(const controller *c) { return c->npar - 3; }
static int p_delay(const controller *c) { return c->npar - 2; }
static int p_step(const controller *c) { return c->npar - 1; }

/* The name of parameter p (hpamd_fmu.interface's rule). */
static const char *par_name(const controller *c, int p, char *buf) {
    int base = c->k * c->r + c->k, single = c->k == 1;
    if (p == p_dt(c)) return "dt";
    if (p == p_delay(c)) return "delay";
    if (p == p_step(c)) return "step";
    if (p < c->k * c->r) {
        if (single) snprintf(buf, 96, "gain_%s", c->sensor[p % c->r]);
        else snprintf(buf, 96, "gain_%d_%s", p / c->r + 1, c->sensor[p % c->r]);
    } else if (p < base) {
        if (single) snprintf(buf, 96, "force_limit");
        else snprintf(buf, 96, "force_limit_%d", p - c->k * c->r + 1);
    } else {
        int q = p - base, d = q / (c->k * c->k), j = (q / c->k) % c->k, l = q % c->k;
        if (single) snprintf(buf, 96, "command_gain_%d", d + 1);
        else snprintf(buf, 96, "command_gain_%d_%d_%d", d + 1, j + 1, l + 1);
    }
    return buf;
}

static int is_limit(const controller *c, int p) {
    return p >= c->k * c->r && p < c->k * c->r + c->k;
}

static int load(void *mv, const char *dir, const hpamd_logger *lg) {
    controller *c = (controller *)mv;
    hpamd_resource *r = hpamd_resource_open(dir, lg);
    char model[64], buf[96];
    double dims[2];
    int i, bad = 0;
    memset(c, 0, sizeof *c);
    if (!r) return HPAMD_ERROR;
    if (hpamd_resource_word(r, "model", model, sizeof model) != 0 ||
        strcmp(model, NAME) != 0) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": the parameter file is not this model's");
        bad = 1;
    }
    bad = bad || hpamd_resource_reals(r, "sensors", 1, &dims[0]) != 0 ||
          hpamd_resource_reals(r, "forces", 1, &dims[1]) != 0;
    if (!bad && !(dims[0] >= 1 && dims[0] <= MAXR && dims[1] >= 1 && dims[1] <= MAXK &&
                  dims[0] == floor(dims[0]) && dims[1] == floor(dims[1]))) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": this FMU takes 1..%d sensors and 1..%d forces, "
                   "the parameter file has %g and %g", MAXR, MAXK, dims[0], dims[1]);
        bad = 1;
    }
    if (!bad) {
        c->r = (int32_t)dims[0];
        c->k = (int32_t)dims[1];
        c->npar = c->k * c->r + c->k + ND * c->k * c->k + 3;
    }
    for (i = 0; i < c->r && !bad; ++i)
        if (hpamd_resource_word_at(r, "input_names", i, c->sensor[i], HPAMD_NAME_CAP) != 0)
            bad = 1;
    for (i = 0; i < c->npar && !bad; ++i)
        if (hpamd_resource_reals(r, par_name(c, i, buf), 1, &c->par[i]) != 0) bad = 1;
    hpamd_resource_close(r);
    return bad ? HPAMD_ERROR : HPAMD_OK;
}

static unsigned vr_count(const void *mv) {
    const controller *c = (const controller *)mv;
    return (unsigned)(c->r + c->k + c->npar);
}

static int vr_type(const void *mv, unsigned vr) {
    return vr < vr_count(mv) ? HPAMD_REAL : HPAMD_NONE;
}

static int unknown(const hpamd_logger *lg, unsigned vr, const char *what) {
    hpamd_logf(lg, HPAMD_ERROR, NAME ": unknown %s value reference %u", what, vr);
    return HPAMD_ERROR;
}

static int get_real(const void *mv, unsigned vr, double *v, const hpamd_logger *lg) {
    const controller *c = (const controller *)mv;
    unsigned r = (unsigned)c->r, k = (unsigned)c->k;
    if (vr < r) *v = c->in[vr];
    else if (vr < r + k) *v = c->force[vr - r];
    else if (vr < vr_count(c)) *v = c->par[vr - r - k];
    else return unknown(lg, vr, "Real");
    return HPAMD_OK;
}

/* The problem with a tunable value, or NULL. */
static const char *tunable_problem(const controller *c, int p, double v) {
    if (is_limit(c, p)) return (isnan(v) || !(v > 0)) ? "must be positive (inf for none)" : NULL;
    return isfinite(v) ? NULL : "must be a finite number";
}

static int set_real(void *mv, unsigned vr, double v, int phase, const hpamd_logger *lg) {
    controller *c = (controller *)mv;
    unsigned r = (unsigned)c->r, k = (unsigned)c->k;
    int p;
    char name[96];
    if (vr < r) {
        c->in[vr] = v; /* checked at the step that uses it */
        return HPAMD_OK;
    }
    if (vr < r + k) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": %s is an output and cannot be set",
                   k == 1 ? "actuator_force" : "an actuator_force");
        return HPAMD_ERROR;
    }
    if (vr >= vr_count(c)) return unknown(lg, vr, "Real");
    p = (int)(vr - r - k);
    if (phase == HPAMD_PHASE_STEP) {
        const char *problem;
        if (p >= p_dt(c)) {
            char b[32];
            hpamd_logf(lg, HPAMD_ERROR, NAME ": %s is a fixed parameter and cannot be changed "
                       "after initialisation (kept at %s)", par_name(c, p, name),
                       hpamd_num(b, c->par[p]));
            return HPAMD_ERROR;
        }
        problem = tunable_problem(c, p, v);
        if (problem) {
            char b1[32], b2[32];
            hpamd_logf(lg, HPAMD_ERROR, NAME ": %s %s, got %s; kept at %s",
                       par_name(c, p, name), problem, hpamd_num(b1, v),
                       hpamd_num(b2, c->par[p]));
            return HPAMD_ERROR;
        }
    }
    c->par[p] = v;
    return HPAMD_OK;
}

static int no_boolean_get(const void *m, unsigned vr, int *v, const hpamd_logger *lg) {
    (void)m; (void)v;
    return unknown(lg, vr, "Boolean");
}
static int no_boolean_set(void *m, unsigned vr, int v, int ph, const hpamd_logger *lg) {
    (void)m; (void)v; (void)ph;
    return unknown(lg, vr, "Boolean");
}
static int no_string_get(const void *m, unsigned vr, const char **v, const hpamd_logger *lg) {
    (void)m; (void)v;
    return unknown(lg, vr, "String");
}
static int no_string_set(void *m, unsigned vr, const char *v, int ph, const hpamd_logger *lg) {
    (void)m; (void)v; (void)ph;
    return unknown(lg, vr, "String");
}

/* Every problem with the parameters (all of them, not only the first). */
static void parameter_problems(const controller *c, hpamd_problems *pr,
                               const hpamd_logger *lg) {
    const double *p = c->par;
    double dt = p[p_dt(c)], delay = p[p_delay(c)], step = p[p_step(c)];
    char name[96];
    int i;
    for (i = 0; i < c->npar; ++i)
        if (!is_limit(c, i) && !isfinite(p[i]))
            hpamd_problem(pr, lg, NAME, "%s must be a finite number, got %g",
                          par_name(c, i, name), p[i]);
    for (i = 0; i < c->k; ++i)
        if (isnan(p[p_limit(c, i)]) || !(p[p_limit(c, i)] > 0))
            hpamd_problem(pr, lg, NAME, "%s must be positive (inf for none), got %g N",
                          par_name(c, p_limit(c, i), name), p[p_limit(c, i)]);
    if (isfinite(dt) && !(dt > 0))
        hpamd_problem(pr, lg, NAME, "dt must be positive, got %g s", dt);
    if (isfinite(delay) && delay < 0)
        hpamd_problem(pr, lg, NAME, "delay must be non-negative, got %g s", delay);
    if (isfinite(step) && !(step > 0))
        hpamd_problem(pr, lg, NAME, "step must be positive, got %g s", step);
    if (pr->count == 0) {
        double ratio = dt / step, k = floor(ratio + 0.5);
        char b1[32], b2[32];
        if (k < 1 || fabs(ratio - k) > HPAMD_TIME_RTOL * fmax(1.0, ratio))
            hpamd_problem(pr, lg, NAME, "step %s s does not divide "
                          "dt %s s (ratio %.12g)", hpamd_num(b1, step),
                          hpamd_num(b2, dt), ratio);
        if (delay >= (MAX_PENDING - 2) * dt)
            hpamd_problem(pr, lg, NAME, "delay %s s must be less than %d sample periods",
                          hpamd_num(b1, delay), MAX_PENDING - 2);
    }
}

static int initialize(void *mv, double start_time, const hpamd_logger *lg) {
    controller *c = (controller *)mv;
    hpamd_problems pr;
    memset(&pr, 0, sizeof pr);
    if (!isfinite(start_time))
        hpamd_problem(&pr, lg, NAME, "start time must be finite, got %g", start_time);
    parameter_problems(c, &pr, lg);
    if (hpamd_refuse(&pr, lg, NAME) != HPAMD_OK) return HPAMD_ERROR;
    c->t0 = c->time = start_time;
    c->next_sample = 0;
    c->npending = 0;
    memset(c->hist, 0, sizeof c->hist);
    c->initialized = 1;
    return HPAMD_OK;
}

/* Σ g_i x_i without spurious overflow: when the plain sum is not finite,
 * the terms are summed as mantissas scaled to the largest exponent, so that
 * the result is the correctly signed huge value (or ±inf past DBL_MAX). */
static double safe_sum(int n, const double *g, const double *x) {
    double s = 0.0;
    int i, e, emax = INT32_MIN;
    int ex[MAXR + ND * MAXK];
    double m[MAXR + ND * MAXK];
    for (i = 0; i < n; ++i) {
        int eg, ey;
        double mg = frexp(g[i], &eg), my = frexp(x[i], &ey);
        m[i] = mg * my;
        ex[i] = eg + ey;
        if (m[i] != 0.0 && ex[i] > emax) emax = ex[i];
    }
    if (emax == INT32_MIN) return 0.0;
    for (i = 0; i < n; ++i)
        if (m[i] != 0.0) {
            e = ex[i] - emax;
            s += e < -1100 ? 0.0 : ldexp(m[i], e);
        }
    return ldexp(s, emax);
}

/* "name = value, ..." of the sensors (for a message). */
static void list_inputs(const controller *c, char *buf, size_t cap) {
    size_t used = 0;
    int i;
    buf[0] = '\0';
    for (i = 0; i < c->r && used < cap; ++i)
        used += (size_t)snprintf(buf + used, cap - used, "%s%s = %g", i ? ", " : "",
                                 c->sensor[i], c->in[i]);
}

/* "actuator_force kept at 1 N, ..." (for a message). */
static void list_kept(const controller *c, char *buf, size_t cap) {
    size_t used = 0;
    int j;
    char b[32];
    buf[0] = '\0';
    for (j = 0; j < c->k && used < cap; ++j) {
        if (c->k == 1)
            used += (size_t)snprintf(buf + used, cap - used, "actuator_force kept at %s N",
                                     hpamd_num(b, c->force[j]));
        else
            used += (size_t)snprintf(buf + used, cap - used, "%sactuator_force_%d kept at %s N",
                                     j ? ", " : "", j + 1, hpamd_num(b, c->force[j]));
    }
}

static int do_step(void *mv, double t, double h, const hpamd_logger *lg) {
    controller *c = (controller *)mv;
    const double *p = c->par;
    double dt = p[p_dt(c)], tol, ratio, k, ts;
    int at_sample, i, j, d, l;
    char b1[32], b2[32], b3[32], b4[32];
    if (!c->initialized) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": doStep before a successful initialisation");
        return HPAMD_ERROR;
    }
    if (!isfinite(t) || !isfinite(h) || !(h > 0)) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": doStep(t = %g s, h = %g s): the time must be "
                   "finite and the step positive and finite", t, h);
        return HPAMD_ERROR;
    }
    tol = 1e-6 * h;
    if (fabs(t - c->time) > tol) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": doStep at t = %s s, expected %s s (steps must "
                   "follow each other)", hpamd_num(b1, t), hpamd_num(b2, c->time));
        return HPAMD_ERROR;
    }
    ratio = dt / h;
    k = floor(ratio + 0.5);
    if (k < 1 || fabs(ratio - k) > HPAMD_TIME_RTOL * fmax(1.0, ratio)) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": communication step h = %s s does not divide "
                   "dt %s s (ratio %.12g): step refused", hpamd_num(b1, h),
                   hpamd_num(b2, dt), ratio);
        return HPAMD_ERROR;
    }
    ts = c->t0 + (double)c->next_sample * dt;
    at_sample = fabs(t - ts) <= tol;
    if (!at_sample && t + h > ts + tol) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": the step from t = %s s with h = %s s passes the "
                   "sample instant %s s (dt %s s): step refused", hpamd_num(b1, t),
                   hpamd_num(b2, h), hpamd_num(b3, ts), hpamd_num(b4, dt));
        return HPAMD_ERROR;
    }
    for (i = 0; i < c->r; ++i)
        if (!isfinite(c->in[i])) {
            char inputs[1024], kept[512];
            list_inputs(c, inputs, sizeof inputs);
            list_kept(c, kept, sizeof kept);
            hpamd_logf(lg, HPAMD_ERROR, NAME ": non-finite input at t = %s s (%s); step "
                       "refused, %s", hpamd_num(b1, t), inputs, kept);
            return HPAMD_ERROR;
        }
    if (at_sample) {
        double u[MAXK];
        if (c->npending >= MAX_PENDING) {
            hpamd_logf(lg, HPAMD_ERROR, NAME ": more than %d commands in flight", MAX_PENDING);
            return HPAMD_ERROR;
        }
        for (j = 0; j < c->k; ++j) {
            double lim = p[p_limit(c, j)], s, cmd;
            /* Left to right, as the python kind: G y, then the command terms. */
            s = p[p_gain(c, j, 0)] * c->in[0];
            for (i = 1; i < c->r; ++i) s += p[p_gain(c, j, i)] * c->in[i];
            cmd = p[p_command(c, 0, j, 0)] * c->hist[0][0];
            for (d = 0; d < ND; ++d)
                for (l = 0; l < c->k; ++l)
                    if (d || l) cmd += p[p_command(c, d, j, l)] * c->hist[d][l];
            s += cmd;
            if (!isfinite(s)) {
                double g[MAXR + ND * MAXK], x[MAXR + ND * MAXK];
                int n = 0;
                for (i = 0; i < c->r; ++i, ++n) {
                    g[n] = p[p_gain(c, j, i)];
                    x[n] = c->in[i];
                }
                for (d = 0; d < ND; ++d)
                    for (l = 0; l < c->k; ++l, ++n) {
                        g[n] = p[p_command(c, d, j, l)];
                        x[n] = c->hist[d][l];
                    }
                s = safe_sum(n, g, x);
            }
            s = s > lim ? lim : (s < -lim ? -lim : s);
            if (!isfinite(s)) {
                char kept[512], name[96];
                list_kept(c, kept, sizeof kept);
                hpamd_logf(lg, HPAMD_DISCARD, NAME ": the command at t = %s s overflows "
                           "and %s is inf: step discarded, %s", hpamd_num(b1, t),
                           par_name(c, p_limit(c, j), name), kept);
                return HPAMD_DISCARD;
            }
            u[j] = s;
        }
        c->pend_time[c->npending] = ts;
        memcpy(c->pend_value[c->npending], u, sizeof(double) * (size_t)c->k);
        c->npending++;
        memmove(c->hist[1], c->hist[0], sizeof c->hist[0] * (ND - 1));
        memcpy(c->hist[0], u, sizeof(double) * (size_t)c->k);
        c->next_sample++;
    }
    c->time = t + h;
    /* Apply every command whose delay has elapsed at the new point, within the
     * sample instants' tolerance (a host that adds up its steps, as Ecos does,
     * is 1e-12 s early after 11,621 steps of 1 ms). */
    while (c->npending > 0 &&
           c->time - c->pend_time[0] >= p[p_delay(c)] - 1e-6 * h) {
        memcpy(c->force, c->pend_value[0], sizeof(double) * (size_t)c->k);
        memmove(c->pend_time, c->pend_time + 1, sizeof(double) * (size_t)(c->npending - 1));
        memmove(c->pend_value, c->pend_value + 1,
                sizeof c->pend_value[0] * (size_t)(c->npending - 1));
        c->npending--;
    }
    return HPAMD_OK;
}

static int check_state(const void *mv, const hpamd_logger *lg) {
    const controller *c = (const controller *)mv;
    int i;
    if ((c->initialized != 0 && c->initialized != 1) || c->npending < 0 ||
        c->npending > MAX_PENDING || c->next_sample < 0 || !isfinite(c->t0) ||
        !isfinite(c->time) || c->r < 1 || c->r > MAXR || c->k < 1 || c->k > MAXK ||
        c->npar != c->k * c->r + c->k + ND * c->k * c->k + 3) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": serialized state is inconsistent");
        return HPAMD_ERROR;
    }
    for (i = 0; i < c->k; ++i)
        if (!isfinite(c->force[i])) {
            hpamd_logf(lg, HPAMD_ERROR, NAME ": serialized state is inconsistent");
            return HPAMD_ERROR;
        }
    for (i = 0; i < c->r; ++i)
        if (memchr(c->sensor[i], '\0', HPAMD_NAME_CAP) == NULL) {
            hpamd_logf(lg, HPAMD_ERROR, NAME ": serialized state is inconsistent");
            return HPAMD_ERROR;
        }
    for (i = 0; i < c->npending * c->k; ++i)
        if (!isfinite(c->pend_time[i / c->k]) || !isfinite(c->pend_value[i / c->k][i % c->k])) {
            hpamd_logf(lg, HPAMD_ERROR, NAME ": serialized state is inconsistent");
            return HPAMD_ERROR;
        }
    return HPAMD_OK;
}

const hpamd_model_ops hpamd_controller_ops = {
    NAME, 0x43544c32u /* "CTL2" */, sizeof(controller), load, vr_type, get_real, set_real,
    no_boolean_get, no_boolean_set, no_string_get, no_string_set, initialize, do_step,
    check_state, vr_count};
