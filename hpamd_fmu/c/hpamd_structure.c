/*
 * HPAMDStructure: a building with its HP-AMDs (section 4.1 for n floors and
 * k AMDs), the inputs held over each communication step and advanced by the
 * exact zero-order hold for that step, with the actuator's optional end
 * stops (one AMD).  The same operations as hpamd_fmu/structure.py and
 * control_design.multirate.
 *
 * The resource file carries the dimensions, the frame's matrices, the AMDs'
 * floors and devices, the build's plant (A_c, B_c, E_c for the build's
 * alpha, mass, coupling), its hold over the build's step and the output map
 * (hpamd_fmu.interface); all are checked when the FMU is instantiated (the
 * plant against its assembly from the frame, the hold against the
 * exponential).  Another step (or plant) is discretised here, by the
 * exponential of the augmented matrix, and kept in a cache of CACHE entries
 * (round robin) outside the run state, so that a run with varying steps
 * costs bounded memory and an FMU state holds only what the run changes.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hpamd_core.h"
#include "hpamd_variables.h"

#define NAME "HPAMDStructure"
#define MAX_DOF 60
#define MAX_AMDS 8
#define CACHE 8
/* Agreement of the shipped plant and hold with their computation here
 * (measured: 1e-15 to 1e-13 relative). */
#define CONSISTENCY_RTOL 1e-9

static const char *const COUPLINGS[2] = {"paper", "momentum"};

/* The run state's head; the doubles and the coupling texts follow it. */
typedef struct {
    int32_t initialized, end_stops;
    double t0, time;
} run_head;

typedef struct {
    double h;
    double *A, *B; /* nz x nz; nz x (k + 1): the forces, then the ground */
} zoh;

typedef struct {
    int32_t n, k, nd, nz, ny, nsec; /* floors, AMDs, dofs, states, outputs, sensed outputs */
    /* constant, from the resource file */
    int32_t *floor;                 /* k, 1 = roof */
    int32_t *acc;                   /* ny: -1, or the velocity state of an absolute acceleration */
    int32_t *b_coupling;            /* k */
    double *Ms, *Cs, *Ks, *amd_damping, *amd_stiffness, *b_alpha, *b_mass;
    double *b_Ac, *b_Bc, *b_Ec, *Cy, b_step;
    zoh b_zoh; /* the build's plant over the build's step */
    double *konst;
    /* derived from the run state */
    int32_t build_plant, ncache, next_slot;
    double *Ac, *Bc, *Ec; /* the plant of the current alpha, mass, coupling */
    zoh cache[CACHE];
    double *derived;
    /* the run state */
    size_t size;
    double *block;
    run_head *run;
    double *in, *y, *alpha, *mass, *stroke_limit, *z;
    char *coupling; /* k x HPAMD_NAME_CAP */
} structure;

static void dims(const void *mv, int32_t *d) {
    const structure *s = (const structure *)mv;
    d[HPAMD_STRUCTURE_DIM_AMDS] = s->k;
    d[HPAMD_STRUCTURE_DIM_OUTPUTS] = s->ny - s->nsec;
    d[HPAMD_STRUCTURE_DIM_SENSED] = s->nsec;
}

static void free_model(void *mv) {
    structure *s = (structure *)mv;
    if (!s) return;
    free(s->konst);
    free(s->derived);
    free(s->block);
    free(s);
}

static int coupling_index(const char *text) {
    int i;
    for (i = 0; i < 2; ++i)
        if (strcmp(text, COUPLINGS[i]) == 0) return i;
    return -1;
}

/* Take `n` doubles from *p. */
static double *take(double **p, size_t n) {
    double *out = *p;
    *p += n;
    return out;
}

static int allocate(structure *s) {
    const size_t n = (size_t)s->n, k = (size_t)s->k, nz = (size_t)s->nz, ny = (size_t)s->ny;
    size_t nk = 3 * n * n + 4 * k + 2 * nz * nz + nz * k + nz + nz * (k + 1) + ny * nz +
                (2 * k + ny + 1) / 2 + 1; /* the int32 arrays in the last doubles */
    size_t nd = nz * nz + nz * k + nz + CACHE * (nz * nz + nz * (k + 1));
    size_t ns = sizeof(run_head) / sizeof(double) + (k + 1) + ny + 3 * k + nz +
                k * HPAMD_NAME_CAP / sizeof(double);
    double *p;
    int i;
    s->konst = (double *)calloc(nk, sizeof(double));
    s->derived = (double *)calloc(nd, sizeof(double));
    s->block = (double *)calloc(ns, sizeof(double));
    if (!s->konst || !s->derived || !s->block) return -1;
    p = s->konst;
    s->Ms = take(&p, n * n);
    s->Cs = take(&p, n * n);
    s->Ks = take(&p, n * n);
    s->amd_damping = take(&p, k);
    s->amd_stiffness = take(&p, k);
    s->b_alpha = take(&p, k);
    s->b_mass = take(&p, k);
    s->b_Ac = take(&p, nz * nz);
    s->b_Bc = take(&p, nz * k);
    s->b_Ec = take(&p, nz);
    s->b_zoh.A = take(&p, nz * nz);
    s->b_zoh.B = take(&p, nz * (k + 1));
    s->Cy = take(&p, ny * nz);
    s->floor = (int32_t *)(void *)p;
    s->b_coupling = s->floor + k;
    s->acc = s->b_coupling + k;
    p = s->derived;
    s->Ac = take(&p, nz * nz);
    s->Bc = take(&p, nz * k);
    s->Ec = take(&p, nz);
    for (i = 0; i < CACHE; ++i) {
        s->cache[i].A = take(&p, nz * nz);
        s->cache[i].B = take(&p, nz * (k + 1));
    }
    s->size = ns * sizeof(double);
    s->run = (run_head *)(void *)s->block;
    p = s->block + sizeof(run_head) / sizeof(double);
    s->in = take(&p, k + 1);
    s->y = take(&p, ny);
    s->alpha = take(&p, k);
    s->mass = take(&p, k);
    s->stroke_limit = take(&p, k);
    s->z = take(&p, nz);
    s->coupling = (char *)(void *)p;
    return 0;
}

/* Eq. (2) for alpha, mass, coupling (as control_design.model), into Ac, Bc, Ec. */
static int assemble(const structure *s, const double *alpha, const double *mass,
                    const int32_t *coupling, double *Ac, double *Bc, double *Ec) {
    const int n = s->n, k = s->k, nd = s->nd, nz = s->nz, nr = 2 * nd + k + 1;
    double *M = (double *)calloc((size_t)(nd * nd + nd * nr), sizeof(double)), *R;
    int i, j, status = 0;
    if (!M) return -1;
    R = M + nd * nd; /* right-hand sides: K, C, B, E */
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) {
            M[(k + i) * nd + k + j] = s->Ms[i * n + j];
            R[(k + i) * nr + k + j] = s->Ks[i * n + j];
            R[(k + i) * nr + nd + k + j] = s->Cs[i * n + j];
        }
    for (j = 0; j < k; ++j) {
        int f = k + s->floor[j] - 1; /* the AMD's floor, roof first */
        double ka = s->amd_stiffness[j], ca = s->amd_damping[j];
        M[j * nd + j] = mass[j];
        /* The device between the mass block and its floor. */
        R[j * nr + j] += ka;
        R[j * nr + f] -= ka;
        R[f * nr + j] -= ka;
        R[f * nr + f] += ka;
        R[j * nr + nd + j] += ca;
        R[j * nr + nd + f] -= ca;
        R[f * nr + nd + j] -= ca;
        R[f * nr + nd + f] += ca;
        R[j * nr + 2 * nd + j] = -1.0 / alpha[j];
        R[f * nr + 2 * nd + j] = coupling[j] == 0 ? 1.0 : 1.0 / alpha[j];
    }
    for (i = 0; i < nd; ++i) {
        double e = 0.0;
        for (j = 0; j < nd; ++j) e -= M[i * nd + j];
        R[i * nr + 2 * nd + k] = e;
    }
    if (hpamd_solve(nd, M, nr, R) != 0) status = -1;
    if (status == 0) {
        memset(Ac, 0, sizeof(double) * (size_t)(nz * nz));
        memset(Bc, 0, sizeof(double) * (size_t)(nz * k));
        memset(Ec, 0, sizeof(double) * (size_t)nz);
        for (i = 0; i < nd; ++i) {
            Ac[i * nz + nd + i] = 1.0;
            for (j = 0; j < nd; ++j) {
                Ac[(nd + i) * nz + j] = -R[i * nr + j];
                Ac[(nd + i) * nz + nd + j] = -R[i * nr + nd + j];
            }
            for (j = 0; j < k; ++j) Bc[(nd + i) * k + j] = R[i * nr + 2 * nd + j];
            Ec[nd + i] = R[i * nr + 2 * nd + k];
        }
        for (i = 0; i < nz * nz; ++i)
            if (!isfinite(Ac[i])) status = -1;
        for (i = 0; i < nz * k; ++i)
            if (!isfinite(Bc[i])) status = -1;
    }
    free(M);
    return status;
}

/* The exact hold of (Ac, Bc, Ec) over h into e; 0 or -1. */
static int hold(const structure *s, const double *Ac, const double *Bc, const double *Ec,
                double h, zoh *e) {
    const int nz = s->nz, k = s->k, na = nz + k + 1;
    double *aug = (double *)calloc(2 * (size_t)(na * na), sizeof(double)), *F;
    int i, j, status;
    if (!aug) return -1;
    F = aug + na * na;
    for (i = 0; i < nz; ++i) {
        for (j = 0; j < nz; ++j) aug[i * na + j] = Ac[i * nz + j] * h;
        for (j = 0; j < k; ++j) aug[i * na + nz + j] = Bc[i * k + j] * h;
        aug[i * na + nz + k] = Ec[i] * h;
    }
    status = hpamd_expm(na, aug, F);
    if (status == 0) {
        e->h = h;
        for (i = 0; i < nz; ++i) {
            for (j = 0; j < nz; ++j) e->A[i * nz + j] = F[i * na + j];
            for (j = 0; j <= k; ++j) e->B[i * (k + 1) + j] = F[i * na + nz + j];
        }
    }
    free(aug);
    return status;
}

/* max |a - b| / max |b| over n values (inf if b is all zero and a is not). */
static double rel_diff(int n, const double *a, const double *b) {
    double d = 0.0, m = 0.0;
    int i;
    for (i = 0; i < n; ++i) {
        d = fmax(d, fabs(a[i] - b[i]));
        m = fmax(m, fabs(b[i]));
    }
    return d == 0.0 ? 0.0 : (m > 0.0 ? d / m : HUGE_VAL);
}

static int all_finite(int n, const double *a) {
    int i;
    for (i = 0; i < n; ++i)
        if (!isfinite(a[i])) return 0;
    return 1;
}

static int read_data(structure *s, hpamd_resource *r, const hpamd_env *env) {
    const int n = s->n, k = s->k, nz = s->nz, ny = s->ny;
    char word[HPAMD_NAME_CAP];
    double f[MAX_AMDS], acc[2 * MAX_DOF + 4 * MAX_AMDS + 2];
    int j, i;
    if (hpamd_resource_reals(r, "amd_floor", k, f) != 0 ||
        hpamd_resource_reals(r, "Ms", n * n, s->Ms) != 0 ||
        hpamd_resource_reals(r, "Cs", n * n, s->Cs) != 0 ||
        hpamd_resource_reals(r, "Ks", n * n, s->Ks) != 0 ||
        hpamd_resource_reals(r, "amd_damping", k, s->amd_damping) != 0 ||
        hpamd_resource_reals(r, "amd_stiffness", k, s->amd_stiffness) != 0 ||
        hpamd_resource_reals(r, "Ac", nz * nz, s->b_Ac) != 0 ||
        hpamd_resource_reals(r, "Bc", nz * k, s->b_Bc) != 0 ||
        hpamd_resource_reals(r, "Ec", nz, s->b_Ec) != 0 ||
        hpamd_resource_reals(r, "step", 1, &s->b_step) != 0 ||
        hpamd_resource_reals(r, "Ad", nz * nz, s->b_zoh.A) != 0 ||
        hpamd_resource_reals(r, "BEd", nz * (k + 1), s->b_zoh.B) != 0 ||
        hpamd_resource_reals(r, "output_states", ny * nz, s->Cy) != 0 ||
        hpamd_resource_reals(r, "output_accelerations", ny, acc) != 0)
        return -1;
    for (j = 0; j < k; ++j) {
        if (!(f[j] >= 1 && f[j] <= n && f[j] == floor(f[j]))) {
            hpamd_logf(env, HPAMD_ERROR, NAME ": amd_floor %g of AMD %d is not a floor of the "
                       "%d", f[j], j + 1, n);
            return -1;
        }
        s->floor[j] = (int32_t)f[j];
    }
    for (i = 0; i < ny; ++i) {
        if (!(acc[i] >= -1 && acc[i] < nz && acc[i] == floor(acc[i]) &&
              (acc[i] < 0 || acc[i] >= s->nd))) {
            hpamd_logf(env, HPAMD_ERROR, NAME ": output_accelerations %g of output %d is not "
                       "-1 or a velocity state", acc[i], i + 1);
            return -1;
        }
        s->acc[i] = (int32_t)acc[i];
    }
    /* The build's AMD parameters (the start values of alpha, mass, coupling). */
    if (hpamd_resource_reals(r, "build_alpha", k, s->b_alpha) != 0 ||
        hpamd_resource_reals(r, "build_mass", k, s->b_mass) != 0)
        return -1;
    for (j = 0; j < k; ++j) {
        if (hpamd_resource_word(r, "build_coupling", j, word, sizeof word) != 0) return -1;
        s->b_coupling[j] = coupling_index(word);
    }
    return 0;
}

/* The constant data are what the build says: finite, the plant the
 * assembly of the frame, the hold the exponential of the plant over `step`. */
static int consistent(structure *s, const hpamd_env *env) {
    const int n = s->n, k = s->k, nz = s->nz;
    const char *bad = NULL;
    double d = 0.0;
    int j;
    zoh e;
    for (j = 0; j < k && !bad; ++j)
        if (!(isfinite(s->b_alpha[j]) && s->b_alpha[j] > 0 && isfinite(s->b_mass[j]) &&
              s->b_mass[j] > 0 && s->b_coupling[j] >= 0))
            bad = "the build's alpha, mass or coupling is not valid";
    if (!bad && !(all_finite(3 * n * n, s->Ms) && all_finite(2 * k, s->amd_damping) &&
                  all_finite(s->ny * nz, s->Cy)))
        bad = "the frame or the output map is not finite";
    if (!bad && !(isfinite(s->b_step) && s->b_step > 0)) bad = "step is not positive and finite";
    if (!bad && (assemble(s, s->b_alpha, s->b_mass, s->b_coupling, s->Ac, s->Bc, s->Ec) != 0 ||
                 (d = fmax(rel_diff(nz * nz, s->b_Ac, s->Ac),
                           fmax(rel_diff(nz * k, s->b_Bc, s->Bc),
                                rel_diff(nz, s->b_Ec, s->Ec)))) > CONSISTENCY_RTOL))
        bad = "Ac, Bc, Ec are not the plant of its frame and AMDs";
    if (!bad) {
        e.A = s->cache[0].A;
        e.B = s->cache[0].B;
        if (hold(s, s->b_Ac, s->b_Bc, s->b_Ec, s->b_step, &e) != 0 ||
            (d = fmax(rel_diff(nz * nz, s->b_zoh.A, e.A),
                      rel_diff(nz * (k + 1), s->b_zoh.B, e.B))) > CONSISTENCY_RTOL)
            bad = "Ad, BEd are not the hold of the plant over its step";
    }
    if (bad) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": the parameter file's building is not valid: %s "
                   "(relative difference %g)", bad, d);
        return -1;
    }
    s->b_zoh.h = s->b_step;
    return 0;
}

static void *load(hpamd_resource *r, const hpamd_env *env) {
    structure *s = (structure *)calloc(1, sizeof *s);
    int32_t outputs;
    if (!s) return NULL;
    if (hpamd_resource_int(r, "amds", 1, MAX_AMDS, &s->k) != 0 ||
        hpamd_resource_int(r, "floors", 1, MAX_DOF - s->k, &s->n) != 0 ||
        hpamd_resource_int(r, "outputs", 1, 4 * MAX_AMDS + 2 + 2 * MAX_DOF, &outputs) != 0 ||
        hpamd_resource_int(r, "secondary_outputs", 0, outputs, &s->nsec) != 0) {
        free(s);
        return NULL;
    }
    s->ny = outputs;
    s->nd = s->n + s->k;
    s->nz = 2 * s->nd;
    if (allocate(s) != 0 || read_data(s, r, env) != 0 || consistent(s, env) != 0) {
        free_model(s);
        return NULL;
    }
    return s;
}

static double *real(void *mv, int group, int index) {
    structure *s = (structure *)mv;
    switch (group) {
    case HPAMD_STRUCTURE_FORCE: return s->in + index;
    case HPAMD_STRUCTURE_GROUND: return s->in + s->k;
    case HPAMD_STRUCTURE_OUTPUT: return s->y + index;
    case HPAMD_STRUCTURE_ALPHA: return s->alpha + index;
    case HPAMD_STRUCTURE_MASS: return s->mass + index;
    case HPAMD_STRUCTURE_STROKE_LIMIT: return s->stroke_limit + index;
    default: return s->y + (s->ny - s->nsec) + index; /* SENSED */
    }
}

static int32_t *boolean(void *mv, int group, int index) {
    (void)group; (void)index;
    return &((structure *)mv)->run->end_stops;
}

static char *string(void *mv, int group, int index) {
    (void)group;
    return ((structure *)mv)->coupling + (size_t)index * HPAMD_NAME_CAP;
}

static const char *tunable_problem(const void *mv, int group, int index, double v) {
    (void)mv; (void)group; (void)index; (void)v;
    return NULL; /* no tunable parameters */
}

static void check(const void *mv, hpamd_problems *pr, const hpamd_env *env) {
    const structure *s = (const structure *)mv;
    int j;
    for (j = 0; j < s->k; ++j)
        if (!(isfinite(s->alpha[j]) && s->alpha[j] > 0))
            hpamd_problem(pr, env, NAME, "%s must be positive and finite, got %g",
                          hpamd_name(env, HPAMD_STRUCTURE_ALPHA, j), s->alpha[j]);
    for (j = 0; j < s->k; ++j)
        if (!(isfinite(s->mass[j]) && s->mass[j] > 0))
            hpamd_problem(pr, env, NAME, "%s must be positive and finite, got %g",
                          hpamd_name(env, HPAMD_STRUCTURE_MASS, j), s->mass[j]);
    for (j = 0; j < s->k; ++j)
        if (coupling_index(s->coupling + (size_t)j * HPAMD_NAME_CAP) < 0)
            hpamd_problem(pr, env, NAME, "%s must be 'paper' or 'momentum', got '%s'",
                          hpamd_name(env, HPAMD_STRUCTURE_COUPLING, j),
                          s->coupling + (size_t)j * HPAMD_NAME_CAP);
    if (s->run->end_stops && s->k != 1)
        hpamd_problem(pr, env, NAME, "end_stops are modelled for one AMD, the building has %d",
                      (int)s->k);
    else if (s->run->end_stops && !(isfinite(s->stroke_limit[0]) && s->stroke_limit[0] > 0))
        hpamd_problem(pr, env, NAME, "stroke_limit must be positive and finite, got %g",
                      s->stroke_limit[0]);
}

/* The plant of the run state's alpha, mass, coupling (the build's, or
 * assembled); empties the cache.  0, or -1 if it is singular or not finite. */
static int set_plant(structure *s) {
    int32_t coupling[MAX_AMDS];
    int j;
    s->build_plant = 1;
    for (j = 0; j < s->k; ++j) {
        coupling[j] = coupling_index(s->coupling + (size_t)j * HPAMD_NAME_CAP);
        if (!(s->alpha[j] == s->b_alpha[j] && s->mass[j] == s->b_mass[j] &&
              coupling[j] == s->b_coupling[j]))
            s->build_plant = 0;
    }
    s->ncache = s->next_slot = 0;
    if (s->build_plant) {
        memcpy(s->Ac, s->b_Ac, sizeof(double) * (size_t)(s->nz * s->nz));
        memcpy(s->Bc, s->b_Bc, sizeof(double) * (size_t)(s->nz * s->k));
        memcpy(s->Ec, s->b_Ec, sizeof(double) * (size_t)s->nz);
        return 0;
    }
    return assemble(s, s->alpha, s->mass, coupling, s->Ac, s->Bc, s->Ec);
}

static int initialize(void *mv, double start_time, const hpamd_env *env) {
    structure *s = (structure *)mv;
    if (set_plant(s) != 0) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": refused at initialisation: the plant for alpha = "
                   "%g, mass = %g is singular or not finite", s->alpha[0], s->mass[0]);
        return HPAMD_ERROR;
    }
    s->run->t0 = s->run->time = start_time;
    memset(s->z, 0, sizeof(double) * (size_t)s->nz);
    memset(s->y, 0, sizeof(double) * (size_t)s->ny);
    s->run->initialized = 1;
    return HPAMD_OK;
}

/* The hold over h: the build's, a cached one, or a new one in the cache. */
static const zoh *discrete(structure *s, double h) {
    zoh *e;
    int i;
    if (s->build_plant && h == s->b_step) return &s->b_zoh;
    for (i = 0; i < s->ncache; ++i)
        if (s->cache[i].h == h) return &s->cache[i];
    e = &s->cache[s->next_slot];
    if (hold(s, s->Ac, s->Bc, s->Ec, h, e) != 0) {
        e->h = NAN; /* the slot's matrices may be partly written: never matched */
        return NULL;
    }
    s->next_slot = (s->next_slot + 1) % CACHE;
    if (s->ncache < CACHE) s->ncache++;
    return e;
}

static int do_step(void *mv, double t, double h, const hpamd_env *env) {
    structure *s = (structure *)mv;
    const int nz = s->nz, k = s->k, nd = s->nd, kb = k + 1;
    double zn[2 * MAX_DOF], y[4 * MAX_AMDS + 2 + 2 * MAX_DOF], w = s->in[k], stop = 0.0;
    const zoh *d;
    int i, j;
    if (!s->run->initialized) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": doStep before a successful initialisation");
        return HPAMD_ERROR;
    }
    if (!isfinite(t) || !isfinite(h) || !(h > 0)) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": doStep(t = %g s, h = %g s): the time must be "
                   "finite and the step positive and finite", t, h);
        return HPAMD_ERROR;
    }
    if (fabs(t - s->run->time) > 1e-6 * h) {
        char b1[32], b2[32];
        hpamd_logf(env, HPAMD_ERROR, NAME ": doStep at t = %s s, expected %s s (steps must "
                   "follow each other)", hpamd_num(b1, t), hpamd_num(b2, s->run->time));
        return HPAMD_ERROR;
    }
    for (j = 0; j <= k; ++j)
        if (!isfinite(s->in[j])) {
            char b[32], list[640];
            size_t used = 0;
            for (i = 0; i < k && used < sizeof list; ++i)
                used += (size_t)snprintf(list + used, sizeof list - used, "%s = %g, ",
                                         hpamd_name(env, HPAMD_STRUCTURE_FORCE, i), s->in[i]);
            hpamd_logf(env, HPAMD_ERROR, NAME ": non-finite input at t = %s s (%s"
                       "ground_acceleration = %g); step refused", hpamd_num(b, t), list, w);
            return HPAMD_ERROR;
        }
    d = discrete(s, h);
    if (!d) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": the hold over h = %g s is not finite; step "
                   "refused", h);
        return HPAMD_ERROR;
    }
    /* z' = A z + B u + E w, in the order of control_design.multirate. */
    for (i = 0; i < nz; ++i) {
        double a = 0.0;
        for (j = 0; j < nz; ++j) a += d->A[i * nz + j] * s->z[j];
        for (j = 0; j < k; ++j) a = a + d->B[i * kb + j] * s->in[j];
        zn[i] = a + d->B[i * kb + k] * w;
    }
    if (s->run->end_stops) {
        /* The end stop of control_design.limits at each step (one AMD): the
         * stop force f over the step puts the piston at the stop, a plastic
         * impact J at the end zeroes the stroke velocity. */
        const int xa = 0, xf = k + s->floor[0] - 1, va = nd, vf = nd + xf;
        double st = zn[xa] - zn[xf], lim = s->alpha[0] * s->stroke_limit[0];
        if (fabs(st) > lim) {
            double f = (copysign(lim, st) - st) / (d->B[xa * kb] - d->B[xf * kb]), J;
            for (i = 0; i < nz; ++i) zn[i] += d->B[i * kb] * f;
            J = -(zn[va] - zn[vf]) / (s->Bc[va * k] - s->Bc[vf * k]);
            for (i = 0; i < nz; ++i) zn[i] += s->Bc[i * k] * J;
            stop = f + J / h;
        }
    }
    for (i = 0; i < nz; ++i)
        if (!isfinite(zn[i])) {
            hpamd_logf(env, HPAMD_ERROR, NAME ": the state is not finite after the step from "
                       "t = %.17g s (inputs too large); step refused", t);
            return HPAMD_ERROR;
        }
    for (i = 0; i < s->ny; ++i) {
        double acc = 0.0;
        const int v = s->acc[i];
        if (v < 0) {
            const double *row = s->Cy + i * nz;
            for (j = 0; j < nz; ++j)
                if (row[j] != 0.0) acc += row[j] * zn[j];
            y[i] = acc;
            continue;
        }
        for (j = 0; j < nz; ++j) acc += zn[j] * s->Ac[v * nz + j];
        for (j = 0; j < k; ++j) acc = acc + s->Bc[v * k + j] * (s->in[j] + (j ? 0.0 : stop));
        y[i] = acc + (s->Ec[v] + 1.0) * w;
        if (!isfinite(y[i])) {
            hpamd_logf(env, HPAMD_ERROR, NAME ": roof_absolute_acceleration is not finite after "
                       "the step from t = %.17g s; step refused", t);
            return HPAMD_ERROR;
        }
    }
    memcpy(s->z, zn, sizeof(double) * (size_t)nz);
    memcpy(s->y, y, sizeof(double) * (size_t)s->ny);
    s->run->time = t + h;
    return HPAMD_OK;
}

static void *state(void *mv, size_t *size) {
    structure *s = (structure *)mv;
    *size = s->size;
    return s->block;
}

static int check_state(const void *mv, const void *bytes, const hpamd_env *env) {
    const structure *s = (const structure *)mv;
    const run_head *run = (const run_head *)bytes;
    const double *d = (const double *)bytes;
    const char *text = (const char *)bytes + (s->coupling - (const char *)(void *)s->block);
    int j, bad = (run->initialized != 0 && run->initialized != 1) ||
                 (run->end_stops != 0 && run->end_stops != 1) || !isfinite(run->time) ||
                 !isfinite(run->t0) || !all_finite(s->nz, d + (s->z - s->block));
    for (j = 0; j < s->k && !bad; ++j)
        bad = memchr(text + (size_t)j * HPAMD_NAME_CAP, '\0', HPAMD_NAME_CAP) == NULL;
    if (bad) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": serialized state is inconsistent");
        return HPAMD_ERROR;
    }
    return HPAMD_OK;
}

static int restored(void *mv, const hpamd_env *env) {
    structure *s = (structure *)mv;
    if (s->run->initialized && set_plant(s) != 0) {
        s->run->initialized = 0;
        hpamd_logf(env, HPAMD_ERROR, NAME ": the restored state's plant is singular or not "
                   "finite: the instance must be initialised again");
        return HPAMD_ERROR;
    }
    s->ncache = s->next_slot = 0;
    return HPAMD_OK;
}

const hpamd_model_ops hpamd_structure_ops = {
    NAME, 0x53545233u /* "STR3" */, &hpamd_structure_layout, load, free_model, dims, real,
    boolean, string, tunable_problem, check, initialize, do_step, state, check_state,
    restored};
