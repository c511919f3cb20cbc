/*
 * HPAMDGroundMotion core: a ground-motion record played as the output
 * ground_acceleration, sampled and held as `hpamd cosim` feeds it.
 *
 * The resource file holds the record resampled on the build's grid
 * (hpamd_fmu.ground_motion.ground_samples: control_design.records.resample at
 * the build's step h_b), w_0 .. w_n.  At a communication point t the output
 * is scale * w_j with j = floor((t - t_0) / h_b) (a point within 1e-6 h_b
 * of the grid counts as on it, as the controller's sample instants: hosts
 * that add up their steps drift by far less): each sample is held over
 * [t_j, t_{j+1}), whatever the host's step; after the record's end (j > n)
 * the ground is at rest (0).  On the build's grid the output at t_j is w_j bit for bit.
 *
 * Value references: 0 ground_acceleration (output), 1 scale (tunable
 * parameter, a factor on the record, default 1).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "hpamd_core.h"

#define NAME "HPAMDGroundMotion"
/* Samples a build may ship: 262 s at 1 ms (hpamd_fmu.ground_motion.MAX_SAMPLES). */
#define MAX_SAMPLES 262144
#define VR_OUTPUT 0u
#define VR_SCALE 1u
#define VR_COUNT 2u

typedef struct {
    int32_t n;              /* samples w_0 .. w_(n-1) */
    int32_t initialized;
    double sample_step;     /* h_b */
    double scale;
    double t0, time;        /* start time, current communication point */
    double output;
    double w[MAX_SAMPLES];
} ground_motion;

/* scale * w_j at time t (held; 0 before the start and after the end). */
static double sample_at(const ground_motion *g, double t) {
    double x = (t - g->t0) / g->sample_step, j = floor(x + 1e-6);
    if (!(j >= 0) || j >= (double)g->n) return 0.0;
    return g->scale * g->w[(int32_t)j];
}

static int load(void *mv, const char *dir, const hpamd_logger *lg) {
    ground_motion *g = (ground_motion *)mv;
    hpamd_resource *r = hpamd_resource_open(dir, lg);
    char model[64];
    double n = 0;
    int bad = 0;
    memset(g, 0, sizeof *g);
    if (!r) return HPAMD_ERROR;
    if (hpamd_resource_word(r, "model", model, sizeof model) != 0 ||
        strcmp(model, NAME) != 0) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": the parameter file is not this model's");
        bad = 1;
    }
    bad = bad || hpamd_resource_reals(r, "samples", 1, &n) != 0;
    if (!bad && !(n >= 2 && n <= MAX_SAMPLES && n == floor(n))) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": this FMU plays 2..%d samples, the parameter file "
                   "has %g", MAX_SAMPLES, n);
        bad = 1;
    }
    if (!bad) g->n = (int32_t)n;
    bad = bad || hpamd_resource_reals(r, "sample_step", 1, &g->sample_step) != 0 ||
          hpamd_resource_reals(r, "ground_acceleration", g->n, g->w) != 0 ||
          hpamd_resource_reals(r, "scale", 1, &g->scale) != 0;
    hpamd_resource_close(r);
    if (!bad && !(isfinite(g->sample_step) && g->sample_step > 0)) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": the sample step must be positive, got %g",
                   g->sample_step);
        bad = 1;
    }
    return bad ? HPAMD_ERROR : HPAMD_OK;
}

static unsigned vr_count(const void *mv) {
    (void)mv;
    return VR_COUNT;
}

static int vr_type(const void *mv, unsigned vr) {
    return vr < vr_count(mv) ? HPAMD_REAL : HPAMD_NONE;
}

static int unknown(const hpamd_logger *lg, unsigned vr, const char *what) {
    hpamd_logf(lg, HPAMD_ERROR, NAME ": unknown %s value reference %u", what, vr);
    return HPAMD_ERROR;
}

static int get_real(const void *mv, unsigned vr, double *v, const hpamd_logger *lg) {
    const ground_motion *g = (const ground_motion *)mv;
    if (vr == VR_OUTPUT) *v = g->initialized ? g->output : sample_at(g, g->t0);
    else if (vr == VR_SCALE) *v = g->scale;
    else return unknown(lg, vr, "Real");
    return HPAMD_OK;
}

static int set_real(void *mv, unsigned vr, double v, int phase, const hpamd_logger *lg) {
    ground_motion *g = (ground_motion *)mv;
    char b1[32], b2[32];
    if (vr == VR_OUTPUT) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": ground_acceleration is an output and cannot be set");
        return HPAMD_ERROR;
    }
    if (vr != VR_SCALE) return unknown(lg, vr, "Real");
    if (phase == HPAMD_PHASE_STEP && !isfinite(v)) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": scale must be a finite number, got %s; kept at %s",
                   hpamd_num(b1, v), hpamd_num(b2, g->scale));
        return HPAMD_ERROR;
    }
    g->scale = v;
    /* A new scale acts from the next communication point on. */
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

static int initialize(void *mv, double start_time, const hpamd_logger *lg) {
    ground_motion *g = (ground_motion *)mv;
    hpamd_problems pr;
    memset(&pr, 0, sizeof pr);
    if (!isfinite(start_time))
        hpamd_problem(&pr, lg, NAME, "start time must be finite, got %g", start_time);
    if (!isfinite(g->scale))
        hpamd_problem(&pr, lg, NAME, "scale must be a finite number, got %g", g->scale);
    if (hpamd_refuse(&pr, lg, NAME) != HPAMD_OK) return HPAMD_ERROR;
    g->t0 = g->time = start_time;
    g->output = sample_at(g, start_time);
    g->initialized = 1;
    return HPAMD_OK;
}

static int do_step(void *mv, double t, double h, const hpamd_logger *lg) {
    ground_motion *g = (ground_motion *)mv;
    char b1[32], b2[32];
    if (!g->initialized) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": doStep before a successful initialisation");
        return HPAMD_ERROR;
    }
    if (!isfinite(t) || !isfinite(h) || !(h > 0)) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": doStep(t = %g s, h = %g s): the time must be "
                   "finite and the step positive and finite", t, h);
        return HPAMD_ERROR;
    }
    if (fabs(t - g->time) > 1e-6 * h) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": doStep at t = %s s, expected %s s (steps must "
                   "follow each other)", hpamd_num(b1, t), hpamd_num(b2, g->time));
        return HPAMD_ERROR;
    }
    g->time = t + h;
    g->output = sample_at(g, g->time);
    return HPAMD_OK;
}

static int check_state(const void *mv, const hpamd_logger *lg) {
    const ground_motion *g = (const ground_motion *)mv;
    if ((g->initialized != 0 && g->initialized != 1) || g->n < 2 || g->n > MAX_SAMPLES ||
        !(isfinite(g->sample_step) && g->sample_step > 0) || !isfinite(g->t0) ||
        !isfinite(g->time) || !isfinite(g->output)) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": serialized state is inconsistent");
        return HPAMD_ERROR;
    }
    return HPAMD_OK;
}

const hpamd_model_ops hpamd_ground_motion_ops = {
    NAME, 0x47524e44u /* "GRND" */, sizeof(ground_motion), load, vr_type, get_real, set_real,
    no_boolean_get, no_boolean_set, no_string_get, no_string_set, initialize, do_step,
    check_state, vr_count};
