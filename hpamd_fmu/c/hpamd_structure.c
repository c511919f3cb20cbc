/*
 * HPAMDStructure core: the five-storey frame with the HP-AMD, both inputs
 * held over each communication step and advanced by the exact zero-order
 * hold for that step, with the actuator's optional end stops.  The same
 * operations as hpamd_fmu/structure.py and control_design.multirate.
 *
 * The resource file carries the frame's matrices, the build's plant
 * (A_c, B_c, E_c for the build's alpha, mass, coupling) and its hold over the
 * build's step; another step (or plant) is discretised here, by the
 * exponential of the augmented matrix, and kept in a cache of CACHE entries
 * (round robin), so that a run with varying steps costs bounded memory.
 *
 * Value references: 0 actuator_force, 1 ground_acceleration, 2..12 the
 * outputs (OUTPUTS order of structure.py), 13 alpha, 14 mass, 15 coupling
 * (String), 16 end_stops (Boolean), 17 stroke_limit.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "hpamd_core.h"

#define NAME "HPAMDStructure"
#define NS 5
#define NDOF (NS + 1)
#define NZ (2 * NDOF)
#define NY 11
#define CACHE 8
#define VR_ALPHA 13
#define VR_MASS 14
#define VR_COUPLING 15
#define VR_END_STOPS 16
#define VR_STROKE 17

/* State indices: x_a 0, x_5..x_1 1..5, v_a 6, v_5 7. */
enum { XA = 0, X5 = 1, VA = NDOF, V5 = NDOF + 1 };

static const char *const COUPLINGS[2] = {"paper", "momentum"};

typedef struct {
    double h;
    double A[NZ * NZ];
    double B[NZ * 2]; /* columns: actuator_force, ground_acceleration */
} zoh;

typedef struct {
    double in[2];
    double y[NY];
    double alpha, mass, stroke_limit;
    int32_t coupling; /* index in COUPLINGS, -1: an unknown string was set */
    int32_t end_stops;
    char coupling_text[32];
    /* from the resource file */
    double Ms[NS * NS], Cs[NS * NS], Ks[NS * NS], amd_damping, amd_stiffness;
    double b_alpha, b_mass;
    int32_t b_coupling;
    double b_Ac[NZ * NZ], b_Bc[NZ], b_Ec[NZ], b_step;
    zoh b_zoh; /* the build's plant over the build's step */
    /* run */
    int32_t initialized, build_plant, ncache, next_slot;
    double t0, time;
    double z[NZ];
    double Ac[NZ * NZ], Bc[NZ], Ec[NZ];
    zoh cache[CACHE];
} structure;

static int coupling_index(const char *s) {
    int i;
    for (i = 0; i < 2; ++i)
        if (strcmp(s, COUPLINGS[i]) == 0) return i;
    return -1;
}

static int load(void *mv, const char *dir, const hpamd_logger *lg) {
    structure *s = (structure *)mv;
    hpamd_resource *r = hpamd_resource_open(dir, lg);
    char word[32];
    double v[3], flag, dims;
    int bad = 0, i;
    memset(s, 0, sizeof *s);
    if (!r) return HPAMD_ERROR;
    if (hpamd_resource_word(r, "model", word, sizeof word) != 0 || strcmp(word, NAME) != 0) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": the parameter file is not this model's");
        bad = 1;
    }
    bad = bad || hpamd_resource_reals(r, "storeys", 1, &dims) != 0;
    if (!bad && dims != NS) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": this FMU models %d storeys, the parameter file "
                   "has %g", NS, dims);
        bad = 1;
    }
    bad = bad || hpamd_resource_reals(r, "alpha", 1, &v[0]) != 0 ||
          hpamd_resource_reals(r, "mass", 1, &v[1]) != 0 ||
          hpamd_resource_reals(r, "stroke_limit", 1, &v[2]) != 0 ||
          hpamd_resource_reals(r, "end_stops", 1, &flag) != 0 ||
          hpamd_resource_word(r, "coupling", word, sizeof word) != 0 ||
          hpamd_resource_reals(r, "Ms", NS * NS, s->Ms) != 0 ||
          hpamd_resource_reals(r, "Cs", NS * NS, s->Cs) != 0 ||
          hpamd_resource_reals(r, "Ks", NS * NS, s->Ks) != 0 ||
          hpamd_resource_reals(r, "amd_damping", 1, &s->amd_damping) != 0 ||
          hpamd_resource_reals(r, "amd_stiffness", 1, &s->amd_stiffness) != 0 ||
          hpamd_resource_reals(r, "Ac", NZ * NZ, s->b_Ac) != 0 ||
          hpamd_resource_reals(r, "Bc", NZ, s->b_Bc) != 0 ||
          hpamd_resource_reals(r, "Ec", NZ, s->b_Ec) != 0 ||
          hpamd_resource_reals(r, "step", 1, &s->b_step) != 0 ||
          hpamd_resource_reals(r, "Ad", NZ * NZ, s->b_zoh.A) != 0 ||
          hpamd_resource_reals(r, "BEd", NZ * 2, s->b_zoh.B) != 0;
    hpamd_resource_close(r);
    if (bad) return HPAMD_ERROR;
    s->alpha = s->b_alpha = v[0];
    s->mass = s->b_mass = v[1];
    s->stroke_limit = v[2];
    s->end_stops = flag != 0.0;
    s->coupling = s->b_coupling = coupling_index(word);
    snprintf(s->coupling_text, sizeof s->coupling_text, "%s", word);
    s->b_zoh.h = s->b_step;
    for (i = 0; i < NZ * NZ; ++i)
        if (!isfinite(s->b_Ac[i]) || !isfinite(s->b_zoh.A[i])) bad = 1;
    if (bad || s->b_coupling < 0) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": the parameter file's plant is not valid");
        return HPAMD_ERROR;
    }
    return HPAMD_OK;
}

static int vr_type(unsigned vr) {
    if (vr <= VR_MASS || vr == VR_STROKE) return HPAMD_REAL;
    if (vr == VR_COUPLING) return HPAMD_STRING;
    if (vr == VR_END_STOPS) return HPAMD_BOOLEAN;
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
    if (vr < 2) *v = s->in[vr];
    else if (vr < 2 + NY) *v = s->y[vr - 2];
    else if (vr == VR_ALPHA) *v = s->alpha;
    else if (vr == VR_MASS) *v = s->mass;
    else if (vr == VR_STROKE) *v = s->stroke_limit;
    else return unknown(lg, vr, "Real");
    return HPAMD_OK;
}

static int set_real(void *mv, unsigned vr, double v, int phase, const hpamd_logger *lg) {
    structure *s = (structure *)mv;
    double *target;
    const char *name;
    if (vr < 2) {
        s->in[vr] = v;
        return HPAMD_OK;
    }
    if (vr < 2 + NY) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": value reference %u is an output and cannot be "
                   "set", vr);
        return HPAMD_ERROR;
    }
    if (vr == VR_ALPHA) { target = &s->alpha; name = "alpha"; }
    else if (vr == VR_MASS) { target = &s->mass; name = "mass"; }
    else if (vr == VR_STROKE) { target = &s->stroke_limit; name = "stroke_limit"; }
    else return unknown(lg, vr, "Real");
    if (phase == HPAMD_PHASE_STEP) return fixed_after_init(lg, name);
    *target = v;
    return HPAMD_OK;
}

static int get_boolean(const void *mv, unsigned vr, int *v, const hpamd_logger *lg) {
    if (vr != VR_END_STOPS) return unknown(lg, vr, "Boolean");
    *v = ((const structure *)mv)->end_stops;
    return HPAMD_OK;
}

static int set_boolean(void *mv, unsigned vr, int v, int phase, const hpamd_logger *lg) {
    if (vr != VR_END_STOPS) return unknown(lg, vr, "Boolean");
    if (phase == HPAMD_PHASE_STEP) return fixed_after_init(lg, "end_stops");
    ((structure *)mv)->end_stops = v != 0;
    return HPAMD_OK;
}

static int get_string(const void *mv, unsigned vr, const char **v, const hpamd_logger *lg) {
    if (vr != VR_COUPLING) return unknown(lg, vr, "String");
    *v = ((const structure *)mv)->coupling_text;
    return HPAMD_OK;
}

static int set_string(void *mv, unsigned vr, const char *v, int phase,
                      const hpamd_logger *lg) {
    structure *s = (structure *)mv;
    if (vr != VR_COUPLING) return unknown(lg, vr, "String");
    if (phase == HPAMD_PHASE_STEP) return fixed_after_init(lg, "coupling");
    if (!v) v = "";
    s->coupling = strlen(v) < sizeof s->coupling_text ? coupling_index(v) : -1;
    snprintf(s->coupling_text, sizeof s->coupling_text, "%s", v);
    return HPAMD_OK; /* an unknown value is refused at initialisation */
}

/* Eq. (2) for the current alpha, mass, coupling (as control_design.model). */
static int assemble(structure *s) {
    double M[NDOF * NDOF], R[NDOF * (2 * NDOF + 2)];
    const int nr = 2 * NDOF + 2; /* right-hand sides: K, C, B, E */
    int i, j;
    memset(M, 0, sizeof M);
    memset(R, 0, sizeof R);
    M[0] = s->mass;
    for (i = 0; i < NS; ++i)
        for (j = 0; j < NS; ++j) M[(i + 1) * NDOF + j + 1] = s->Ms[i * NS + j];
    for (i = 0; i < NDOF; ++i)
        for (j = 0; j < NDOF; ++j) {
            double k = 0.0, c = 0.0;
            if (i > 0 && j > 0) {
                k = s->Ks[(i - 1) * NS + j - 1];
                c = s->Cs[(i - 1) * NS + j - 1];
            }
            /* The device between the mass block (0) and the roof (1). */
            if ((i == 0 && j == 0) || (i == 1 && j == 1)) {
                k += s->amd_stiffness;
                c += s->amd_damping;
            } else if ((i == 0 && j == 1) || (i == 1 && j == 0)) {
                k -= s->amd_stiffness;
                c -= s->amd_damping;
            }
            R[i * nr + j] = k;
            R[i * nr + NDOF + j] = c;
        }
    R[0 * nr + 2 * NDOF] = -1.0 / s->alpha;
    R[1 * nr + 2 * NDOF] = s->coupling == 0 ? 1.0 : 1.0 / s->alpha;
    for (i = 0; i < NDOF; ++i) {
        double e = 0.0;
        for (j = 0; j < NDOF; ++j) e -= M[i * NDOF + j];
        R[i * nr + 2 * NDOF + 1] = e;
    }
    if (hpamd_solve(NDOF, M, nr, R) != 0) return -1;
    memset(s->Ac, 0, sizeof s->Ac);
    memset(s->Bc, 0, sizeof s->Bc);
    memset(s->Ec, 0, sizeof s->Ec);
    for (i = 0; i < NDOF; ++i) {
        s->Ac[i * NZ + NDOF + i] = 1.0;
        for (j = 0; j < NDOF; ++j) {
            s->Ac[(NDOF + i) * NZ + j] = -R[i * nr + j];
            s->Ac[(NDOF + i) * NZ + NDOF + j] = -R[i * nr + NDOF + j];
        }
        s->Bc[NDOF + i] = R[i * nr + 2 * NDOF];
        s->Ec[NDOF + i] = R[i * nr + 2 * NDOF + 1];
    }
    for (i = 0; i < NZ * NZ; ++i)
        if (!isfinite(s->Ac[i])) return -1;
    return 0;
}

static int initialize(void *mv, double start_time, const hpamd_logger *lg) {
    structure *s = (structure *)mv;
    hpamd_problems pr;
    memset(&pr, 0, sizeof pr);
    if (!isfinite(start_time))
        hpamd_problem(&pr, lg, NAME, "start time must be finite, got %g", start_time);
    if (!(isfinite(s->alpha) && s->alpha > 0))
        hpamd_problem(&pr, lg, NAME, "alpha must be positive and finite, got %g", s->alpha);
    if (!(isfinite(s->mass) && s->mass > 0))
        hpamd_problem(&pr, lg, NAME, "mass must be positive and finite, got %g", s->mass);
    if (s->coupling < 0)
        hpamd_problem(&pr, lg, NAME, "coupling must be 'paper' or 'momentum', got '%s'",
                      s->coupling_text);
    if (s->end_stops && !(isfinite(s->stroke_limit) && s->stroke_limit > 0))
        hpamd_problem(&pr, lg, NAME, "stroke_limit must be positive and finite, got %g",
                      s->stroke_limit);
    if (pr.count == 0) {
        s->build_plant = s->alpha == s->b_alpha && s->mass == s->b_mass &&
                         s->coupling == s->b_coupling;
        if (s->build_plant) {
            memcpy(s->Ac, s->b_Ac, sizeof s->Ac);
            memcpy(s->Bc, s->b_Bc, sizeof s->Bc);
            memcpy(s->Ec, s->b_Ec, sizeof s->Ec);
        } else if (assemble(s) != 0) {
            hpamd_problem(&pr, lg, NAME, "the plant for alpha = %g, mass = %g is singular or "
                          "not finite", s->alpha, s->mass);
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
    enum { NA = NZ + 2 };
    double aug[NA * NA], F[NA * NA];
    zoh *e;
    int i, j;
    if (s->build_plant && h == s->b_step) return &s->b_zoh;
    for (i = 0; i < s->ncache; ++i)
        if (s->cache[i].h == h) return &s->cache[i];
    memset(aug, 0, sizeof aug);
    for (i = 0; i < NZ; ++i) {
        for (j = 0; j < NZ; ++j) aug[i * NA + j] = s->Ac[i * NZ + j] * h;
        aug[i * NA + NZ] = s->Bc[i] * h;
        aug[i * NA + NZ + 1] = s->Ec[i] * h;
    }
    if (hpamd_expm(NA, aug, F) != 0) return NULL;
    e = &s->cache[s->next_slot];
    s->next_slot = (s->next_slot + 1) % CACHE;
    if (s->ncache < CACHE) s->ncache++;
    e->h = h;
    for (i = 0; i < NZ; ++i) {
        for (j = 0; j < NZ; ++j) e->A[i * NZ + j] = F[i * NA + j];
        e->B[i * 2] = F[i * NA + NZ];
        e->B[i * 2 + 1] = F[i * NA + NZ + 1];
    }
    return e;
}

static int do_step(void *mv, double t, double h, const hpamd_logger *lg) {
    structure *s = (structure *)mv;
    double zn[NZ], u = s->in[0], w = s->in[1], stop = 0.0, acc;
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
    if (!isfinite(u) || !isfinite(w)) {
        char b[32];
        hpamd_logf(lg, HPAMD_ERROR, NAME ": non-finite input at t = %s s (actuator_force = "
                   "%g, ground_acceleration = %g); step refused", hpamd_num(b, t), u, w);
        return HPAMD_ERROR;
    }
    d = discrete(s, h);
    if (!d) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": the hold over h = %g s is not finite; step "
                   "refused", h);
        return HPAMD_ERROR;
    }
    /* z' = A z + B u + E w, in the order of control_design.multirate. */
    for (i = 0; i < NZ; ++i) {
        double a = 0.0;
        for (j = 0; j < NZ; ++j) a += d->A[i * NZ + j] * s->z[j];
        zn[i] = (a + d->B[i * 2] * u) + d->B[i * 2 + 1] * w;
    }
    if (s->end_stops) {
        /* The end stop of control_design.limits at each step: the stop force
         * f over the step puts the piston at the stop, a plastic impact J at
         * the end zeroes the stroke velocity. */
        double st = zn[XA] - zn[X5], lim = s->alpha * s->stroke_limit;
        if (fabs(st) > lim) {
            double f = (copysign(lim, st) - st) / (d->B[XA * 2] - d->B[X5 * 2]), J;
            for (i = 0; i < NZ; ++i) zn[i] += d->B[i * 2] * f;
            J = -(zn[VA] - zn[V5]) / (s->Bc[VA] - s->Bc[V5]);
            for (i = 0; i < NZ; ++i) zn[i] += s->Bc[i] * J;
            stop = f + J / h;
        }
    }
    acc = 0.0;
    for (j = 0; j < NZ; ++j) acc += zn[j] * s->Ac[V5 * NZ + j];
    acc = acc + s->Bc[V5] * (u + stop) + (s->Ec[V5] + 1.0) * w;
    for (i = 0; i < NZ; ++i)
        if (!isfinite(zn[i])) {
            hpamd_logf(lg, HPAMD_ERROR, NAME ": the state is not finite after the step from "
                       "t = %.17g s (inputs too large); step refused", t);
            return HPAMD_ERROR;
        }
    if (!isfinite(acc)) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": roof_absolute_acceleration is not finite after "
                   "the step from t = %.17g s; step refused", t);
        return HPAMD_ERROR;
    }
    memcpy(s->z, zn, sizeof zn);
    s->y[0] = zn[V5];
    s->y[1] = zn[VA];
    s->y[2] = zn[X5];
    s->y[3] = acc;
    s->y[4] = zn[XA];
    s->y[5] = zn[XA] - zn[X5];
    for (i = NS; i >= 1; --i) /* drift_5 .. drift_1; storey i at state NDOF - i */
        s->y[6 + NS - i] = i == 1 ? zn[NDOF - 1] : zn[NDOF - i] - zn[NDOF - i + 1];
    s->time = t + h;
    return HPAMD_OK;
}

static int check_state(const void *mv, const hpamd_logger *lg) {
    const structure *s = (const structure *)mv;
    if ((s->initialized != 0 && s->initialized != 1) || s->ncache < 0 || s->ncache > CACHE ||
        s->next_slot < 0 || s->next_slot >= CACHE || s->coupling < -1 || s->coupling > 1 ||
        s->b_coupling < 0 || s->b_coupling > 1 || !isfinite(s->time) ||
        memchr(s->coupling_text, '\0', sizeof s->coupling_text) == NULL) {
        hpamd_logf(lg, HPAMD_ERROR, NAME ": serialized state is inconsistent");
        return HPAMD_ERROR;
    }
    return HPAMD_OK;
}

const hpamd_model_ops hpamd_structure_ops = {
    NAME, 0x53545231u /* "STR1" */, sizeof(structure), load, vr_type, get_real, set_real,
    get_boolean, set_boolean, get_string, set_string, initialize, do_step, check_state};
