/*
 * HPAMDController core: c_k = sat(G y_k + sum_i K_i c_(k-i)), sampled at the
 * instants t_0 + k Δt, applied from the first communication point at least
 * max(h, τ) after its sample (FMI co-simulation has no direct feedthrough),
 * held.  The same law and timing as hpamd_fmu/controller.py and
 * control_design.multirate (see docs/FMU.md, "Timing").
 *
 * Value references (the model description's): 0 roof_velocity,
 * 1 amd_velocity, 2 actuator_force, 3 gain_roof_velocity,
 * 4 gain_amd_velocity, 5 force_limit, 6..9 command_gain_1..4 (tunable),
 * 10 dt, 11 delay, 12 step (fixed).
 */
#include <math.h>
#include <string.h>

#include "hpamd_core.h"

#define NAME "HPAMDController"
#define NPAR 10
#define FIRST_PAR 3
#define FIRST_FIXED 10
#define LAST_VR 12
#define MAX_PENDING 64

enum { P_G1, P_G2, P_LIMIT, P_K1, P_K2, P_K3, P_K4, P_DT, P_DELAY, P_STEP };

static const char *const PAR_NAMES[NPAR] = {
    "gain_roof_velocity", "gain_amd_velocity", "force_limit", "command_gain_1",
    "command_gain_2", "command_gain_3", "command_gain_4", "dt", "delay",
    "step"};

typedef struct {
    double in[2];      /* roof_velocity, amd_velocity */
    double force;      /* actuator_force */
    double par[NPAR];  /* value references 3..12 */
    int32_t initialized;
    int32_t npending;
    int64_t next_sample;          /* k of the next sample instant t0 + k Δt */
    double t0, time;              /* start time, current communication point */
    double hist[4];               /* c_(k-1), .. (saturated) */
    double pend_time[MAX_PENDING];  /* sample instants of the commands in flight */
    double pend_value[MAX_PENDING];
} controller;

static int load(void *mv, const char *dir, const hpamd_logger *lg) {
    controller *c = (controller *)mv;
    hpamd_resource *r = hpamd_resource_open(dir, lg);
    char model[64];
    int i, bad = 0;
    memset(c, 0, sizeof *c);
    if (!r) return HPAMD_ERROR;
    if (hpamd_resource_word(r, "model", model, sizeof model) != 0 ||
        strcmp(model, NAME) != 0) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": the parameter file is not this model's");
        bad = 1;
    }
    for (i = 0; i < NPAR && !bad; ++i)
        if (hpamd_resource_reals(r, PAR_NAMES[i], 1, &c->par[i]) != 0) bad = 1;
    hpamd_resource_close(r);
    return bad ? HPAMD_ERROR : HPAMD_OK;
}

static int vr_type(unsigned vr) { return vr <= LAST_VR ? HPAMD_REAL : HPAMD_NONE; }

static int unknown(const hpamd_logger *lg, unsigned vr, const char *what) {
    hpamd_logf(lg, HPAMD_ERROR, NAME ": unknown %s value reference %u", what, vr);
    return HPAMD_ERROR;
}

static int get_real(const void *mv, unsigned vr, double *v, const hpamd_logger *lg) {
    const controller *c = (const controller *)mv;
    if (vr < 2) *v = c->in[vr];
    else if (vr == 2) *v = c->force;
    else if (vr <= LAST_VR) *v = c->par[vr - FIRST_PAR];
    else return unknown(lg, vr, "Real");
    return HPAMD_OK;
}

/* The problem with a tunable value, or NULL. */
static const char *tunable_problem(int p, double v) {
    if (p == P_LIMIT) return (isnan(v) || !(v > 0)) ? "must be positive (inf for none)" : NULL;
    return isfinite(v) ? NULL : "must be a finite number";
}

static int set_real(void *mv, unsigned vr, double v, int phase, const hpamd_logger *lg) {
    controller *c = (controller *)mv;
    int p;
    if (vr < 2) {
        c->in[vr] = v; /* checked at the step that uses it */
        return HPAMD_OK;
    }
    if (vr == 2) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": actuator_force is an output and cannot be set");
        return HPAMD_ERROR;
    }
    if (vr > LAST_VR) return unknown(lg, vr, "Real");
    p = (int)vr - FIRST_PAR;
    if (phase == HPAMD_PHASE_STEP) {
        const char *problem;
        if (vr >= FIRST_FIXED) {
            char b[32];
            hpamd_logf(lg, HPAMD_ERROR, NAME ": %s is a fixed parameter and cannot be changed "
                       "after initialisation (kept at %s)", PAR_NAMES[p], hpamd_num(b, c->par[p]));
            return HPAMD_ERROR;
        }
        problem = tunable_problem(p, v);
        if (problem) {
            char b1[32], b2[32];
            hpamd_logf(lg, HPAMD_ERROR, NAME ": %s %s, got %s; kept at %s", PAR_NAMES[p],
                       problem, hpamd_num(b1, v), hpamd_num(b2, c->par[p]));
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
    int i;
    for (i = 0; i < NPAR; ++i)
        if (i != P_LIMIT && !isfinite(p[i]))
            hpamd_problem(pr, lg, NAME, "%s must be a finite number, got %g", PAR_NAMES[i],
                          p[i]);
    if (isnan(p[P_LIMIT]) || !(p[P_LIMIT] > 0))
        hpamd_problem(pr, lg, NAME, "force_limit must be positive (inf for none), got %g N",
                      p[P_LIMIT]);
    if (isfinite(p[P_DT]) && !(p[P_DT] > 0))
        hpamd_problem(pr, lg, NAME, "dt must be positive, got %g s", p[P_DT]);
    if (isfinite(p[P_DELAY]) && p[P_DELAY] < 0)
        hpamd_problem(pr, lg, NAME, "delay must be non-negative, got %g s", p[P_DELAY]);
    if (isfinite(p[P_STEP]) && !(p[P_STEP] > 0))
        hpamd_problem(pr, lg, NAME, "step must be positive, got %g s",
                      p[P_STEP]);
    if (pr->count == 0) {
        double ratio = p[P_DT] / p[P_STEP], k = floor(ratio + 0.5);
        char b1[32], b2[32];
        if (k < 1 || fabs(ratio - k) > HPAMD_TIME_RTOL * fmax(1.0, ratio))
            hpamd_problem(pr, lg, NAME, "step %s s does not divide "
                          "dt %s s (ratio %.12g)", hpamd_num(b1, p[P_STEP]),
                          hpamd_num(b2, p[P_DT]), ratio);
        if (p[P_DELAY] >= (MAX_PENDING - 2) * p[P_DT])
            hpamd_problem(pr, lg, NAME, "delay %s s must be less than %d sample periods",
                          hpamd_num(b1, p[P_DELAY]), MAX_PENDING - 2);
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
    int ex[6];
    double m[6];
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

static int do_step(void *mv, double t, double h, const hpamd_logger *lg) {
    controller *c = (controller *)mv;
    const double *p = c->par;
    double dt = p[P_DT], tol, ratio, k, ts, y1 = c->in[0], y2 = c->in[1];
    int at_sample;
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
    if (!isfinite(y1) || !isfinite(y2)) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": non-finite input at t = %s s (roof_velocity = "
                   "%g, amd_velocity = %g); step refused, actuator_force kept at %s N",
                   hpamd_num(b1, t), y1, y2, hpamd_num(b2, c->force));
        return HPAMD_ERROR;
    }
    if (at_sample) {
        const double *hs = c->hist;
        double lim = p[P_LIMIT];
        double u = p[P_G1] * y1 + p[P_G2] * y2;
        u += (p[P_K1] * hs[0] + p[P_K2] * hs[1] + p[P_K3] * hs[2] + p[P_K4] * hs[3]);
        if (!isfinite(u)) {
            const double g[6] = {p[P_G1], p[P_G2], p[P_K1], p[P_K2], p[P_K3], p[P_K4]};
            const double x[6] = {y1, y2, hs[0], hs[1], hs[2], hs[3]};
            u = safe_sum(6, g, x);
        }
        u = u > lim ? lim : (u < -lim ? -lim : u);
        if (!isfinite(u)) {
            hpamd_logf(lg, HPAMD_DISCARD, NAME ": the command at t = %s s overflows "
                       "(G y = %g * %g + %g * %g) and force_limit is inf: step discarded, "
                       "actuator_force kept at %s N", hpamd_num(b1, t), p[P_G1], y1, p[P_G2],
                       y2, hpamd_num(b2, c->force));
            return HPAMD_DISCARD;
        }
        if (c->npending >= MAX_PENDING) {
            hpamd_logf(lg, HPAMD_ERROR, NAME ": more than %d commands in flight", MAX_PENDING);
            return HPAMD_ERROR;
        }
        c->pend_time[c->npending] = ts;
        c->pend_value[c->npending] = u;
        c->npending++;
        c->hist[3] = c->hist[2];
        c->hist[2] = c->hist[1];
        c->hist[1] = c->hist[0];
        c->hist[0] = u;
        c->next_sample++;
    }
    c->time = t + h;
    /* Apply every command whose delay has elapsed at the new point. */
    while (c->npending > 0 &&
           c->time - c->pend_time[0] >= p[P_DELAY] - HPAMD_TIME_RTOL * h) {
        c->force = c->pend_value[0];
        memmove(c->pend_time, c->pend_time + 1, sizeof(double) * (size_t)(c->npending - 1));
        memmove(c->pend_value, c->pend_value + 1, sizeof(double) * (size_t)(c->npending - 1));
        c->npending--;
    }
    return HPAMD_OK;
}

static int check_state(const void *mv, const hpamd_logger *lg) {
    const controller *c = (const controller *)mv;
    int i;
    if ((c->initialized != 0 && c->initialized != 1) || c->npending < 0 ||
        c->npending > MAX_PENDING || c->next_sample < 0 || !isfinite(c->t0) ||
        !isfinite(c->time) || !isfinite(c->force)) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": serialized state is inconsistent");
        return HPAMD_ERROR;
    }
    for (i = 0; i < c->npending; ++i)
        if (!isfinite(c->pend_time[i]) || !isfinite(c->pend_value[i])) {
            hpamd_logf(lg, HPAMD_ERROR, NAME ": serialized state is inconsistent");
            return HPAMD_ERROR;
        }
    return HPAMD_OK;
}

const hpamd_model_ops hpamd_controller_ops = {
    NAME, 0x43544c31u /* "CTL1" */, sizeof(controller), load, vr_type, get_real, set_real,
    no_boolean_get, no_boolean_set, no_string_get, no_string_set, initialize, do_step,
    check_state};
