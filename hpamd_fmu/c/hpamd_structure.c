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
 *
 * A shear building with hysteretic storeys (a `hysteresis` entry in the
 * resource file: bilinear or Bouc-Wen) is stepped by the integrators of
 * control_design.hysteretic_response instead, one substep per communication
 * step up to the build's step (see "Hysteretic storeys" below); its run
 * state adds each storey's yielding sign, plastic drift, z and peak drift.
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
/* Exponentials of the bilinear building kept per set of yielding storeys and step. */
#define HCACHE 16
/* A ductility beyond any physical meaning: the step is refused as diverged
 * (control_design.hysteretic_response.DIVERGED_DUCTILITY). */
#define DIVERGED_DUCTILITY 1e3
/* Run-state values per storey: sign, plastic, zeta, peak, onset, energy. */
#define RUN 6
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

enum { LINEAR = 0, BILINEAR = 1, BOUC_WEN = 2 };
static const char *const LAWS[3] = {"linear", "bilinear", "bouc-wen"};

/* One exponential of the bilinear building's augmented system. */
typedef struct {
    double h;
    unsigned char *mask; /* n: the storeys yielding */
    double *E;           /* na x na */
} hexp;

/* The hysteretic storeys, storey 1 (on the ground) first. */
typedef struct {
    int32_t law, na; /* LINEAR, BILINEAR, BOUC_WEN; augmented size [z; u; c; g] */
    /* constant, from the resource file */
    double *k, *T, *dy, *ratio, *kpost, *qy, shape[3], omega;
    /* derived from the plant */
    double *minv_tt; /* nd x n: M^-1 T^T */
    double *A0, *A;  /* na x na: every storey elastic; the current set */
    int32_t nexp, next_exp;
    hexp exps[HCACHE];
    double *work;    /* scratch */
    unsigned char *mask;
} storeys;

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
    /* hysteretic storeys: their law, and in the run state (after the coupling
     * texts) each storey's sign of yielding, plastic drift, z, peak |drift|,
     * the plastic drift where its yielding began and its hysteretic energy
     * (bilinear: closed yieldings; Bouc-Wen: the work integral), then the
     * storey force, ductility and energy outputs (roof's storey first) */
    storeys st;
    double *sign, *plastic, *zeta, *peak, *onset, *energy, *hy;
} structure;

static void dims(const void *mv, int32_t *d) {
    const structure *s = (const structure *)mv;
    d[HPAMD_STRUCTURE_DIM_AMDS] = s->k;
    d[HPAMD_STRUCTURE_DIM_OUTPUTS] = s->ny - s->nsec;
    d[HPAMD_STRUCTURE_DIM_SENSED] = s->nsec;
    d[HPAMD_STRUCTURE_DIM_STOREYS] = s->st.law == LINEAR ? 0 : s->n;
}

static void free_model(void *mv) {
    structure *s = (structure *)mv;
    if (!s) return;
    free(s->konst);
    free(s->derived);
    free(s->block);
    free(s->st.k);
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
                k * HPAMD_NAME_CAP / sizeof(double) + (s->st.law == LINEAR ? 0 : RUN * n + 3 * n);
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
    if (s->st.law != LINEAR) {
        p += k * HPAMD_NAME_CAP / sizeof(double);
        s->sign = take(&p, n);
        s->plastic = take(&p, n);
        s->zeta = take(&p, n);
        s->peak = take(&p, n);
        s->onset = take(&p, n);
        s->energy = take(&p, n);
        s->hy = take(&p, 3 * n);
    }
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

/* --- Hysteretic storeys: the resource entries -------------------------------- */
static int allocate_storeys(structure *s) {
    storeys *h = &s->st;
    const size_t n = (size_t)s->n, nd = (size_t)s->nd, na = (size_t)h->na;
    size_t total = 6 * n + n * nd + nd * n + 2 * na * na + HCACHE * na * na + 8 * na * na +
                   16 * na + ((HCACHE + 1) * n + sizeof(double)) / sizeof(double) + 1;
    double *p;
    int i;
    h->k = (double *)calloc(total, sizeof(double));
    if (!h->k) return -1;
    p = h->k + n;
    h->T = take(&p, n * nd);
    h->dy = take(&p, n);
    h->ratio = take(&p, n);
    h->kpost = take(&p, n);
    h->qy = take(&p, n);
    h->minv_tt = take(&p, nd * n);
    h->A0 = take(&p, na * na);
    h->A = take(&p, na * na);
    for (i = 0; i < HCACHE; ++i) h->exps[i].E = take(&p, na * na);
    h->work = take(&p, 8 * na * na + 16 * na);
    h->mask = (unsigned char *)(void *)p;
    for (i = 0; i < HCACHE; ++i) h->exps[i].mask = h->mask + (size_t)(i + 1) * n;
    return 0;
}

/* The storeys' laws: every number checked, the springs and drift map those
 * of the frame's stiffness (K_s = T_s^T diag(k) T_s). */
static int read_storeys(structure *s, hpamd_resource *r, const hpamd_env *env) {
    storeys *h = &s->st;
    const int n = s->n, nd = s->nd, k = s->k;
    char why[160] = "";
    double d = 0.0, big = 0.0;
    int i, j, c;
    if (hpamd_resource_reals(r, "storey_stiffness", n, h->k) != 0 ||
        hpamd_resource_reals(r, "drift_map", n * nd, h->T) != 0 ||
        hpamd_resource_reals(r, "yield_drift", n, h->dy) != 0 ||
        hpamd_resource_reals(r, "post_yield_ratio", n, h->ratio) != 0 ||
        hpamd_resource_reals(r, "bouc_wen", 3, h->shape) != 0 ||
        hpamd_resource_reals(r, "spectral_radius", 1, &h->omega) != 0)
        return -1;
    for (i = 0; i < n && !why[0]; ++i) {
        if (!(isfinite(h->k[i]) && h->k[i] > 0))
            snprintf(why, sizeof why, "storey_stiffness of storey %d must be positive, got %g",
                     i + 1, h->k[i]);
        else if (!(isfinite(h->dy[i]) && h->dy[i] > 0))
            snprintf(why, sizeof why, "yield_drift of storey %d must be positive (m), got %g",
                     i + 1, h->dy[i]);
        else if (!(h->ratio[i] >= 0 && h->ratio[i] < 1))
            snprintf(why, sizeof why, "post_yield_ratio of storey %d must lie in [0, 1), got "
                     "%g", i + 1, h->ratio[i]);
    }
    if (!why[0] && !(all_finite(3, h->shape) && h->shape[0] >= 1))
        snprintf(why, sizeof why, "the Bouc-Wen exponent must be finite and >= 1, got %g",
                 h->shape[0]);
    if (!why[0] && !(h->shape[1] + h->shape[2] > 0))
        snprintf(why, sizeof why, "beta + gamma must be positive, got %g + %g", h->shape[1],
                 h->shape[2]);
    if (!why[0] && !(isfinite(h->omega) && h->omega >= 0))
        snprintf(why, sizeof why, "spectral_radius must be finite and non-negative, got %g",
                 h->omega);
    if (!why[0] && !all_finite(n * nd, h->T)) snprintf(why, sizeof why, "drift_map is not finite");
    for (i = 0; i < n && !why[0]; ++i)
        for (c = 0; c < k; ++c)
            if (h->T[i * nd + c] != 0.0)
                snprintf(why, sizeof why, "drift_map moves storey %d with an AMD", i + 1);
    if (!why[0]) {
        for (i = 0; i < n; ++i)
            for (j = 0; j < n; ++j) {
                double kij = 0.0;
                for (c = 0; c < n; ++c)
                    kij += h->T[c * nd + k + i] * h->k[c] * h->T[c * nd + k + j];
                d = fmax(d, fabs(kij - s->Ks[i * n + j]));
                big = fmax(big, fabs(s->Ks[i * n + j]));
            }
        if (!(d <= CONSISTENCY_RTOL * big))
            snprintf(why, sizeof why, "storey_stiffness and drift_map are not the frame's "
                     "stiffness (relative difference %g)", big > 0 ? d / big : d);
    }
    if (why[0]) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": the parameter file's hysteresis is not valid: %s",
                   why);
        return -1;
    }
    for (i = 0; i < n; ++i) {
        h->kpost[i] = (1.0 - h->ratio[i]) * h->k[i];
        h->qy[i] = h->kpost[i] * h->dy[i];
    }
    return 0;
}

/* After the plant changed: M^-1 T^T and the augmented system with every
 * storey elastic (control_design.bilinear_storeys: states, the held forces,
 * the storeys' offsets c, the ground held); the exponentials are dropped. */
static int storeys_plant(structure *s, const double *mass) {
    storeys *h = &s->st;
    const int n = s->n, k = s->k, nd = s->nd, nz = s->nz, na = h->na;
    double *M = h->work;
    int i, j;
    memset(M, 0, sizeof(double) * (size_t)(nd * nd));
    for (j = 0; j < k; ++j) M[j * nd + j] = mass[j];
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) M[(k + i) * nd + k + j] = s->Ms[i * n + j];
    for (i = 0; i < nd; ++i)
        for (j = 0; j < n; ++j) h->minv_tt[i * n + j] = h->T[j * nd + i];
    if (hpamd_solve(nd, M, n, h->minv_tt) != 0 || !all_finite(nd * n, h->minv_tt)) return -1;
    memset(h->A0, 0, sizeof(double) * (size_t)(na * na));
    for (i = 0; i < nz; ++i) {
        for (j = 0; j < nz; ++j) h->A0[i * na + j] = s->Ac[i * nz + j];
        for (j = 0; j < k; ++j) h->A0[i * na + nz + j] = s->Bc[i * k + j];
    }
    for (i = 0; i < nd; ++i) {
        for (j = 0; j < n; ++j) h->A0[(nd + i) * na + nz + k + j] = -h->minv_tt[i * n + j];
        h->A0[(nd + i) * na + nz + k + n] = -1.0; /* M^-1 E = -1: the ground's load */
    }
    h->nexp = h->next_exp = 0;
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
    s->st.na = s->nz + s->k + s->n + 1;
    if (hpamd_resource_has(r, "hysteresis")) {
        char word[HPAMD_NAME_CAP] = "";
        if (hpamd_resource_word(r, "hysteresis", 0, word, sizeof word) != 0) {
            free(s);
            return NULL;
        }
        s->st.law = strcmp(word, LAWS[BILINEAR]) == 0 ? BILINEAR
                    : strcmp(word, LAWS[BOUC_WEN]) == 0 ? BOUC_WEN : -1;
        if (s->st.law < 0) {
            hpamd_logf(env, HPAMD_ERROR, NAME ": the parameter file's hysteresis must be "
                       "'bilinear' or 'bouc-wen', got '%s'", word);
            free(s);
            return NULL;
        }
    }
    if (allocate(s) != 0 || read_data(s, r, env) != 0 || consistent(s, env) != 0 ||
        (s->st.law != LINEAR && (allocate_storeys(s) != 0 || read_storeys(s, r, env) != 0))) {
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
    case HPAMD_STRUCTURE_STOREY_FORCE: return s->hy + index;
    case HPAMD_STRUCTURE_DUCTILITY: return s->hy + s->n + index;
    case HPAMD_STRUCTURE_HYSTERETIC_ENERGY: return s->hy + 2 * s->n + index;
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
    if (s->run->end_stops && s->st.law != LINEAR)
        hpamd_problem(pr, env, NAME, "end_stops are not modelled for a hysteretic building");
    else if (s->run->end_stops && s->k != 1)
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
    } else if (assemble(s, s->alpha, s->mass, coupling, s->Ac, s->Bc, s->Ec) != 0) {
        return -1;
    }
    return s->st.law == LINEAR ? 0 : storeys_plant(s, s->mass);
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
    if (s->st.law != LINEAR) memset(s->sign, 0, sizeof(double) * (RUN + 3) * (size_t)s->n);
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

/* --- Hysteretic storeys: the integrators ---------------------------------------
 * The integrators of control_design.hysteretic_response with the forces and
 * the ground held over each substep (the co-simulation's inputs):
 * bilinear_storeys (exact exponential between events, a yield or unloading
 * located by the cubic Hermite search and Newton steps on the exact flow)
 * and storey_plants.BoucWenStoreys (classical fourth-order Runge-Kutta).
 * The same operations in the same order; the flow inside a substep is the
 * exponential of the augmented matrix, where the Python takes its Taylor
 * series (equal to round-off). */

/* Storey i's drift and drift rate in the augmented (or plain) state X. */
static double drift_of(const structure *s, int i, const double *X) {
    const double *row = s->st.T + (size_t)i * s->nd;
    double d = 0.0;
    int c;
    for (c = 0; c < s->nd; ++c) d += row[c] * X[c];
    return d;
}

static double rate_of(const structure *s, int i, const double *X) {
    return drift_of(s, i, X + s->nd);
}

/* y = a x for the na x na a. */
static void mat_vec(int na, const double *a, const double *x, double *y) {
    int i, j;
    for (i = 0; i < na; ++i) {
        double v = 0.0;
        for (j = 0; j < na; ++j) v += a[i * na + j] * x[j];
        y[i] = v;
    }
}

/* The augmented system of the current set of yielding storeys into st.A: a
 * yielding storey takes its k' out of the stiffness. */
static void set_status(structure *s, const double *sign) {
    storeys *h = &s->st;
    const int n = s->n, nd = s->nd, na = h->na;
    int i, c, j;
    memcpy(h->A, h->A0, sizeof(double) * (size_t)(na * na));
    for (i = 0; i < nd; ++i)
        for (c = 0; c < nd; ++c) {
            double sum = 0.0;
            int any = 0;
            for (j = 0; j < n; ++j)
                if (sign[j] != 0.0) {
                    double term = h->minv_tt[i * n + j] * h->kpost[j] * h->T[j * nd + c];
                    sum = any ? sum + term : term;
                    any = 1;
                }
            if (any) h->A[(nd + i) * na + c] += sum;
        }
    for (j = 0; j < n; ++j) h->mask[j] = sign[j] != 0.0;
}

/* X[c] = the offsets: -k' p of an elastic storey, +-q_y of a yielding one. */
static void set_offsets(const structure *s, const double *sign, const double *plastic,
                        double *X) {
    const storeys *h = &s->st;
    int j;
    for (j = 0; j < s->n; ++j)
        X[s->nz + s->k + j] = sign[j] != 0.0 ? sign[j] * h->qy[j] : -h->kpost[j] * plastic[j];
}

/* e^{A tau} of the current set (cached for the substep), or NULL. */
static const double *status_exp(structure *s, double tau) {
    storeys *h = &s->st;
    const int na = h->na;
    double *a = h->work;
    hexp *e;
    int i;
    for (i = 0; i < h->nexp; ++i)
        if (h->exps[i].h == tau && memcmp(h->exps[i].mask, h->mask, (size_t)s->n) == 0)
            return h->exps[i].E;
    e = &h->exps[h->next_exp];
    for (i = 0; i < na * na; ++i) a[i] = h->A[i] * tau;
    if (hpamd_expm(na, a, e->E) != 0) {
        e->h = NAN;
        return NULL;
    }
    e->h = tau;
    memcpy(e->mask, h->mask, (size_t)s->n);
    h->next_exp = (h->next_exp + 1) % HCACHE;
    if (h->nexp < HCACHE) h->nexp++;
    return e->E;
}

/* Y = e^{A t} X of the current set (t at most a substep); 0 or -1. */
static int flow(structure *s, const double *X, double t, double *Y) {
    storeys *h = &s->st;
    const int na = h->na;
    double *a = h->work + na * na, *E = a + na * na;
    int i;
    if (t == 0.0) {
        memcpy(Y, X, sizeof(double) * (size_t)na);
        return 0;
    }
    for (i = 0; i < na * na; ++i) a[i] = h->A[i] * t;
    if (hpamd_expm(na, a, E) != 0) return -1;
    mat_vec(na, E, X, Y);
    return 0;
}

static double hermite(double y0, double y1, double m0, double m1, double t) {
    double t2 = t * t, t3 = t * t * t;
    return (2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + t) * m0 + (-2 * t3 + 3 * t2) * y1 +
           (t3 - t2) * m1;
}

#define GRID 32 /* the search grid: 33 points on [0, 1] */

/* First t in (0, 1] where the Hermite cubic reaches +-level (zero: goes
 * below 0), as a guess for Newton: the grid, then 30 bisections; -1: none. */
static double hermite_crossing(double y0, double y1, double m0, double m1, double level,
                               int zero) {
    double lo, hi;
    int j, it;
    for (j = 1; j <= GRID; ++j) {
        double v = hermite(y0, y1, m0, m1, (double)j / GRID);
        if (zero ? v < 0.0 : fabs(v) >= level) break;
    }
    if (j > GRID) return -1.0;
    lo = (double)(j - 1) / GRID;
    hi = (double)j / GRID;
    for (it = 0; it < 30; ++it) {
        double mid = 0.5 * (lo + hi), v = hermite(y0, y1, m0, m1, mid);
        if (zero ? v < 0.0 : fabs(v) >= level) hi = mid;
        else lo = mid;
    }
    return hi;
}

/* The storey's event function at t: (value, slope) on the exact flow from X0. */
static int event_value(structure *s, const double *X0, int i, int turned, double target,
                       const double *plastic, double t, double *value, double *slope) {
    storeys *h = &s->st;
    double *Y = h->work + 3 * h->na * h->na, *AY = Y + h->na;
    if (flow(s, X0, t, Y) != 0) return -1;
    if (!turned) {
        *value = drift_of(s, i, Y) - plastic[i] - target;
        *slope = rate_of(s, i, Y);
        return 0;
    }
    mat_vec(h->na, h->A, Y, AY);
    *value = rate_of(s, i, Y);
    *slope = rate_of(s, i, AY);
    return 0;
}

/* Newton steps on the exact flow from t0, kept in [0, tau]. */
static int newton(structure *s, const double *X0, int i, int turned, double target,
                  const double *plastic, double t0, double tau, double *out) {
    double t = fmin(fmax(t0, 0.0), tau), value, slope, t_new;
    int it, done;
    for (it = 0; it < 4; ++it) {
        if (event_value(s, X0, i, turned, target, plastic, t, &value, &slope) != 0) return -1;
        if (slope == 0.0 || !isfinite(slope)) break;
        t_new = fmin(fmax(t - value / slope, 0.0), tau);
        done = fabs(t_new - t) <= 1e-9 * tau;
        t = t_new;
        if (done) break;
    }
    *out = t;
    return 0;
}

/* The first status change within (0, tau] (X1: the state after tau with
 * none): 1 with its time and storey, 0 if none, -1 if not finite. */
static int first_event(structure *s, const double *X0, const double *X1, double tau,
                       const double *sign, const double *plastic, double *theta_out,
                       int *storey) {
    storeys *h = &s->st;
    double *AX = h->work + 5 * h->na * h->na, *AX1 = AX + h->na, best = 0.0;
    int i, j, found = 0, any_turned = 0;
    for (i = 0; i < s->n; ++i)
        if (sign[i] != 0.0 && sign[i] * rate_of(s, i, X1) < 0.0) any_turned = 1;
    if (any_turned) {
        mat_vec(h->na, h->A, X0, AX);
        mat_vec(h->na, h->A, X1, AX1);
    }
    for (i = 0; i < s->n; ++i) {
        double r0 = rate_of(s, i, X0), r1 = rate_of(s, i, X1), theta, target = 0.0, t;
        int turned = sign[i] != 0.0;
        if (!turned) {
            double e0 = drift_of(s, i, X0) - plastic[i], e1 = drift_of(s, i, X1) - plastic[i];
            int crossing = 0;
            for (j = 1; j <= GRID && !crossing; ++j)
                crossing = fabs(hermite(e0, e1, r0 * tau, r1 * tau, (double)j / GRID)) >=
                           h->dy[i];
            if (!crossing) continue;
            theta = hermite_crossing(e0, e1, r0 * tau, r1 * tau, h->dy[i], 0);
            if (theta < 0.0) continue;
            target = copysign(h->dy[i], hermite(e0, e1, r0 * tau, r1 * tau, theta));
        } else {
            const double sg = sign[i];
            if (!(sg * r1 < 0.0)) continue;
            theta = hermite_crossing(sg * r0, sg * r1, sg * rate_of(s, i, AX) * tau,
                                     sg * rate_of(s, i, AX1) * tau, 0.0, 1);
            if (theta < 0.0) theta = 1.0;
        }
        if (newton(s, X0, i, turned, target, plastic, theta * tau, tau, &t) != 0) return -1;
        if (!found || t < best) {
            best = t;
            *storey = i;
            found = 1;
        }
    }
    *theta_out = best;
    return found;
}

/* Storey i changes: yields (its plastic drift now follows the drift) or
 * unloads (the plastic drift stops where it is). */
static void switch_storey(structure *s, int i, const double *X, double *run) {
    const double d = drift_of(s, i, X);
    const int n = s->n;
    double *sign = run, *plastic = run + n, *onset = run + 4 * n, *energy = run + 5 * n;
    if (sign[i] == 0.0) {
        sign[i] = d - plastic[i] > 0 ? 1.0 : -1.0;
        onset[i] = plastic[i];
    } else {
        const double p = d - sign[i] * s->st.dy[i];
        energy[i] += s->st.qy[i] * fabs(p - onset[i]);
        plastic[i] = p;
        sign[i] = 0.0;
    }
    set_status(s, sign);
}

/* The bilinear building over one substep tau from the augmented X (forces
 * and ground in place): the fast check, then every event located. */
static int bilinear_substep(structure *s, double *X, const double h_sub, double *run) {
    double *sign = run, *plastic = run + s->n;
    storeys *h = &s->st;
    const int na = h->na, n = s->n;
    double *X1 = h->work + 4 * na * na, *Y = X1 + na;
    const double margin = fmin(0.5, 0.5 * ((h->omega * h_sub) * (h->omega * h_sub)) + 1e-9);
    const double *E;
    double tau = h_sub;
    int i, pass, flagged = 0;
    set_offsets(s, sign, plastic, X);
    if (!(E = status_exp(s, tau))) return -1;
    mat_vec(na, E, X, X1);
    /* No event possible while every elastic storey's |d - p| stays below
     * (1 - margin) d_y and no yielding storey's drift turned back. */
    for (i = 0; i < n && !flagged; ++i) {
        if (sign[i] == 0.0) {
            const double d1 = drift_of(s, i, X1), near = (1.0 - margin) * h->dy[i];
            flagged = d1 > plastic[i] + near || -d1 > near - plastic[i];
        } else {
            flagged = -sign[i] * rate_of(s, i, X1) > 0.0;
        }
    }
    if (!flagged) {
        memcpy(X, X1, sizeof(double) * (size_t)na);
        return 0;
    }
    for (pass = 0; pass < 4 * n + 8; ++pass) { /* each pass changes one storey */
        double theta;
        int storey = 0, got;
        set_offsets(s, sign, plastic, X);
        if (tau == h_sub) {
            if (!(E = status_exp(s, tau))) return -1;
            mat_vec(na, E, X, X1);
        } else if (flow(s, X, tau, X1) != 0) {
            return -1;
        }
        got = first_event(s, X, X1, tau, sign, plastic, &theta, &storey);
        if (got < 0) return -1;
        if (got == 0) {
            memcpy(X, X1, sizeof(double) * (size_t)na);
            return 0;
        }
        if (theta > 0) {
            if (flow(s, X, theta, Y) != 0) return -1;
            memcpy(X, Y, sizeof(double) * (size_t)na);
        }
        switch_storey(s, storey, X, run);
        tau -= theta;
        if (tau <= 0) {
            set_offsets(s, sign, plastic, X);
            return 0;
        }
    }
    return -2; /* more events in one substep than the storeys can make: diverged */
}

/* The Bouc-Wen building's rate at X = [z; z_storeys; work] (the forces' accelerations
 * bu and the ground g held): storey_plants.BoucWenStoreys._rate. */
static void bouc_wen_rate(const structure *s, const double *X, const double *bu, double g,
                          double *out) {
    const storeys *h = &s->st;
    const int n = s->n, nd = s->nd, nz = s->nz;
    const double n_exp = h->shape[0], beta = h->shape[1], gamma = h->shape[2];
    double soft[MAX_DOF], d[MAX_DOF], dv[MAX_DOF];
    int i, j;
    for (j = 0; j < n; ++j) {
        d[j] = drift_of(s, j, X);
        dv[j] = rate_of(s, j, X);
        soft[j] = d[j] - h->dy[j] * X[nz + j];
    }
    for (i = 0; i < nd; ++i) {
        double a = 0.0, c = 0.0;
        out[i] = X[nd + i];
        for (j = 0; j < nz; ++j) a += s->Ac[(nd + i) * nz + j] * X[j];
        for (j = 0; j < n; ++j) c += (h->minv_tt[i * n + j] * h->kpost[j]) * soft[j];
        out[nd + i] = a + bu[i] - g + c;
    }
    for (j = 0; j < n; ++j) {
        const double z = X[nz + j], az = fabs(z);
        out[nz + j] = (dv[j] - beta * fabs(dv[j]) * pow(az, n_exp - 1) * z -
                       gamma * dv[j] * pow(az, n_exp)) / h->dy[j];
        out[nz + n + j] = h->qy[j] * z * dv[j]; /* the storey's hysteretic work */
    }
}

/* One classical fourth-order Runge-Kutta substep of the Bouc-Wen building. */
static void bouc_wen_substep(structure *s, double *X, double tau, const double *u, double g) {
    const int size = s->nz + 2 * s->n, nd = s->nd, k = s->k;
    double *w = s->st.work + 6 * s->st.na * s->st.na, *k1 = w, *k2 = w + size,
           *k3 = w + 2 * size, *k4 = w + 3 * size, *Xs = w + 4 * size, bu[MAX_DOF];
    const double half = 0.5 * tau;
    int i, j;
    for (i = 0; i < nd; ++i) {
        double a = 0.0;
        for (j = 0; j < k; ++j) a += s->Bc[(nd + i) * k + j] * u[j];
        bu[i] = a;
    }
    bouc_wen_rate(s, X, bu, g, k1);
    for (i = 0; i < size; ++i) Xs[i] = X[i] + half * k1[i];
    bouc_wen_rate(s, Xs, bu, g, k2);
    for (i = 0; i < size; ++i) Xs[i] = X[i] + half * k2[i];
    bouc_wen_rate(s, Xs, bu, g, k3);
    for (i = 0; i < size; ++i) Xs[i] = X[i] + tau * k3[i];
    bouc_wen_rate(s, Xs, bu, g, k4);
    for (i = 0; i < size; ++i) X[i] = X[i] + (tau / 6.0) * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
}

/* Storey forces (N, roof's storey first) at the state z. */
static void storey_outputs(const structure *s, const double *z, const double *sign,
                           const double *plastic, const double *zeta, double *force) {
    const storeys *h = &s->st;
    const int n = s->n;
    int j;
    for (j = 0; j < n; ++j) {
        const double d = drift_of(s, j, z);
        const double zj = h->law == BOUC_WEN ? zeta[j]
                          : (sign[j] != 0.0 ? sign[j] : (d - plastic[j]) / h->dy[j]);
        force[n - 1 - j] = h->ratio[j] * h->k[j] * d + h->qy[j] * zj;
    }
}

/* The hysteretic building over the step h (forces and ground held): the
 * substeps into zn, the storeys' run state into sign, plastic, zeta.
 * HPAMD_OK or HPAMD_ERROR with a message. */
static int storeys_step(structure *s, double t, double h, double *zn, double *run,
                        const hpamd_env *env) {
    storeys *hs = &s->st;
    const int nz = s->nz, k = s->k, n = s->n;
    const int nsub = h <= s->b_step * (1.0 + HPAMD_TIME_RTOL)
                         ? 1 : (int)ceil(h / s->b_step - HPAMD_TIME_RTOL);
    const double tau = nsub == 1 ? h : h / nsub;
    double *X = hs->work + 7 * hs->na * hs->na, *zeta = run + 2 * n;
    int j, status = 0;
    memcpy(X, s->z, sizeof(double) * (size_t)nz);
    if (hs->law == BILINEAR) {
        for (j = 0; j < k; ++j) X[nz + j] = s->in[j];
        X[nz + k + n] = s->in[k];
        set_status(s, run);
        for (j = 0; j < nsub && status == 0; ++j) status = bilinear_substep(s, X, tau, run);
    } else {
        memcpy(X + nz, zeta, sizeof(double) * (size_t)n);
        memcpy(X + nz + n, run + 5 * n, sizeof(double) * (size_t)n);
        for (j = 0; j < nsub; ++j) bouc_wen_substep(s, X, tau, s->in, s->in[k]);
        memcpy(zeta, X + nz, sizeof(double) * (size_t)n);
        memcpy(run + 5 * n, X + nz + n, sizeof(double) * (size_t)n);
    }
    if (status != 0) {
        hpamd_logf(env, HPAMD_ERROR, NAME ": the hysteretic response diverged in the step "
                   "from t = %.17g s (%s); step refused", t, status == -2
                   ? "more yield events in one substep than the storeys can make"
                   : "an exponential that is not finite");
        return HPAMD_ERROR;
    }
    memcpy(zn, X, sizeof(double) * (size_t)nz);
    for (j = 0; j < n; ++j) {
        const double mu = fabs(drift_of(s, j, zn)) / hs->dy[j];
        if (!isfinite(mu) || !isfinite(zeta[j]) || mu > DIVERGED_DUCTILITY) {
            hpamd_logf(env, HPAMD_ERROR, NAME ": the hysteretic response diverged: storey %d "
                       "(1 = ground storey) reached a ductility of %.3g at t = %.17g s (over "
                       "%g); step refused", j + 1, mu, t + h, DIVERGED_DUCTILITY);
            return HPAMD_ERROR;
        }
    }
    return HPAMD_OK;
}

/* The outputs at the state zn after the step from t: the output map, and
 * each absolute acceleration with the step's inputs (the end stop's force
 * `stop` on the first AMD; a hysteretic building's storey forces' departure
 * from the initial stiffness, storey 1 first, or NULL). */
static int outputs(const structure *s, const double *zn, double stop, const double *departure,
                   double t, double *y, const hpamd_env *env) {
    const int nz = s->nz, k = s->k;
    const double w = s->in[k];
    int i, j;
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
        if (departure) {
            double c = 0.0;
            for (j = 0; j < s->n; ++j) c += departure[j] * s->st.minv_tt[(v - s->nd) * s->n + j];
            y[i] -= c;
        }
        if (!isfinite(y[i])) {
            hpamd_logf(env, HPAMD_ERROR, NAME ": roof_absolute_acceleration is not finite after "
                       "the step from t = %.17g s; step refused", t);
            return HPAMD_ERROR;
        }
    }
    return HPAMD_OK;
}

/* A hysteretic building's step (time and inputs checked): nothing changes
 * unless it succeeds. */
static int hysteretic_step(structure *s, double t, double h, const hpamd_env *env) {
    const int n = s->n;
    const storeys *st = &s->st;
    double zn[2 * MAX_DOF], y[4 * MAX_AMDS + 2 + 2 * MAX_DOF], run[RUN * MAX_DOF],
        dep[MAX_DOF] = {0.0}, force[MAX_DOF], energy[MAX_DOF];
    double *sign = run, *plastic = run + n, *zeta = run + 2 * n, *peak = run + 3 * n;
    int j;
    memcpy(run, s->sign, sizeof(double) * RUN * (size_t)n);
    if (storeys_step(s, t, h, zn, run, env) != HPAMD_OK) return HPAMD_ERROR;
    storey_outputs(s, zn, sign, plastic, zeta, force);
    for (j = 0; j < n; ++j) {
        const double d = drift_of(s, j, zn);
        dep[j] = force[n - 1 - j] - d * st->k[j];
        peak[j] = fmax(peak[j], fabs(d));
        /* The energy dissipated so far: bilinear, the yielding under way closed
         * where it stands; Bouc-Wen, the work less the recoverable part. */
        if (st->law == BILINEAR)
            energy[j] = run[5 * n + j] + (sign[j] != 0.0 ? st->qy[j] * fabs(
                (d - sign[j] * st->dy[j]) - run[4 * n + j]) : 0.0);
        else
            energy[j] = run[5 * n + j] -
                        0.5 * st->kpost[j] * ((st->dy[j] * zeta[j]) * (st->dy[j] * zeta[j]));
    }
    if (outputs(s, zn, 0.0, dep, t, y, env) != HPAMD_OK) return HPAMD_ERROR;
    memcpy(s->sign, run, sizeof(double) * RUN * (size_t)n);
    for (j = 0; j < n; ++j) {
        s->hy[j] = force[j];
        s->hy[n + j] = peak[n - 1 - j] / st->dy[n - 1 - j];
        s->hy[2 * n + j] = energy[n - 1 - j];
    }
    memcpy(s->z, zn, sizeof(double) * (size_t)s->nz);
    memcpy(s->y, y, sizeof(double) * (size_t)s->ny);
    s->run->time = t + h;
    return HPAMD_OK;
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
    if (s->st.law != LINEAR) return hysteretic_step(s, t, h, env);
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
    if (outputs(s, zn, stop, NULL, t, y, env) != HPAMD_OK) return HPAMD_ERROR;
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
    if (!bad && s->st.law != LINEAR) {
        /* The storeys: a sign of yielding -1, 0 or 1 (0 for Bouc-Wen), the rest finite. */
        const double *sign = d + (s->sign - s->block);
        bad = !all_finite((RUN + 3) * s->n, sign);
        for (j = 0; j < s->n && !bad; ++j)
            bad = !(sign[j] == 0.0 || (s->st.law == BILINEAR && fabs(sign[j]) == 1.0));
    }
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
    s->st.nexp = s->st.next_exp = 0;
    return HPAMD_OK;
}

const hpamd_model_ops hpamd_structure_ops = {
    NAME, 0x53545233u /* "STR3" */, &hpamd_structure_layout, load, free_model, dims, real,
    boolean, string, tunable_problem, check, initialize, do_step, state, check_state,
    restored};
