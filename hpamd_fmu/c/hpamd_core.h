/*
 * HP-AMD FMU core, independent of any FMI version: messages, the variable
 * layout's types, the resource file, the numerics and the interface of a
 * model (hpamd_model_ops).  The instance and state machine that every FMI
 * layer shares are in hpamd_instance.h; how a model plugs in is described
 * at the top of hpamd_instance.c.
 *
 * Status codes are those of FMI 2.0 (OK 0, warning 1, discard 2, error 3,
 * fatal 4), which FMI 3.0 keeps.  C99, libc and libm only.
 */
#ifndef HPAMD_CORE_H
#define HPAMD_CORE_H

#include <stddef.h>
#include <stdint.h>

/* No contraction of a * b + c into a fused multiply-add, whatever the
 * compiler and its defaults (GCC contracts outside ISO mode, clang on ARM):
 * every platform and every build from sources/ computes the shipped bits.
 * The pragma holds to the end of each file that includes this header. */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#elif defined(_MSC_VER)
#pragma fp_contract(off)
#else
#pragma STDC FP_CONTRACT OFF
#endif

#ifdef __cplusplus
extern "C" {
#endif

enum { HPAMD_OK = 0, HPAMD_WARNING = 1, HPAMD_DISCARD = 2, HPAMD_ERROR = 3, HPAMD_FATAL = 4 };

/* --- the variable layout (generated into hpamd_variables.c) ---------------- */
enum { HPAMD_REAL = 0, HPAMD_BOOLEAN = 1, HPAMD_STRING = 2 };
enum { HPAMD_INPUT = 0, HPAMD_OUTPUT = 1, HPAMD_PARAMETER = 2 };
enum { HPAMD_CONTINUOUS = 0, HPAMD_DISCRETE = 1, HPAMD_TUNABLE = 2, HPAMD_FIXED = 3 };

/* A run of value references: factor x dims[dim[0]] x dims[dim[1]] variables
 * (a dim of -1 counts 1). */
typedef struct {
    const char *key;
    int type, causality, variability, factor;
    int dim[2];
} hpamd_group;

typedef struct {
    int ndims, ngroups;
    const hpamd_group *groups;
} hpamd_layout;

#define HPAMD_MAX_GROUPS 16
#define HPAMD_MAX_LAYOUT_DIMS 4

/* Number of variables of group g for the dimensions `dims`. */
long hpamd_group_count(const hpamd_layout *layout, const int32_t *dims, int g);
/* First value reference of group g. */
long hpamd_group_start(const hpamd_layout *layout, const int32_t *dims, int g);

/* --- what a model sees of its instance: the log and the variables' names --- */
typedef struct {
    void (*log)(void *owner, int status, const char *message);
    const char *(*name)(const void *owner, int group, int index);
    void *owner;
} hpamd_env;

void hpamd_logf(const hpamd_env *env, int status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
/* The name of variable `index` of `group` (for messages). */
const char *hpamd_name(const hpamd_env *env, int group, int index);

/* `v` with the fewest digits that read back exactly (as Python's repr):
 * 0.003, not 0.0030000000000000001.  Returns buf (at least 32 chars). */
const char *hpamd_num(char *buf, double v);

/* Problems found by a validation: each is logged as it is added, and the
 * joined text ends the refusal ("NAME: refused at initialisation: a; b"). */
typedef struct {
    char text[1024];
    int count;
} hpamd_problems;
void hpamd_problem(hpamd_problems *p, const hpamd_env *env, const char *model,
                   const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* --- resource file: "name value value ..." lines ---------------------------- */
#define HPAMD_RESOURCE_FILE "hpamd_parameters.txt"
typedef struct hpamd_resource hpamd_resource;
hpamd_resource *hpamd_resource_open(const char *dir, const hpamd_env *env);
void hpamd_resource_close(hpamd_resource *r);
const char *hpamd_resource_path(const hpamd_resource *r);
/* Exactly `count` numbers under `name`; 0 or -1 with a message. */
int hpamd_resource_reals(hpamd_resource *r, const char *name, int count, double *out);
/* One whole number in [lo, hi] under `name`; 0 or -1 with a message. */
int hpamd_resource_int(hpamd_resource *r, const char *name, long lo, long hi, int32_t *out);
/* The word number `index` (0-based) after `name`; 0 or -1 with a message. */
int hpamd_resource_word(hpamd_resource *r, const char *name, int index, char *out,
                        size_t cap);
/* Nonzero if the file has a line `name` (no message either way). */
int hpamd_resource_has(hpamd_resource *r, const char *name);
/* The number of words after `name` (-1 and a message if there is no such line). */
int hpamd_resource_count(hpamd_resource *r, const char *name);
/* The C99 hexadecimal float at `p` (as Python's float.hex writes it, or
 * "inf", "-inf"), read exactly and without the C locale: the character after
 * it, or NULL if there is none. */
const char *hpamd_read_hex(const char *p, double *out);
/* The file path of an FMI 2.0 resource location ("file:///a/b%20c",
 * "file:/a", "file://localhost/a", a plain path; with `windows` also
 * "file:///C:/x" -> "C:\x" and the UNC form "file://server/share" ->
 * "\\server\share"), percent-decoded (UTF-8 bytes are kept as they are),
 * without a trailing separator; malloc'ed, NULL for a host on POSIX. */
char *hpamd_uri_path(const char *uri, int windows);

/* --- numerics shared by the models ------------------------------------------ */
/* Matrix exponential of the n x n row-major `a` by scaling and squaring with
 * the degree-13 Padé approximant (Higham 2005).  Returns 0, or -1 if the
 * result is not finite (or out of memory: the workspace is allocated). */
int hpamd_expm(int n, const double *a, double *out);
/* Solve a x = b for `nrhs` right-hand sides (row-major, b overwritten by x);
 * partial pivoting.  Returns 0, or -1 if `a` is singular. */
int hpamd_solve(int n, double *a, int nrhs, double *b);
/* FNV-1a, 64 bits: the checksum of serialized states and of the resource file. */
uint64_t hpamd_fnv1a(const unsigned char *p, size_t n, uint64_t h);
#define HPAMD_FNV_OFFSET 1469598103934665603ull

/* Relative tolerance on "h divides Δt" and on communication times. */
#define HPAMD_TIME_RTOL 1e-9
/* Characters of a variable name or a String value, with the NUL. */
#define HPAMD_NAME_CAP 64

/* --- a model ------------------------------------------------------------------ */
enum { HPAMD_PHASE_INSTANTIATED = 0, HPAMD_PHASE_INIT = 1, HPAMD_PHASE_STEP = 2 };

typedef struct {
    const char *name;            /* model identifier */
    uint32_t id;                 /* tag of its states */
    const hpamd_layout *layout;  /* its variables (hpamd_variables.h) */
    /* A new model from the resource file (dimensions, constant data, start
     * values of its parameters): NULL with a message if anything is invalid. */
    void *(*load)(hpamd_resource *r, const hpamd_env *env);
    void (*free)(void *m);
    void (*dims)(const void *m, int32_t *dims);
    /* Storage of a variable (group and index checked by the instance). */
    double *(*real)(void *m, int group, int index);
    int32_t *(*boolean)(void *m, int group, int index);
    char *(*string)(void *m, int group, int index); /* HPAMD_NAME_CAP chars */
    /* NULL, or why `value` may not be given to the tunable (group, index)
     * while stepping (the value is then kept). */
    const char *(*tunable_problem)(const void *m, int group, int index, double value);
    /* Every problem of the parameters (at instantiation, at the end of
     * initialisation). */
    void (*check)(const void *m, hpamd_problems *p, const hpamd_env *env);
    int (*initialize)(void *m, double start_time, const hpamd_env *env);
    int (*do_step)(void *m, double t, double h, const hpamd_env *env);
    /* The run state: an FMU state is a copy of these bytes. */
    void *(*state)(void *m, size_t *size);
    /* 0 if `bytes` (of the state's size) can be this model's run state. */
    int (*check_state)(const void *m, const void *bytes, const hpamd_env *env);
    /* After the run state was replaced: rebuild what derives from it. */
    int (*restored)(void *m, const hpamd_env *env);
} hpamd_model_ops;

extern const hpamd_model_ops hpamd_controller_ops;
extern const hpamd_model_ops hpamd_structure_ops;

#ifdef __cplusplus
}
#endif
#endif
