/*
 * HPAMDStructure core: a building with its HP-AMDs (section 4.1 for n floors
 * and k AMDs), the inputs held over each communication step and advanced by
 * the exact zero-order hold for that step, with the actuator's optional end
 * stops (one AMD).  The same operations as hpamd_fmu/structure.py and
 * control_design.multirate.
 *
 * The resource file carries the dimensions, the frame's matrices, the AMDs'
 * floors and devices, the build's plant (A_c, B_c, E_c for the build's
 * alpha, mass, coupling), its hold over the build's step and the output map
 * (hpamd_fmu.interface); another step (or plant) is discretised here, by the
 * exponential of the augmented matrix, and kept in a cache of CACHE entries
 * (round robin), so that a run with varying steps costs bounded memory.
 *
 * Value references (hpamd_fmu.interface): 0..k-1 actuator_force[_j],
 * k ground_acceleration, the primary outputs, alpha[_j], mass[_j],
 * coupling[_j] (String), end_stops (Boolean), stroke_limit[_j], the other
 * sensed states.  The paper's: 0 actuator_force, 1 ground_acceleration,
 * 2..12 the outputs, 13 alpha, 14 mass, 15 coupling, 16 end_stops,
 * 17 stroke_limit.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hpamd_core.h"

#define NAME "HPAMDStructure"
#define MAXZ HPAMD_MAX_STATES
#define MAXK HPAMD_MAX_AMDS
#define MAXN (HPAMD_MAX_DOF - 1)
#define MAXY HPAMD_MAX_OUTPUTS
#define CACHE 8

static const char *const COUPLINGS[2] = {"paper", "momentum"};

typedef struct {
    double h;
    double A[MAXZ * MAXZ];       /* nz x nz, packed */
    double B[MAXZ * (MAXK + 1)]; /* nz x (k + 1): the forces, then the ground */
} zoh;

typedef struct {
    int32_t n, k, nd, nz, ny, nsec; /* floors, AMDs, dofs, states, outputs, after params */
    int32_t floor[MAXK];            /* 1 = roof */
    double in[MAXK + 1];
    double y[MAXY];
    double alpha[MAXK], mass[MAXK], stroke_limit[MAXK];
    int32_t coupling[MAXK]; /* index in COUPLINGS, -1: an unknown string was set */
    int32_t end_stops;
    char coupling_text[MAXK][32];
    /* from the resource file */
    double Ms[MAXN * MAXN], Cs[MAXN * MAXN], Ks[MAXN * MAXN];
    double amd_damping[MAXK], amd_stiffness[MAXK];
    double b_alpha[MAXK], b_mass[MAXK];
    int32_t b_coupling[MAXK];
    double b_Ac[MAXZ * MAXZ], b_Bc[MAXZ * MAXK], b_Ec[MAXZ], b_step;
    zoh b_zoh; /* the build's plant over the build's step */
    double Cy[MAXY * MAXZ];  /* outputs = Cy z, but for the accelerations */
    int32_t acc[MAXY];       /* -1, or the velocity state of an absolute acceleration */
    /* run */
    int32_t initialized, build_plant, ncache, next_slot;
    double t0, time;
    double z[MAXZ];
    double Ac[MAXZ * MAXZ], Bc[MAXZ * MAXK], Ec[MAXZ];
    zoh cache[CACHE];
} structure;

/* Value references of the parameters. */
static unsigned p0(const structure *s) { return (unsigned)(s->k + 1 + s->ny - s->nsec); }
static unsigned vr_alpha(const structure *s, int j) { return p0(s) + (unsigned)j; }
static unsigned vr_mass(const structure *s, int j) { return p0(s) + (unsigned)(s->k + j); }
static unsigned vr_coupling(const structure *s, int j) {
    return p0(s) + (unsigned)(2 * s->k + j);
}
static unsigned vr_end_stops(const structure *s) { return p0(s) + (unsigned)(3 * s->k); }
static unsigned vr_stroke(const structure *s, int j) {
    return p0(s) + (unsigned)(3 * s->k + 1 + j);
}
static unsigned vr_count(const void *mv) {
    const structure *s = (const structure *)mv;
    return p0(s) + (unsigned)(4 * s->k + 1 + s->nsec);
}

/* "alpha" or "alpha_<j+1>" (hpamd_fmu.interface's rule). */
static const char *amd_name(const structure *s, const char *q, int j, char *buf) {
    if (s->k == 1) snprintf(buf, 48, "%s", q);
    else snprintf(buf, 48, "%s_%d", q, j + 1);
    return buf;
}

static int coupling_index(const char *s) {
    int i;
    for (i = 0; i < 2; ++i)
        if (strcmp(s, COUPLINGS[i]) == 0) return i;
    return -1;
}

static int load(void *mv, const char *dir, const hpamd_logger *lg) {
    structure *s = (structure *)mv;
    hpamd_resource *r = hpamd_resource_open(dir, lg);
    char word[32], name[48];
    double dims[4], v, flag, f[MAXK], acc[MAXY];
    int bad = 0, i, j, n, k, nz, ny;
    memset(s, 0, sizeof *s);
    if (!r) return HPAMD_ERROR;
    if (hpamd_resource_word(r, "model", word, sizeof word) != 0 || strcmp(word, NAME) != 0) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": the parameter file is not this model's");
        bad = 1;
    }
    bad = bad || hpamd_resource_reals(r, "floors", 1, &dims[0]) != 0 ||
          hpamd_resource_reals(r, "amds", 1, &dims[1]) != 0 ||
          hpamd_resource_reals(r, "outputs", 1, &dims[2]) != 0 ||
          hpamd_resource_reals(r, "secondary_outputs", 1, &dims[3]) != 0;
    if (!bad && !(dims[1] >= 1 && dims[1] <= MAXK && dims[0] >= 1 &&
                  dims[0] + dims[1] <= HPAMD_MAX_DOF && dims[2] >= 1 && dims[2] <= MAXY &&
                  dims[3] >= 0 && dims[3] <= dims[2] && dims[0] == floor(dims[0]) &&
                  dims[1] == floor(dims[1]) && dims[2] == floor(dims[2]) &&
                  dims[3] == floor(dims[3]))) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": this FMU models at most %d degrees of freedom "
                   "(%d AMDs) and %d outputs; the parameter file has %g floors, %g AMDs, %g "
                   "outputs", HPAMD_MAX_DOF, MAXK, MAXY, dims[0], dims[1], dims[2]);
        bad = 1;
    }
    if (bad) {
        hpamd_resource_close(r);
        return HPAMD_ERROR;
    }
    n = s->n = (int32_t)dims[0];
    k = s->k = (int32_t)dims[1];
    s->nd = n + k;
    nz = s->nz = 2 * (n + k);
    ny = s->ny = (int32_t)dims[2];
    s->nsec = (int32_t)dims[3];
    bad = hpamd_resource_reals(r, "amd_floor", k, f) != 0;
    for (j = 0; j < k && !bad; ++j) {
        bad = bad || hpamd_resource_reals(r, amd_name(s, "alpha", j, name), 1,
                                          &s->alpha[j]) != 0 ||
              hpamd_resource_reals(r, amd_name(s, "mass", j, name), 1, &s->mass[j]) != 0 ||
              hpamd_resource_reals(r, amd_name(s, "stroke_limit", j, name), 1, &v) != 0 ||
              hpamd_resource_word(r, amd_name(s, "coupling", j, name), word,
                                  sizeof word) != 0;
        if (bad) break;
        s->stroke_limit[j] = v;
        s->b_alpha[j] = s->alpha[j];
        s->b_mass[j] = s->mass[j];
        s->coupling[j] = s->b_coupling[j] = coupling_index(word);
        snprintf(s->coupling_text[j], sizeof s->coupling_text[j], "%s", word);
        if (!(f[j] >= 1 && f[j] <= n && f[j] == floor(f[j])) || s->b_coupling[j] < 0) bad = 1;
        s->floor[j] = (int32_t)f[j];
    }
    bad = bad || hpamd_resource_reals(r, "end_stops", 1, &flag) != 0 ||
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
          hpamd_resource_reals(r, "output_accelerations", ny, acc) != 0;
    hpamd_resource_close(r);
    if (bad) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": the parameter file's building is not valid");
        return HPAMD_ERROR;
    }
    s->end_stops = flag != 0.0;
    s->b_zoh.h = s->b_step;
    for (i = 0; i < ny; ++i) {
        if (!(acc[i] >= -1 && acc[i] < nz && acc[i] == floor(acc[i]))) bad = 1;
        s->acc[i] = (int32_t)acc[i];
    }
    for (i = 0; i < nz * nz; ++i)
        if (!isfinite(s->b_Ac[i]) || !isfinite(s->b_zoh.A[i])) bad = 1;
    if (bad) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": the parameter file's plant is not valid");
        return HPAMD_ERROR;
    }
    return HPAMD_OK;
}

/* AMD j of the parameter at vr and its kind (0 alpha, 1 mass, 2 coupling,
 * 3 end_stops, 4 stroke_limit), or -1. */
static int parameter_of(const structure *s, unsigned vr, int *j) {
    unsigned base = p0(s);
    if (vr < base || vr >= vr_stroke(s, s->k - 1) + 1) return -1;
    vr -= base;
    if (vr == (unsigned)(3 * s->k)) {
        *j = 0;
        return 3;
    }
    if (vr > (unsigned)(3 * s->k)) {
        *j = (int)vr - 3 * s->k - 1;
        return 4;
    }
    *j = (int)vr % s->k;
    return (int)vr / s->k;
}

/* The output index of vr, or -1. */
static int output_of(const structure *s, unsigned vr) {
    unsigned first = (unsigned)s->k + 1, primary = (unsigned)(s->ny - s->nsec);
    if (vr >= first && vr < first + primary) return (int)(vr - first);
    if (vr >= vr_stroke(s, s->k - 1) + 1 && vr < vr_count(s))
        return (int)(primary + vr - (vr_stroke(s, s->k - 1) + 1));
    return -1;
}

static int vr_type(const void *mv, unsigned vr) {
    const structure *s = (const structure *)mv;
    int j, p = parameter_of(s, vr, &j);
    if (vr <= (unsigned)s->k || output_of(s, vr) >= 0 || p == 0 || p == 1 || p == 4)
        return HPAMD_REAL;
    if (p == 2) return HPAMD_STRING;
    if (p == 3) return HPAMD_BOOLEAN;
    return HPAMD_NONE;
}

static int unknown(const hpamd_logger *lg, unsigned vr, const char *what) {
    hpamd_logf(lg, HPAMD_ERROR, NAME ": unknown %s value reference %u", what, vr);
    return HPAMD_ERROR;
}

static int fixed_after_init(const hpamd_logger *lg, const char *name) {
    hpamd_logf(lg, HPAMD_ERROR, NAME ": %s is a fixed parameter and cannot be changed after "
               "initialisation", name);
    return HPAMD_ERROR;
}

static int get_real(const void *mv, unsigned vr, double *v, const hpamd_logger *lg) {
    const structure *s = (const structure *)mv;
    int j, p = parameter_of(s, vr, &j), o = output_of(s, vr);
    if (vr <= (unsigned)s->k) *v = s->in[vr];
    else if (o >= 0) *v = s->y[o];
    else if (p == 0) *v = s->alpha[j];
    else if (p == 1) *v = s->mass[j];
    else if (p == 4) *v = s->stroke_limit[j];
    else return unknown(lg, vr, "Real");
    return HPAMD_OK;
}

static int set_real(void *mv, unsigned vr, double v, int phase, const hpamd_logger *lg) {
    structure *s = (structure *)mv;
    double *target;
    char name[48];
    int j, p = parameter_of(s, vr, &j);
    if (vr <= (unsigned)s->k) {
        s->in[vr] = v;
        return HPAMD_OK;
    }
    if (output_of(s, vr) >= 0) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": value reference %u is an output and cannot be "
                   "set", vr);
        return HPAMD_ERROR;
    }
    if (p == 0) { target = &s->alpha[j]; amd_name(s, "alpha", j, name); }
    else if (p == 1) { target = &s->mass[j]; amd_name(s, "mass", j, name); }
    else if (p == 4) { target = &s->stroke_limit[j]; amd_name(s, "stroke_limit", j, name); }
    else return unknown(lg, vr, "Real");
    if (phase == HPAMD_PHASE_STEP) return fixed_after_init(lg, name);
    *target = v;
    return HPAMD_OK;
}

static int get_boolean(const void *mv, unsigned vr, int *v, const hpamd_logger *lg) {
    int j;
    if (parameter_of((const structure *)mv, vr, &j) != 3) return unknown(lg, vr, "Boolean");
    *v = ((const structure *)mv)->end_stops;
    return HPAMD_OK;
}

static int set_boolean(void *mv, unsigned vr, int v, int phase, const hpamd_logger *lg) {
    int j;
    if (parameter_of((const structure *)mv, vr, &j) != 3) return unknown(lg, vr, "Boolean");
    if (phase == HPAMD_PHASE_STEP) return fixed_after_init(lg, "end_stops");
    ((structure *)mv)->end_stops = v != 0;
    return HPAMD_OK;
}

static int get_string(const void *mv, unsigned vr, const char **v, const hpamd_logger *lg) {
    int j;
    if (parameter_of((const structure *)mv, vr, &j) != 2) return unknown(lg, vr, "String");
    *v = ((const structure *)mv)->coupling_text[j];
    return HPAMD_OK;
}

static int set_string(void *mv, unsigned vr, const char *v, int phase,
                      const hpamd_logger *lg) {
    structure *s = (structure *)mv;
    char name[48];
    int j;
    if (parameter_of(s, vr, &j) != 2) return unknown(lg, vr, "String");
    if (phase == HPAMD_PHASE_STEP) return fixed_after_init(lg, amd_name(s, "coupling", j, name));
    if (!v) v = "";
    s->coupling[j] = strlen(v) < sizeof s->coupling_text[j] ? coupling_index(v) : -1;
    snprintf(s->coupling_text[j], sizeof s->coupling_text[j], "%s", v);
    return HPAMD_OK; /* an unknown value is refused at initialisation */
}

/* Eq. (2) for the current alpha, mass, coupling (as control_design.model). */
static int assemble(structure *s) {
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
        M[j * nd + j] = s->mass[j];
        /* The device between the mass block and its floor. */
        R[j * nr + j] += ka;
        R[j * nr + f] -= ka;
        R[f * nr + j] -= ka;
        R[f * nr + f] += ka;
        R[j * nr + nd + j] += ca;
        R[j * nr + nd + f] -= ca;
        R[f * nr + nd + j] -= ca;
        R[f * nr + nd + f] += ca;
        R[j * nr + 2 * nd + j] = -1.0 / s->alpha[j];
        R[f * nr + 2 * nd + j] = s->coupling[j] == 0 ? 1.0 : 1.0 / s->alpha[j];
    }
    for (i = 0; i < nd; ++i) {
        double e = 0.0;
        for (j = 0; j < nd; ++j) e -= M[i * nd + j];
        R[i * nr + 2 * nd + k] = e;
    }
    if (hpamd_solve(nd, M, nr, R) != 0) status = -1;
    if (status == 0) {
        memset(s->Ac, 0, sizeof(double) * (size_t)(nz * nz));
        memset(s->Bc, 0, sizeof(double) * (size_t)(nz * k));
        memset(s->Ec, 0, sizeof(double) * (size_t)nz);
        for (i = 0; i < nd; ++i) {
            s->Ac[i * nz + nd + i] = 1.0;
            for (j = 0; j < nd; ++j) {
                s->Ac[(nd + i) * nz + j] = -R[i * nr + j];
                s->Ac[(nd + i) * nz + nd + j] = -R[i * nr + nd + j];
            }
            for (j = 0; j < k; ++j) s->Bc[(nd + i) * k + j] = R[i * nr + 2 * nd + j];
            s->Ec[nd + i] = R[i * nr + 2 * nd + k];
        }
        for (i = 0; i < nz * nz; ++i)
            if (!isfinite(s->Ac[i])) status = -1;
    }
    free(M);
    return status;
}

static int initialize(void *mv, double start_time, const hpamd_logger *lg) {
    structure *s = (structure *)mv;
    hpamd_problems pr;
    char name[48];
    int j;
    memset(&pr, 0, sizeof pr);
    if (!isfinite(start_time))
        hpamd_problem(&pr, lg, NAME, "start time must be finite, got %g", start_time);
    for (j = 0; j < s->k; ++j)
        if (!(isfinite(s->alpha[j]) && s->alpha[j] > 0))
            hpamd_problem(&pr, lg, NAME, "%s must be positive and finite, got %g",
                          amd_name(s, "alpha", j, name), s->alpha[j]);
    for (j = 0; j < s->k; ++j)
        if (!(isfinite(s->mass[j]) && s->mass[j] > 0))
            hpamd_problem(&pr, lg, NAME, "%s must be positive and finite, got %g",
                          amd_name(s, "mass", j, name), s->mass[j]);
    for (j = 0; j < s->k; ++j)
        if (s->coupling[j] < 0)
            hpamd_problem(&pr, lg, NAME, "%s must be 'paper' or 'momentum', got '%s'",
                          amd_name(s, "coupling", j, name), s->coupling_text[j]);
    if (s->end_stops && s->k != 1)
        hpamd_problem(&pr, lg, NAME, "end_stops are modelled for one AMD, the building has %d",
                      (int)s->k);
    else if (s->end_stops && !(isfinite(s->stroke_limit[0]) && s->stroke_limit[0] > 0))
        hpamd_problem(&pr, lg, NAME, "stroke_limit must be positive and finite, got %g",
                      s->stroke_limit[0]);
    if (pr.count == 0) {
        s->build_plant = 1;
        for (j = 0; j < s->k; ++j)
            if (!(s->alpha[j] == s->b_alpha[j] && s->mass[j] == s->b_mass[j] &&
                  s->coupling[j] == s->b_coupling[j]))
                s->build_plant = 0;
        if (s->build_plant) {
            memcpy(s->Ac, s->b_Ac, sizeof s->Ac);
            memcpy(s->Bc, s->b_Bc, sizeof s->Bc);
            memcpy(s->Ec, s->b_Ec, sizeof s->Ec);
        } else if (assemble(s) != 0) {
            hpamd_problem(&pr, lg, NAME, "the plant for alpha = %g, mass = %g is singular or "
                          "not finite", s->alpha[0], s->mass[0]);
        }
    }
    if (hpamd_refuse(&pr, lg, NAME) != HPAMD_OK) return HPAMD_ERROR;
    s->t0 = s->time = start_time;
    memset(s->z, 0, sizeof s->z);
    memset(s->y, 0, sizeof s->y);
    s->ncache = 0;
    s->next_slot = 0;
    s->initialized = 1;
    return HPAMD_OK;
}

/* The hold over h: the build's, a cached one, or a new one in the cache. */
static const zoh *discrete(structure *s, double h) {
    const int nz = s->nz, k = s->k, na = nz + k + 1;
    double *aug, *F;
    zoh *e;
    int i, j, status;
    if (s->build_plant && h == s->b_step) return &s->b_zoh;
    for (i = 0; i < s->ncache; ++i)
        if (s->cache[i].h == h) return &s->cache[i];
    aug = (double *)calloc(2 * (size_t)(na * na), sizeof(double));
    if (!aug) return NULL;
    F = aug + na * na;
    for (i = 0; i < nz; ++i) {
        for (j = 0; j < nz; ++j) aug[i * na + j] = s->Ac[i * nz + j] * h;
        for (j = 0; j < k; ++j) aug[i * na + nz + j] = s->Bc[i * k + j] * h;
        aug[i * na + nz + k] = s->Ec[i] * h;
    }
    status = hpamd_expm(na, aug, F);
    if (status == 0) {
        e = &s->cache[s->next_slot];
        s->next_slot = (s->next_slot + 1) % CACHE;
        if (s->ncache < CACHE) s->ncache++;
        e->h = h;
        for (i = 0; i < nz; ++i) {
            for (j = 0; j < nz; ++j) e->A[i * nz + j] = F[i * na + j];
            for (j = 0; j <= k; ++j) e->B[i * (k + 1) + j] = F[i * na + nz + j];
        }
    } else {
        e = NULL;
    }
    free(aug);
    return e;
}

static int do_step(void *mv, double t, double h, const hpamd_logger *lg) {
    structure *s = (structure *)mv;
    const int nz = s->nz, k = s->k, nd = s->nd, kb = k + 1;
    double zn[MAXZ], y[MAXY], w = s->in[k], stop = 0.0;
    const zoh *d;
    int i, j;
    if (!s->initialized) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": doStep before a successful initialisation");
        return HPAMD_ERROR;
    }
    if (!isfinite(t) || !isfinite(h) || !(h > 0)) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": doStep(t = %g s, h = %g s): the time must be "
                   "finite and the step positive and finite", t, h);
        return HPAMD_ERROR;
    }
    if (fabs(t - s->time) > 1e-6 * h) {
        char b1[32], b2[32];
        hpamd_logf(lg, HPAMD_ERROR, NAME ": doStep at t = %s s, expected %s s (steps must "
                   "follow each other)", hpamd_num(b1, t), hpamd_num(b2, s->time));
        return HPAMD_ERROR;
    }
    for (j = 0; j <= k; ++j)
        if (!isfinite(s->in[j])) {
            char b[32], list[640];
            size_t used = 0;
            for (i = 0; i < k && used < sizeof list; ++i)
                used += (size_t)(k == 1 ? snprintf(list + used, sizeof list - used,
                                                   "actuator_force = %g, ", s->in[i])
                                        : snprintf(list + used, sizeof list - used,
                                                   "actuator_force_%d = %g, ", i + 1,
                                                   s->in[i]));
            hpamd_logf(lg, HPAMD_ERROR, NAME ": non-finite input at t = %s s (%s"
                       "ground_acceleration = %g); step refused", hpamd_num(b, t), list, w);
            return HPAMD_ERROR;
        }
    d = discrete(s, h);
    if (!d) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": the hold over h = %g s is not finite; step "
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
    if (s->end_stops) {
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
            hpamd_logf(lg, HPAMD_ERROR, NAME ": the state is not finite after the step from "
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
            hpamd_logf(lg, HPAMD_ERROR, NAME ": roof_absolute_acceleration is not finite after "
                       "the step from t = %.17g s; step refused", t);
            return HPAMD_ERROR;
        }
    }
    memcpy(s->z, zn, sizeof(double) * (size_t)nz);
    memcpy(s->y, y, sizeof(double) * (size_t)s->ny);
    s->time = t + h;
    return HPAMD_OK;
}

static int check_state(const void *mv, const hpamd_logger *lg) {
    const structure *s = (const structure *)mv;
    int j, bad = (s->initialized != 0 && s->initialized != 1) || s->ncache < 0 ||
                 s->ncache > CACHE || s->next_slot < 0 || s->next_slot >= CACHE ||
                 !isfinite(s->time) || s->k < 1 || s->k > MAXK || s->n < 1 ||
                 s->n + s->k > HPAMD_MAX_DOF || s->nd != s->n + s->k ||
                 s->nz != 2 * s->nd || s->ny < 1 || s->ny > MAXY || s->nsec < 0 ||
                 s->nsec > s->ny;
    for (j = 0; j < MAXK && !bad; ++j)
        bad = s->coupling[j] < -1 || s->coupling[j] > 1 ||
              (j < s->k && (s->b_coupling[j] < 0 || s->b_coupling[j] > 1 ||
                            s->floor[j] < 1 || s->floor[j] > s->n)) ||
              memchr(s->coupling_text[j], '\0', sizeof s->coupling_text[j]) == NULL;
    for (j = 0; j < s->ny && !bad; ++j) bad = s->acc[j] < -1 || s->acc[j] >= s->nz;
    if (bad) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": serialized state is inconsistent");
        return HPAMD_ERROR;
    }
    return HPAMD_OK;
}

const hpamd_model_ops hpamd_structure_ops = {
    NAME, 0x53545232u /* "STR2" */, sizeof(structure), load, vr_type, get_real, set_real,
    get_boolean, set_boolean, get_string, set_string, initialize, do_step, check_state,
    vr_count};
