/*
 * HP-AMD FMU core: the controller law and the structure's exact zero-order
 * hold, independent of any FMI version.
 *
 * The FMI API layers (fmi2_api.c; an FMI 3.0 layer later) only translate
 * between the FMI calls and the functions of a model's hpamd_model_ops: the
 * core knows nothing of FMI types, phases or callbacks.  Status codes are
 * those of FMI 2.0 (OK 0, warning 1, discard 2, error 3, fatal 4), which FMI
 * 3.0 keeps.
 *
 * C99, libc and libm only.  A model's data is one plain struct without
 * pointers, so that an FMU state is a copy of it and its serialised form is
 * that copy behind a checked header.
 */
#ifndef HPAMD_CORE_H
#define HPAMD_CORE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

enum { HPAMD_OK = 0, HPAMD_WARNING = 1, HPAMD_DISCARD = 2, HPAMD_ERROR = 3, HPAMD_FATAL = 4 };

/* Where a model's message goes: the API layer forwards it to the host. */
typedef struct {
    void (*log)(void *env, int status, const char *message);
    void *env;
} hpamd_logger;

void hpamd_logf(const hpamd_logger *lg, int status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* `v` with the fewest digits that read back exactly (as Python's repr):
 * 0.003, not 0.0030000000000000001.  Returns buf (at least 32 chars). */
const char *hpamd_num(char *buf, double v);

/* Problems found by a validation: each is logged as it is added, and the
 * joined text ends the refusal ("NAME: refused at initialisation: a; b"). */
typedef struct {
    char text[1024];
    int count;
} hpamd_problems;
void hpamd_problem(hpamd_problems *p, const hpamd_logger *lg, const char *model,
                   const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
/* Log the refusal; HPAMD_ERROR if there were problems, else HPAMD_OK. */
int hpamd_refuse(const hpamd_problems *p, const hpamd_logger *lg, const char *model);

/* Variable types of the value references. */
enum { HPAMD_REAL = 0, HPAMD_BOOLEAN = 1, HPAMD_STRING = 2, HPAMD_NONE = -1 };

/* Phase a setter is called in (variability rules are the core's). */
enum { HPAMD_PHASE_INSTANTIATED = 0, HPAMD_PHASE_INIT = 1, HPAMD_PHASE_STEP = 2 };

typedef struct {
    const char *name;              /* model identifier */
    uint32_t id;                   /* tag of serialised states */
    size_t size;                   /* bytes of the model data */
    /* Start values from the resource file `dir`/hpamd_parameters.txt. */
    int (*load)(void *m, const char *resource_dir, const hpamd_logger *lg);
    int (*vr_type)(const void *m, unsigned vr); /* HPAMD_REAL.. or HPAMD_NONE */
    int (*get_real)(const void *m, unsigned vr, double *value, const hpamd_logger *lg);
    int (*set_real)(void *m, unsigned vr, double value, int phase, const hpamd_logger *lg);
    int (*get_boolean)(const void *m, unsigned vr, int *value, const hpamd_logger *lg);
    int (*set_boolean)(void *m, unsigned vr, int value, int phase, const hpamd_logger *lg);
    int (*get_string)(const void *m, unsigned vr, const char **value, const hpamd_logger *lg);
    int (*set_string)(void *m, unsigned vr, const char *value, int phase,
                      const hpamd_logger *lg);
    /* Validate the parameters, prepare stepping from start_time. */
    int (*initialize)(void *m, double start_time, const hpamd_logger *lg);
    int (*do_step)(void *m, double t, double h, const hpamd_logger *lg);
    /* A restored state is checked before use: 0 if it is consistent. */
    int (*check_state)(const void *m, const hpamd_logger *lg);
    /* Number of value references (0 .. count - 1) of the loaded model. */
    unsigned (*vr_count)(const void *m);
} hpamd_model_ops;

extern const hpamd_model_ops hpamd_controller_ops;
extern const hpamd_model_ops hpamd_structure_ops;

/* --- serialised FMU state: header + model data + checksum ------------------ */
size_t hpamd_serialized_size(const hpamd_model_ops *ops);
void hpamd_serialize(const hpamd_model_ops *ops, const void *m, unsigned char *out);
/* 0 and the data in `m` if `bytes` is a state of this model, else an error
 * status with a message; `m` is left untouched on error. */
int hpamd_deserialize(const hpamd_model_ops *ops, const unsigned char *bytes, size_t size,
                      void *m, const hpamd_logger *lg);

/* --- FMU states: tagged in-memory copies of a model's data ----------------- */
/* `tag` marks the states of one API library (FMI 2.0 or 3.0): a state of
 * another library or model is refused.  Each API layer only names its
 * function in the messages and translates the status. */
enum { HPAMD_STATE_NOT_OURS = -1, HPAMD_STATE_TOO_SMALL = -2 };
/* Nonzero if `state` is a state of `ops` under `tag`. */
int hpamd_state_is_ours(const hpamd_model_ops *ops, uint32_t tag, const void *state);
/* Copy the model data `m` into *state (a new state if *state is NULL):
 * HPAMD_OK, or HPAMD_STATE_NOT_OURS (also: out of memory). */
int hpamd_state_get(const hpamd_model_ops *ops, uint32_t tag, void **state, const void *m);
/* Copy `state` into `m`: HPAMD_OK or HPAMD_STATE_NOT_OURS. */
int hpamd_state_set(const hpamd_model_ops *ops, uint32_t tag, const void *state, void *m);
/* Free *state (none: OK) and null it: HPAMD_OK or HPAMD_STATE_NOT_OURS. */
int hpamd_state_free(const hpamd_model_ops *ops, uint32_t tag, void **state);
/* HPAMD_OK, HPAMD_STATE_NOT_OURS (also: no buffer) or HPAMD_STATE_TOO_SMALL. */
int hpamd_state_serialize(const hpamd_model_ops *ops, uint32_t tag, const void *state,
                          unsigned char *bytes, size_t size);
/* Into *state (reused if ours, else a new one): HPAMD_OK, HPAMD_STATE_NOT_OURS
 * (out of memory), or the logged error status of hpamd_deserialize. */
int hpamd_state_deserialize(const hpamd_model_ops *ops, uint32_t tag,
                            const unsigned char *bytes, size_t size, void **state,
                            const hpamd_logger *lg);

/* --- sizes ------------------------------------------------------------------ */
/* A model's data is one plain struct (an FMU state is a copy of it), sized
 * for these maxima; the dimensions of a build come from its resource file.
 * 60 degrees of freedom: e.g. 56 floors and 4 AMDs, or 52 floors and 8. */
#define HPAMD_MAX_DOF 60
#define HPAMD_MAX_AMDS 8
#define HPAMD_MAX_STATES (2 * HPAMD_MAX_DOF)
#define HPAMD_MAX_SENSORS HPAMD_MAX_STATES
/* Outputs of the structure: each AMD's velocity, displacement and stroke, its
 * floor's velocity, roof displacement and acceleration, the drifts, sensed states. */
#define HPAMD_MAX_OUTPUTS (4 * HPAMD_MAX_AMDS + 2 + 2 * HPAMD_MAX_DOF)
#define HPAMD_NAME_CAP 48
#define HPAMD_DELAYS 4

/* --- numerics shared by the models ----------------------------------------- */
#define HPAMD_MAX_DIM (HPAMD_MAX_STATES + HPAMD_MAX_AMDS + 1)
/* Matrix exponential of the n x n row-major `a` (n <= HPAMD_MAX_DIM) by
 * scaling and squaring with the degree-13 Padé approximant (Higham 2005).
 * Returns 0, or -1 if the result is not finite (or out of memory: the
 * workspace is allocated, not on the stack). */
int hpamd_expm(int n, const double *a, double *out);
/* Solve a x = b for `nrhs` right-hand sides (row-major, b overwritten by x);
 * partial pivoting.  Returns 0, or -1 if `a` is singular. */
int hpamd_solve(int n, double *a, int nrhs, double *b);

/* --- resource file: "name value value ..." lines, values as hex floats ----- */
#define HPAMD_RESOURCE_FILE "hpamd_parameters.txt"
typedef struct hpamd_resource hpamd_resource;
hpamd_resource *hpamd_resource_open(const char *dir, const hpamd_logger *lg);
void hpamd_resource_close(hpamd_resource *r);
/* Exactly `count` numbers under `name`; 0 or -1 with a message. */
int hpamd_resource_reals(hpamd_resource *r, const char *name, int count, double *out);
/* The word after `name` (at most `cap - 1` characters); 0 or -1. */
int hpamd_resource_word(hpamd_resource *r, const char *name, char *out, size_t cap);
/* The word number `index` (0-based) after `name`; 0 or -1 with a message. */
int hpamd_resource_word_at(hpamd_resource *r, const char *name, int index, char *out,
                           size_t cap);

/* Relative tolerance on "h divides Δt" and on communication times. */
#define HPAMD_TIME_RTOL 1e-9

#ifdef __cplusplus
}
#endif
#endif
