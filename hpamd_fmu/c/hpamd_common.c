/*
 * HP-AMD FMU core, shared parts: messages, the variable layout's counts, the
 * resource file and its exact number reader, the matrix exponential and the
 * linear solve.
 *
 * Written by hand because the FMUs may use libc and libm only (no BLAS or
 * LAPACK in an arbitrary host, no locale-independent strtod in C99); the
 * algorithms are the textbook ones and the tests compare them with scipy.
 */
#include "hpamd_core.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#endif

void hpamd_logf(const hpamd_env *env, int status, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    if (!env || !env->log) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    env->log(env->owner, status, buf);
}

const char *hpamd_name(const hpamd_env *env, int group, int index) {
    const char *n = env && env->name ? env->name(env->owner, group, index) : NULL;
    return n ? n : "?";
}

const char *hpamd_num(char *buf, double v) {
    int digits;
    for (digits = 1; digits <= 17; ++digits) {
        snprintf(buf, 32, "%.*g", digits, v);
        if (strtod(buf, NULL) == v || v != v) break;
    }
    return buf;
}

void hpamd_problem(hpamd_problems *p, const hpamd_env *env, const char *model,
                   const char *fmt, ...) {
    char buf[512];
    size_t used = strlen(p->text);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    hpamd_logf(env, HPAMD_ERROR, "%s: %s", model, buf);
    if (used < sizeof p->text - 1)
        snprintf(p->text + used, sizeof p->text - used, "%s%s", p->count ? "; " : "", buf);
    p->count++;
}

/* --- the variable layout --------------------------------------------------- */
long hpamd_group_count(const hpamd_layout *layout, const int32_t *dims, int g) {
    const hpamd_group *gr = &layout->groups[g];
    long n = gr->factor;
    int i;
    for (i = 0; i < 2; ++i)
        if (gr->dim[i] >= 0) n *= dims[gr->dim[i]];
    return n;
}

long hpamd_group_start(const hpamd_layout *layout, const int32_t *dims, int g) {
    long start = 0;
    int i;
    for (i = 0; i < g; ++i) start += hpamd_group_count(layout, dims, i);
    return start;
}

uint64_t hpamd_fnv1a(const unsigned char *p, size_t n, uint64_t h) {
    size_t i;
    for (i = 0; i < n; ++i) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}

/* --- resource file -------------------------------------------------------- */
#define RESOURCE_MAX_BYTES (16 << 20)
#define CHECKSUM_KEY "checksum "

struct hpamd_resource {
    char path[4096];
    char *text; /* lines, '\n'-terminated */
    const hpamd_env *env;
};

/* fopen of a UTF-8 path: on Windows through the wide-character API, since
 * fopen reads a char path in the system code page. */
static FILE *open_utf8(const char *path) {
#ifdef _WIN32
    FILE *f = NULL;
    wchar_t *wide;
    int n = MultiByteToWideChar(CP_UTF8, MB_ERR_INVALID_CHARS, path, -1, NULL, 0);
    if (n <= 0) return NULL;
    wide = (wchar_t *)malloc(sizeof(wchar_t) * (size_t)n);
    if (!wide) return NULL;
    if (MultiByteToWideChar(CP_UTF8, MB_ERR_INVALID_CHARS, path, -1, wide, n) == n)
        f = _wfopen(wide, L"rb");
    free(wide);
    return f;
#else
    return fopen(path, "rb");
#endif
}

static void resource_error(const hpamd_env *env, const char *path, const char *what) {
    hpamd_logf(env, HPAMD_ERROR, "%s: %s", path, what);
}

/* The file's last line is "checksum <16 hex digits>": FNV-1a of every byte
 * before it.  0 if it matches. */
static int check_checksum(const hpamd_resource *r, size_t size) {
    const char *line = NULL, *p = r->text;
    uint64_t want = 0, got;
    size_t i;
    while ((p = strstr(p, "\n" CHECKSUM_KEY)) != NULL) line = ++p;
    if (!line) {
        resource_error(r->env, r->path, "no checksum line: the file was not written by "
                       "'hpamd fmu build' or was cut short");
        return -1;
    }
    p = line + strlen(CHECKSUM_KEY);
    for (i = 0; i < 16; ++i) {
        char ch = p[i];
        int d = ch >= '0' && ch <= '9' ? ch - '0' : ch >= 'a' && ch <= 'f' ? ch - 'a' + 10 : -1;
        if (d < 0) break;
        want = want * 16 + (uint64_t)d;
    }
    if (i != 16 || (p[16] != '\n' && p[16] != '\r') || line + strlen(CHECKSUM_KEY) + 17 <
        r->text + size) {
        resource_error(r->env, r->path, "the checksum line must be the last line, "
                       "'checksum' and 16 hexadecimal digits");
        return -1;
    }
    got = hpamd_fnv1a((const unsigned char *)r->text, (size_t)(line - r->text),
                      HPAMD_FNV_OFFSET);
    if (got != want) {
        resource_error(r->env, r->path, "the content does not match its checksum (the file "
                       "was changed after the build)");
        return -1;
    }
    return 0;
}

hpamd_resource *hpamd_resource_open(const char *dir, const hpamd_env *env) {
    hpamd_resource *r;
    FILE *f;
    long size;
    if (!dir) {
        hpamd_logf(env, HPAMD_ERROR, "no resource folder given: the FMU needs its "
                   "resources/%s", HPAMD_RESOURCE_FILE);
        return NULL;
    }
    r = (hpamd_resource *)calloc(1, sizeof *r);
    if (!r) return NULL;
    r->env = env;
    if ((size_t)snprintf(r->path, sizeof r->path, "%s/%s", dir, HPAMD_RESOURCE_FILE) >=
        sizeof r->path) {
        hpamd_logf(env, HPAMD_ERROR, "resource folder path too long: %s", dir);
        free(r);
        return NULL;
    }
    f = open_utf8(r->path);
    if (!f) {
        hpamd_logf(env, HPAMD_ERROR, "cannot open the parameter file %s: %s", r->path,
                   strerror(errno));
        free(r);
        return NULL;
    }
    if (fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0 || size > RESOURCE_MAX_BYTES ||
        fseek(f, 0, SEEK_SET) != 0) {
        resource_error(env, r->path, "unreadable, or larger than 16 MiB");
        fclose(f);
        free(r);
        return NULL;
    }
    r->text = (char *)malloc((size_t)size + 2);
    if (!r->text || fread(r->text, 1, (size_t)size, f) != (size_t)size) {
        resource_error(env, r->path, "read failed");
        fclose(f);
        free(r->text);
        free(r);
        return NULL;
    }
    fclose(f);
    r->text[size] = '\n';
    r->text[size + 1] = '\0';
    if (memchr(r->text, '\0', (size_t)size) != NULL) {
        resource_error(env, r->path, "not a text file (it holds a NUL byte)");
        hpamd_resource_close(r);
        return NULL;
    }
    if (check_checksum(r, (size_t)size) != 0) {
        hpamd_resource_close(r);
        return NULL;
    }
    return r;
}

void hpamd_resource_close(hpamd_resource *r) {
    if (!r) return;
    free(r->text);
    free(r);
}

const char *hpamd_resource_path(const hpamd_resource *r) { return r->path; }

/* The start of the values of `name`'s line and its line number, or NULL. */
static const char *find_line(const hpamd_resource *r, const char *name, int *lineno) {
    const char *p = r->text;
    size_t len = strlen(name);
    int line = 1;
    while (*p) {
        if (strncmp(p, name, len) == 0 && (p[len] == ' ' || p[len] == '\n' || p[len] == '\r')) {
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

static const char *no_line(const hpamd_resource *r, const char *name) {
    hpamd_logf(r->env, HPAMD_ERROR, "%s: no line '%s'", r->path, name);
    return NULL;
}

static int is_blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

static int hex_digit(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* A C99 hexadecimal float as Python's float.hex writes it ("-0x1.8p+3",
 * "0x0.0p+0", "inf", "-inf") or a whole decimal number ("2"), read exactly and whatever the C locale's radix
 * (strtod would read "0x1.8p+3" as 1 in a decimal-comma locale).  Returns the
 * character after it, or NULL if `p` does not start with one. */
const char *hpamd_read_hex(const char *p, double *out) {
    int neg = 0, digits = 0, frac = 0, point = 0, d;
    uint64_t m = 0;
    long e = 0;
    if (*p == '-' || *p == '+') neg = *p++ == '-';
    if (strncmp(p, "inf", 3) == 0) {
        *out = neg ? -HUGE_VAL : HUGE_VAL;
        return p + 3;
    }
    if (p[0] >= '0' && p[0] <= '9' && p[1] != 'x' && p[1] != 'X') {
        /* a whole decimal number (the file's format, counts) */
        for (; *p >= '0' && *p <= '9'; ++p) {
            if (m >> 49) return NULL;
            m = m * 10 + (uint64_t)(*p - '0');
        }
        *out = neg ? -(double)m : (double)m;
        return p;
    }
    if (p[0] != '0' || (p[1] != 'x' && p[1] != 'X')) return NULL;
    for (p += 2;; ++p) {
        if (*p == '.' && !point) {
            point = 1;
            continue;
        }
        if ((d = hex_digit(*p)) < 0) break;
        if (m >> 49) return NULL; /* more than a double's 53 bits */
        m = m * 16 + (uint64_t)d;
        ++digits;
        frac += point;
    }
    if (digits == 0) return NULL;
    if (*p == 'p' || *p == 'P') {
        int eneg = 0, edigits = 0;
        ++p;
        if (*p == '-' || *p == '+') eneg = *p++ == '-';
        for (; *p >= '0' && *p <= '9'; ++p, ++edigits)
            if (e < 100000) e = e * 10 + (*p - '0');
        if (edigits == 0) return NULL;
        if (eneg) e = -e;
    }
    /* m < 2^53 converts exactly; the scaling by a power of two is exact for
     * every value float.hex writes. */
    *out = ldexp((double)m, (int)(e - 4L * frac));
    if (neg) *out = -*out;
    return p;
}

int hpamd_resource_reals(hpamd_resource *r, const char *name, int count, double *out) {
    int line = 0, i;
    const char *p = find_line(r, name, &line), *end;
    if (!p) return no_line(r, name) ? 0 : -1;
    for (i = 0; i < count; ++i) {
        while (is_blank(*p)) ++p;
        if (*p == '\n') break;
        end = hpamd_read_hex(p, &out[i]);
        if (!end || (!is_blank(*end) && *end != '\n')) {
            hpamd_logf(r->env, HPAMD_ERROR, "%s, line %d: value %d of '%s' is not a number "
                       "(a C99 hexadecimal float such as 0x1.8p+3, as float.hex writes)",
                       r->path, line, i + 1, name);
            return -1;
        }
        p = end;
    }
    while (is_blank(*p)) ++p;
    if (i != count || *p != '\n') {
        hpamd_logf(r->env, HPAMD_ERROR, "%s, line %d: '%s' needs %d value%s", r->path, line,
                   name, count, count == 1 ? "" : "s");
        return -1;
    }
    return 0;
}

int hpamd_resource_int(hpamd_resource *r, const char *name, long lo, long hi, int32_t *out) {
    double v;
    int line = 0;
    if (hpamd_resource_reals(r, name, 1, &v) != 0) return -1;
    if (!(v >= (double)lo && v <= (double)hi && v == floor(v))) {
        find_line(r, name, &line);
        hpamd_logf(r->env, HPAMD_ERROR, "%s, line %d: '%s' must be a whole number from %ld "
                   "to %ld, got %g", r->path, line, name, lo, hi, v);
        return -1;
    }
    *out = (int32_t)v;
    return 0;
}

/* The start and length of word `index` after `p` (length 0: none). */
static const char *word_at(const char *p, int index, size_t *len) {
    int i;
    for (i = 0;; ++i) {
        size_t n = 0;
        while (is_blank(*p)) ++p;
        while (p[n] && !is_blank(p[n]) && p[n] != '\n') ++n;
        if (n == 0 || i == index) {
            *len = n;
            return p;
        }
        p += n;
    }
}

int hpamd_resource_word(hpamd_resource *r, const char *name, int index, char *out,
                        size_t cap) {
    int line = 0;
    size_t n;
    const char *p = find_line(r, name, &line);
    if (!p) return no_line(r, name) ? 0 : -1;
    p = word_at(p, index, &n);
    if (n == 0 || n >= cap) {
        hpamd_logf(r->env, HPAMD_ERROR, "%s, line %d: '%s' has no word %d of at most %lu "
                   "characters", r->path, line, name, index + 1, (unsigned long)(cap - 1));
        return -1;
    }
    memcpy(out, p, n);
    out[n] = '\0';
    return 0;
}

int hpamd_resource_has(hpamd_resource *r, const char *name) {
    int line;
    return find_line(r, name, &line) != NULL;
}

int hpamd_resource_count(hpamd_resource *r, const char *name) {
    int line = 0, count = 0;
    size_t n;
    const char *p = find_line(r, name, &line);
    if (!p) return no_line(r, name) ? 0 : -1;
    for (;;) {
        p = word_at(p, 0, &n);
        if (n == 0) return count;
        p += n;
        ++count;
    }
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

/* The exponential with the workspace w of 8 n x n matrices. */
static int expm_work(int n, const double *a, double *out, double *w) {
    const double *b = PADE13;
    double norm = 0.0, scale;
    int i, j, s = 0, nn = n * n;
    double *A = w, *A2 = A + nn, *A4 = A2 + nn, *A6 = A4 + nn;
    double *T = A6 + nn, *T2 = T + nn, *U = T2 + nn, *V = U + nn;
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

int hpamd_expm(int n, const double *a, double *out) {
    double *work;
    int status;
    if (n < 1 || n > 4096) return -1;
    work = (double *)malloc(sizeof(double) * 8 * (size_t)n * (size_t)n);
    if (!work) return -1;
    status = expm_work(n, a, out, work);
    free(work);
    return status;
}


/* --- resource locations ------------------------------------------------------ */
static int hex_pair(const char *p) {
    int hi = hex_digit(p[0]), lo = hi < 0 ? -1 : hex_digit(p[1]);
    return lo < 0 ? -1 : hi * 16 + lo;
}

char *hpamd_uri_path(const char *uri, int windows) {
    const char *p = uri;
    char *out, *q;
    int host = 0;
    if (!uri) return NULL;
    if (strncmp(p, "file:", 5) == 0) {
        p += 5;
        if (strncmp(p, "//localhost/", 12) == 0) p += 11;
        else if (strncmp(p, "///", 3) == 0) p += 2;
        else if (p[0] == '/' && p[1] == '/') host = 1; /* file://server/share/...: UNC */
        if (host && !windows) return NULL;
        if (windows && !host && p[0] == '/' && p[1] && p[2] == ':') ++p; /* /C:/x -> C:/x */
    }
    out = (char *)malloc(strlen(p) + 1);
    if (!out) return NULL;
    for (q = out; *p; ++p) {
        int v = p[0] == '%' ? hex_pair(p + 1) : -1;
        if (v > 0) {
            *q++ = (char)v;
            p += 2;
        } else {
            *q++ = windows && *p == '/' ? '\\' : *p;
        }
    }
    while (q > out + 1 && (q[-1] == '/' || (windows && q[-1] == '\\'))) --q;
    *q = '\0';
    return out;
}
