/*
 * HPAMDGroundMotion: a ground-motion record played as the output
 * ground_acceleration, sampled and held as `hpamd cosim` feeds it.
 *
 * The resource file holds the record resampled on the build's grid
 * (hpamd_fmu.ground_motion.ground_samples: control_design.records.resample at
 * the build's step h_b), w_0 .. w_n.  At a communication point t the output
 * is scale * w_j with j = floor((t - t_0) / h_b) (a point within 1e-6 h_b
 * of the grid counts as on it, as the controller's sample instants: hosts
 * that add up their steps drift by far less): each sample is held over
 * [t_j, t_{j+1}), whatever the host's step; after the record's end (j > n)
 * the ground is at rest (0).  On the build's grid the output at t_j is w_j
 * bit for bit.
 *
 * The variables are the groups of hpamd_variables.h: the output, then the
 * tunable `scale` (a factor on the record, default 1).  The samples are
 * constant data of the model, not part of its run state.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hpamd_core.h"
#include "hpamd_variables.h"

#define NAME "HPAMDGroundMotion"
/* Samples a build may ship: 262 s at 1 ms (hpamd_fmu.ground_motion.MAX_SAMPLES). */
#define MAX_SAMPLES 262144

/* The run state: an FMU state is a copy of it. */
typedef struct {
    int32_t initialized, unused;
    double t0, time; /* start time, current communication point */
    double output, scale;
} run_state;

typedef struct {
    int32_t n;           /* samples w_0 .. w_(n-1) */
    double sample_step;  /* h_b */
    double *w;
    run_state run;
} ground_motion;

static void dims(const void *mv, int32_t *d) {
    d[HPAMD_GROUND_MOTION_DIM_SAMPLES] = ((const ground_motion *)mv)->n;
}

static void free_model(void *mv) {
    ground_motion *g = (ground_motion *)mv;
    if (!g) return;
    free(g->w);
    free(g);
}

static void *load(hpamd_resource *r, const hpamd_env *env) {
    ground_motion *g = (ground_motion *)calloc(1, sizeof *g);
    if (!g) return NULL;
    if (hpamd_resource_int(r, "samples", 2, MAX_SAMPLES, &g->n) != 0 ||
        hpamd_resource_reals(r, "sample_step", 1, &g->sample_step) != 0) {
        free(g);
        return NULL;
    }
    if (!(isfinite(g->sample_step) && g->sample_step > 0)) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": the sample step must be positive, got %g",
                   g->sample_step);
        free(g);
        return NULL;
    }
    g->w = (double *)malloc(sizeof(double) * (size_t)g->n);
    if (!g->w || hpamd_resource_reals(r, "record", g->n, g->w) != 0) {
        free_model(g);
        return NULL;
    }
    g->run.scale = 1.0;
    return g;
}

/* scale * w_j at time t (held; 0 before the start and after the end). */
static double sample_at(const ground_motion *g, double t) {
    double x = (t - g->run.t0) / g->sample_step, j = floor(x + 1e-6);
    if (!(j >= 0) || j >= (double)g->n) return 0.0;
    return g->run.scale * g->w[(int32_t)j];
}

static double *real(void *mv, int group, int index) {
    ground_motion *g = (ground_motion *)mv;
    (void)index;
    if (group == HPAMD_GROUND_MOTION_OUTPUT) {
        /* Before initialisation the output is the first sample (its start). */
        if (!g->run.initialized) g->run.output = sample_at(g, g->run.t0);
        return &g->run.output;
    }
    return &g->run.scale;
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
    (void)mv; (void)group; (void)index;
    return isfinite(v) ? NULL : "must be a finite number";
}

static void check(const void *mv, hpamd_problems *pr, const hpamd_env *env) {
    const ground_motion *g = (const ground_motion *)mv;
    if (!isfinite(g->run.scale))
        hpamd_problem(pr, env, NAME, "scale must be a finite number, got %g", g->run.scale);
}

static int initialize(void *mv, double start_time, const hpamd_env *env) {
    ground_motion *g = (ground_motion *)mv;
    (void)env;
    g->run.t0 = g->run.time = start_time;
    g->run.initialized = 1;
    g->run.output = sample_at(g, start_time);
    return HPAMD_OK;
}

static int do_step(void *mv, double t, double h, const hpamd_env *env) {
    ground_motion *g = (ground_motion *)mv;
    char b1[32], b2[32];
    if (!g->run.initialized) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": doStep before a successful initialisation");
        return HPAMD_ERROR;
    }
    if (!isfinite(t) || !isfinite(h) || !(h > 0)) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": doStep(t = %g s, h = %g s): the time must be "
                   "finite and the step positive and finite", t, h);
        return HPAMD_ERROR;
    }
    if (fabs(t - g->run.time) > 1e-6 * h) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": doStep at t = %s s, expected %s s (steps must "
                   "follow each other)", hpamd_num(b1, t), hpamd_num(b2, g->run.time));
        return HPAMD_ERROR;
    }
    g->run.time = t + h;
    g->run.output = sample_at(g, g->run.time);
    return HPAMD_OK;
}

static void *state(void *mv, size_t *size) {
    ground_motion *g = (ground_motion *)mv;
    *size = sizeof g->run;
    return &g->run;
}

static int check_state(const void *mv, const void *bytes, const hpamd_env *env) {
    const run_state *run = (const run_state *)bytes;
    (void)mv;
    if ((run->initialized != 0 && run->initialized != 1) || !isfinite(run->t0) ||
        !isfinite(run->time) || !isfinite(run->output) || !isfinite(run->scale)) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": serialized state is inconsistent");
        return HPAMD_ERROR;
    }
    return HPAMD_OK;
}

static int restored(void *mv, const hpamd_env *env) {
    (void)mv; (void)env;
    return HPAMD_OK; /* nothing derives from the run state */
}

const hpamd_model_ops hpamd_ground_motion_ops = {
    NAME, 0x47524e44u /* "GRND" */, &hpamd_ground_motion_layout, load, free_model, dims,
    real, no_boolean, no_string, tunable_problem, check, initialize, do_step, state,
    check_state, restored};
