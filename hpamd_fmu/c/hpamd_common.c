/*
 * HP-AMD FMU core, shared parts: messages, serialised states, the matrix
 * exponential and linear solve, the resource file.
 *
 * Written by hand because the FMUs may use libc and libm only (no BLAS or
 * LAPACK in an arbitrary host); the algorithms are the textbook ones and the
 * tests compare them with scipy.
 */
#include "hpamd_core.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void hpamd_logf(const hpamd_logger *lg, int status, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    if (!lg || !lg->log) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    lg->log(lg->env, status, buf);
}

const char *hpamd_num(char *buf, double v) {
    int digits;
    for (digits = 1; digits <= 17; ++digits) {
        snprintf(buf, 32, "%.*g", digits, v);
        if (strtod(buf, NULL) == v || v != v) break;
    }
    return buf;
}

void hpamd_problem(hpamd_problems *p, const hpamd_logger *lg, const char *model,
                   const char *fmt, ...) {
    char buf[512];
    size_t used = strlen(p->text);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    hpamd_logf(lg, HPAMD_ERROR, "%s: %s", model, buf);
    if (used < sizeof p->text - 1)
        snprintf(p->text + used, sizeof p->text - used, "%s%s", p->count ? "; " : "", buf);
    p->count++;
}

int hpamd_refuse(const hpamd_problems *p, const hpamd_logger *lg, const char *model) {
    if (p->count == 0) return HPAMD_OK;
    hpamd_logf(lg, HPAMD_ERROR, "%s: refused at initialisation: %s", model, p->text);
    return HPAMD_ERROR;
}

/* --- serialised states ---------------------------------------------------- */
static const unsigned char MAGIC[8] = {'H', 'P', 'A', 'M', 'D', 'F', 'M', 'U'};
#define STATE_FORMAT 1u
#define ENDIAN_MARK 0x01020304u
#define HEADER_SIZE (8 + 4 * 4)

static uint64_t fnv1a(const unsigned char *p, size_t n) {
    uint64_t h = 1469598103934665603ull;
    size_t i;
    for (i = 0; i < n; ++i) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}

size_t hpamd_serialized_size(const hpamd_model_ops *ops) {
    return HEADER_SIZE + ops->size + sizeof(uint64_t);
}

void hpamd_serialize(const hpamd_model_ops *ops, const void *m, unsigned char *out) {
    uint32_t head[4];
    uint64_t sum;
    head[0] = STATE_FORMAT;
    head[1] = ops->id;
    head[2] = ENDIAN_MARK;
    head[3] = (uint32_t)ops->size;
    memcpy(out, MAGIC, 8);
    memcpy(out + 8, head, sizeof head);
    memcpy(out + HEADER_SIZE, m, ops->size);
    sum = fnv1a(out, HEADER_SIZE + ops->size);
    memcpy(out + HEADER_SIZE + ops->size, &sum, sizeof sum);
}

int hpamd_deserialize(const hpamd_model_ops *ops, const unsigned char *bytes, size_t size,
                      void *m, const hpamd_logger *lg) {
    uint32_t head[4];
    uint64_t sum;
    void *tmp;
    int status;
    if (!bytes) {
        hpamd_logf(lg, HPAMD_ERROR, "%s: serialized state is a null pointer", ops->name);
        return HPAMD_ERROR;
    }
    if (size < HEADER_SIZE || memcmp(bytes, MAGIC, 8) != 0) {
        hpamd_logf(lg, HPAMD_ERROR, "%s: serialized state of %lu bytes is not an HP-AMD FMU "
                   "state (no HPAMDFMU header)", ops->name, (unsigned long)size);
        return HPAMD_ERROR;
    }
    memcpy(head, bytes + 8, sizeof head);
    if (head[0] != STATE_FORMAT || head[2] != ENDIAN_MARK) {
        hpamd_logf(lg, HPAMD_ERROR, "%s: serialized state has format %lu or byte order "
                   "0x%08lx, this FMU reads format %u written on this platform", ops->name,
                   (unsigned long)head[0], (unsigned long)head[2], STATE_FORMAT);
        return HPAMD_ERROR;
    }
    if (head[1] != ops->id || head[3] != ops->size) {
        hpamd_logf(lg, HPAMD_ERROR, "%s: serialized state belongs to another model or build "
                   "(model tag %lu, %lu bytes of data; expected %lu, %lu)", ops->name,
                   (unsigned long)head[1], (unsigned long)head[3], (unsigned long)ops->id,
                   (unsigned long)ops->size);
        return HPAMD_ERROR;
    }
    if (size != hpamd_serialized_size(ops)) {
        hpamd_logf(lg, HPAMD_ERROR, "%s: serialized state has %lu bytes, expected %lu "
                   "(truncated or padded)", ops->name, (unsigned long)size,
                   (unsigned long)hpamd_serialized_size(ops));
        return HPAMD_ERROR;
    }
    memcpy(&sum, bytes + HEADER_SIZE + ops->size, sizeof sum);
    if (sum != fnv1a(bytes, HEADER_SIZE + ops->size)) {
        hpamd_logf(lg, HPAMD_ERROR, "%s: serialized state is corrupt (checksum mismatch)",
                   ops->name);
        return HPAMD_ERROR;
    }
    tmp = malloc(ops->size);
    if (!tmp) {
        hpamd_logf(lg, HPAMD_ERROR, "%s: out of memory", ops->name);
        return HPAMD_ERROR;
    }
    memcpy(tmp, bytes + HEADER_SIZE, ops->size);
    status = ops->check_state(tmp, lg);
    if (status == HPAMD_OK) memcpy(m, tmp, ops->size);
    free(tmp);
    return status;
}

/* --- linear algebra ------------------------------------------------------- */
int hpamd_solve(int n, double *a, int nrhs, double *b) {
    int i, j, k, p;
    for (k = 0; k < n; ++k) {
        double best = fabs(a[k * n + k]);
        p = k;
        for (i = k + 1; i < n; ++i)
            if (fabs(a[i * n + k]) > best) {
                best = fabs(a[i * n + k]);
                p = i;
            }
        if (!(best > 0.0)) return -1;
        if (p != k) {
            for (j = 0; j < n; ++j) {
                double t = a[k * n + j];
                a[k * n + j] = a[p * n + j];
                a[p * n + j] = t;
            }
            for (j = 0; j < nrhs; ++j) {
                double t = b[k * nrhs + j];
                b[k * nrhs + j] = b[p * nrhs + j];
                b[p * nrhs + j] = t;
            }
        }
        for (i = k + 1; i < n; ++i) {
            double f = a[i * n + k] / a[k * n + k];
            if (f == 0.0) continue;
            for (j = k; j < n; ++j) a[i * n + j] -= f * a[k * n + j];
            for (j = 0; j < nrhs; ++j) b[i * nrhs + j] -= f * b[k * nrhs + j];
        }
    }
    for (k = n - 1; k >= 0; --k)
        for (j = 0; j < nrhs; ++j) {
            double s = b[k * nrhs + j];
            for (i = k + 1; i < n; ++i) s -= a[k * n + i] * b[i * nrhs + j];
            b[k * nrhs + j] = s / a[k * n + k];
        }
    return 0;
}

static void matmul(int n, const double *x, const double *y, double *out) {
    int i, j, k;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) {
            double s = 0.0;
            for (k = 0; k < n; ++k) s += x[i * n + k] * y[k * n + j];
            out[i * n + j] = s;
        }
}

/* Padé(13) coefficients and the 1-norm bound θ13 of Higham (2005). */
static const double PADE13[14] = {
    64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
    129060195264000.0,   10559470521600.0,    670442572800.0,     33522128640.0,
    1323241920.0,        40840800.0,          960960.0,           16380.0,
    182.0,               1.0};
#define THETA13 5.371920351148152

static int expm_work(int n, const double *a, double *out, double *A, double *A2, double *A4,
                     double *A6, double *T, double *T2, double *U, double *V,
                     const double *b, double *norm_, double *scale_, int *s_);

int hpamd_expm(int n, const double *a, double *out) {
    double *work, *A, *A2, *A4, *A6, *T, *T2, *U, *V;
    const double *b = PADE13;
    double norm = 0.0, scale = 1.0;
    int s = 0, nn = n * n, status;
    if (n < 1 || n > HPAMD_MAX_DIM) return -1;
    work = (double *)malloc(sizeof(double) * 8 * (size_t)nn);
    if (!work) return -1;
    A = work; A2 = A + nn; A4 = A2 + nn; A6 = A4 + nn;
    T = A6 + nn; T2 = T + nn; U = T2 + nn; V = U + nn;
    status = expm_work(n, a, out, A, A2, A4, A6, T, T2, U, V, b, &norm, &scale, &s);
    free(work);
    return status;
}

static int expm_work(int n, const double *a, double *out, double *A, double *A2, double *A4,
                     double *A6, double *T, double *T2, double *U, double *V,
                     const double *b, double *norm_, double *scale_, int *s_) {
    double norm = *norm_, scale = *scale_;
    int i, j, s = *s_, nn = n * n;
    for (j = 0; j < n; ++j) {
        double col = 0.0;
        for (i = 0; i < n; ++i) col += fabs(a[i * n + j]);
        if (!(col <= norm)) norm = col; /* also catches NaN */
    }
    if (!isfinite(norm)) return -1;
    if (norm > THETA13) s = (int)ceil(log2(norm / THETA13));
    if (s < 0) s = 0;
    if (s > 1000) return -1;
    scale = ldexp(1.0, -s);
    for (i = 0; i < nn; ++i) A[i] = a[i] * scale;
    matmul(n, A, A, A2);
    matmul(n, A2, A2, A4);
    matmul(n, A4, A2, A6);
    /* U = A (A6 (b13 A6 + b11 A4 + b9 A2) + b7 A6 + b5 A4 + b3 A2 + b1 I) */
    for (i = 0; i < nn; ++i) T[i] = b[13] * A6[i] + b[11] * A4[i] + b[9] * A2[i];
    matmul(n, A6, T, T2);
    for (i = 0; i < nn; ++i) T2[i] += b[7] * A6[i] + b[5] * A4[i] + b[3] * A2[i];
    for (i = 0; i < n; ++i) T2[i * n + i] += b[1];
    matmul(n, A, T2, U);
    /* V = A6 (b12 A6 + b10 A4 + b8 A2) + b6 A6 + b4 A4 + b2 A2 + b0 I */
    for (i = 0; i < nn; ++i) T[i] = b[12] * A6[i] + b[10] * A4[i] + b[8] * A2[i];
    matmul(n, A6, T, V);
    for (i = 0; i < nn; ++i) V[i] += b[6] * A6[i] + b[4] * A4[i] + b[2] * A2[i];
    for (i = 0; i < n; ++i) V[i * n + i] += b[0];
    /* R = (V - U)^-1 (V + U) */
    for (i = 0; i < nn; ++i) {
        T[i] = V[i] - U[i];
        out[i] = V[i] + U[i];
    }
    if (hpamd_solve(n, T, n, out) != 0) return -1;
    for (j = 0; j < s; ++j) {
        matmul(n, out, out, T);
        memcpy(out, T, sizeof(double) * (size_t)nn);
    }
    for (i = 0; i < nn; ++i)
        if (!isfinite(out[i])) return -1;
    return 0;
}

/* --- resource file -------------------------------------------------------- */
#define RESOURCE_MAX_BYTES (1 << 20)

struct hpamd_resource {
    char path[2048];
    char *text; /* lines, '\n'-terminated */
    const hpamd_logger *lg;
};

hpamd_resource *hpamd_resource_open(const char *dir, const hpamd_logger *lg) {
    hpamd_resource *r;
    FILE *f;
    long size;
    if (!dir) {
        hpamd_logf(lg, HPAMD_ERROR, "no resource folder given: the FMU needs its "
                   "resources/%s", HPAMD_RESOURCE_FILE);
        return NULL;
    }
    r = (hpamd_resource *)calloc(1, sizeof *r);
    if (!r) return NULL;
    r->lg = lg;
    if ((size_t)snprintf(r->path, sizeof r->path, "%s/%s", dir, HPAMD_RESOURCE_FILE) >=
        sizeof r->path) {
        hpamd_logf(lg, HPAMD_ERROR, "resource folder path too long: %s", dir);
        free(r);
        return NULL;
    }
    f = fopen(r->path, "rb");
    if (!f) {
        hpamd_logf(lg, HPAMD_ERROR, "cannot open the parameter file %s: %s", r->path,
                   strerror(errno));
        free(r);
        return NULL;
    }
    if (fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0 || size > RESOURCE_MAX_BYTES ||
        fseek(f, 0, SEEK_SET) != 0) {
        hpamd_logf(lg, HPAMD_ERROR, "%s: unreadable or larger than %d bytes", r->path,
                   RESOURCE_MAX_BYTES);
        fclose(f);
        free(r);
        return NULL;
    }
    r->text = (char *)malloc((size_t)size + 2);
    if (!r->text || fread(r->text, 1, (size_t)size, f) != (size_t)size) {
        hpamd_logf(lg, HPAMD_ERROR, "%s: read failed", r->path);
        fclose(f);
        free(r->text);
        free(r);
        return NULL;
    }
    fclose(f);
    r->text[size] = '\n';
    r->text[size + 1] = '\0';
    return r;
}

void hpamd_resource_close(hpamd_resource *r) {
    if (!r) return;
    free(r->text);
    free(r);
}

/* The start of the values of `name`'s line and its line number, or NULL. */
static const char *find_line(const hpamd_resource *r, const char *name, int *lineno) {
    const char *p = r->text;
    size_t len = strlen(name);
    int line = 1;
    while (*p) {
        if (strncmp(p, name, len) == 0 && (p[len] == ' ' || p[len] == '\n')) {
            *lineno = line;
            return p + len;
        }
        p = strchr(p, '\n');
        if (!p) break;
        ++p;
        ++line;
    }
    return NULL;
}

int hpamd_resource_reals(hpamd_resource *r, const char *name, int count, double *out) {
    int line, i;
    const char *p = find_line(r, name, &line);
    char *end;
    if (!p) {
        hpamd_logf(r->lg, HPAMD_ERROR, "%s: no line '%s'", r->path, name);
        return -1;
    }
    for (i = 0; i < count; ++i) {
        while (*p == ' ') ++p;
        if (*p == '\n') break;
        out[i] = strtod(p, &end);
        if (end == p || (*end != ' ' && *end != '\n')) {
            hpamd_logf(r->lg, HPAMD_ERROR, "%s, line %d: value %d of '%s' is not a number",
                       r->path, line, i + 1, name);
            return -1;
        }
        p = end;
    }
    while (*p == ' ') ++p;
    if (i != count || *p != '\n') {
        hpamd_logf(r->lg, HPAMD_ERROR, "%s, line %d: '%s' needs %d values", r->path, line,
                   name, count);
        return -1;
    }
    return 0;
}

int hpamd_resource_word_at(hpamd_resource *r, const char *name, int index, char *out,
                           size_t cap) {
    int line, i;
    size_t n = 0;
    const char *p = find_line(r, name, &line);
    if (!p) {
        hpamd_logf(r->lg, HPAMD_ERROR, "%s: no line '%s'", r->path, name);
        return -1;
    }
    for (i = 0;; ++i) {
        while (*p == ' ') ++p;
        n = 0;
        while (p[n] && p[n] != ' ' && p[n] != '\n') ++n;
        if (n == 0) break;
        if (i == index) break;
        p += n;
    }
    if (n == 0 || n >= cap) {
        hpamd_logf(r->lg, HPAMD_ERROR, "%s, line %d: '%s' has no word %d of at most %lu "
                   "characters", r->path, line, name, index + 1, (unsigned long)(cap - 1));
        return -1;
    }
    memcpy(out, p, n);
    out[n] = '\0';
    return 0;
}

int hpamd_resource_word(hpamd_resource *r, const char *name, char *out, size_t cap) {
    int line;
    size_t n = 0;
    const char *p = find_line(r, name, &line);
    if (!p) {
        hpamd_logf(r->lg, HPAMD_ERROR, "%s: no line '%s'", r->path, name);
        return -1;
    }
    while (*p == ' ') ++p;
    while (p[n] && p[n] != ' ' && p[n] != '\n') ++n;
    if (n == 0 || n >= cap) {
        hpamd_logf(r->lg, HPAMD_ERROR, "%s, line %d: bad value of '%s'", r->path, line, name);
        return -1;
    }
    memcpy(out, p, n);
    out[n] = '\0';
    return 0;
}

/* --- FMU states ------------------------------------------------------------ */
typedef struct {
    uint32_t tag;
    uint32_t model_id;
    unsigned char data[1]; /* ops->size bytes */
} fmu_state;

static fmu_state *new_state(const hpamd_model_ops *ops, uint32_t tag) {
    fmu_state *s = (fmu_state *)malloc(offsetof(fmu_state, data) + ops->size);
    if (!s) return NULL;
    s->tag = tag;
    s->model_id = ops->id;
    return s;
}

static fmu_state *our_state(const hpamd_model_ops *ops, uint32_t tag, const void *state) {
    fmu_state *s = (fmu_state *)state;
    return (s && s->tag == tag && s->model_id == ops->id) ? s : NULL;
}

int hpamd_state_is_ours(const hpamd_model_ops *ops, uint32_t tag, const void *state) {
    return our_state(ops, tag, state) != NULL;
}

int hpamd_state_get(const hpamd_model_ops *ops, uint32_t tag, void **state, const void *m) {
    fmu_state *s = *state ? our_state(ops, tag, *state) : new_state(ops, tag);
    if (!s) return HPAMD_STATE_NOT_OURS;
    memcpy(s->data, m, ops->size);
    *state = s;
    return HPAMD_OK;
}

int hpamd_state_set(const hpamd_model_ops *ops, uint32_t tag, const void *state, void *m) {
    fmu_state *s = our_state(ops, tag, state);
    if (!s) return HPAMD_STATE_NOT_OURS;
    memcpy(m, s->data, ops->size);
    return HPAMD_OK;
}

int hpamd_state_free(const hpamd_model_ops *ops, uint32_t tag, void **state) {
    fmu_state *s;
    if (!state || !*state) return HPAMD_OK;
    s = our_state(ops, tag, *state);
    if (!s) return HPAMD_STATE_NOT_OURS;
    s->tag = 0;
    free(s);
    *state = NULL;
    return HPAMD_OK;
}

int hpamd_state_serialize(const hpamd_model_ops *ops, uint32_t tag, const void *state,
                          unsigned char *bytes, size_t size) {
    fmu_state *s = our_state(ops, tag, state);
    if (!s || !bytes) return HPAMD_STATE_NOT_OURS;
    if (size < hpamd_serialized_size(ops)) return HPAMD_STATE_TOO_SMALL;
    hpamd_serialize(ops, s->data, bytes);
    return HPAMD_OK;
}

int hpamd_state_deserialize(const hpamd_model_ops *ops, uint32_t tag,
                            const unsigned char *bytes, size_t size, void **state,
                            const hpamd_logger *lg) {
    int status;
    fmu_state *s = new_state(ops, tag);
    if (!s) return HPAMD_STATE_NOT_OURS;
    status = hpamd_deserialize(ops, bytes, size, s->data, lg);
    if (status != HPAMD_OK) {
        free(s);
        return status;
    }
    if (*state && our_state(ops, tag, *state)) {
        memcpy(((fmu_state *)*state)->data, s->data, ops->size);
        free(s);
    } else {
        *state = s;
    }
    return HPAMD_OK;
}
