/*
 * The instance and state machine shared by the FMI 2.0 and 3.0 layers
 * (hpamd_instance.c; how a model plugs in is described there).
 *
 * An FMI layer translates its calls into these functions: it checks that
 * the instance is live (hpamd_live), that the call is allowed in the
 * instance's state (hpamd_allowed with the call's mask), converts its
 * types and returns the status.  Everything else, from the resource file to
 * the variables' rules and the FMU states, is done here once.
 */
#ifndef HPAMD_INSTANCE_H
#define HPAMD_INSTANCE_H

#include "hpamd_core.h"

#ifdef __cplusplus
extern "C" {
#endif

/* States of an instance, as bits (Reference-FMUs style). */
enum {
    HPAMD_INSTANTIATED = 1 << 0,
    HPAMD_INITIALIZATION_MODE = 1 << 1,
    HPAMD_STEP_MODE = 1 << 2,
    HPAMD_TERMINATED = 1 << 3
};
#define HPAMD_ANY_STATE (HPAMD_INSTANTIATED | HPAMD_INITIALIZATION_MODE | HPAMD_STEP_MODE | \
                         HPAMD_TERMINATED)

/* Which states admit each call (FMI 2.0 section 4.2.4, FMI 3.0 section 4.2:
 * the same for both versions, as far as these FMUs go); reset is allowed in
 * every state, also after a failed reset, so it has none. */
#define HPAMD_MASK_SETUP_EXPERIMENT HPAMD_INSTANTIATED
#define HPAMD_MASK_ENTER_INITIALIZATION HPAMD_INSTANTIATED
#define HPAMD_MASK_EXIT_INITIALIZATION HPAMD_INITIALIZATION_MODE
#define HPAMD_MASK_TERMINATE HPAMD_STEP_MODE
#define HPAMD_MASK_GET (HPAMD_INITIALIZATION_MODE | HPAMD_STEP_MODE | HPAMD_TERMINATED)
#define HPAMD_MASK_SET (HPAMD_INSTANTIATED | HPAMD_INITIALIZATION_MODE | HPAMD_STEP_MODE)
#define HPAMD_MASK_FMU_STATE HPAMD_ANY_STATE
#define HPAMD_MASK_DO_STEP HPAMD_STEP_MODE
#define HPAMD_MASK_STATUS (HPAMD_STEP_MODE | HPAMD_TERMINATED)
#define HPAMD_MASK_LOGGING HPAMD_ANY_STATE

typedef struct hpamd_instance hpamd_instance;

/* How the FMI layer hands a message to its host. */
typedef void (*hpamd_emit)(void *layer, int status, const char *category,
                           const char *instance_name, const char *message);

/* A new instance of `ops`'s model from the resource folder `resources` (a
 * file path), if `token` is the build's GUID (`token_name`: "GUID" or
 * "instantiation token", for the message); NULL with a logged message.
 * The `layer_size` bytes at `layer` (the FMI layer's callbacks) are copied
 * into the instance and handed to `emit`. */
hpamd_instance *hpamd_instantiate(const hpamd_model_ops *ops, const char *name,
                                  const char *token, const char *token_name,
                                  const char *resources, int logging, hpamd_emit emit,
                                  const void *layer, size_t layer_size);
void hpamd_free(hpamd_instance *c);
/* The instance at `p`, or NULL if `p` is not a live instance of `ops`. */
hpamd_instance *hpamd_live(const hpamd_model_ops *ops, void *p);

/* Nonzero if `call` is allowed now; else logs why and returns 0. */
int hpamd_allowed(hpamd_instance *c, unsigned mask, const char *call);
/* Log "MODEL: message" as an error and return HPAMD_ERROR. */
int hpamd_error(hpamd_instance *c, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
void hpamd_set_logging(hpamd_instance *c, int on);

int hpamd_setup(hpamd_instance *c, double start_time);
int hpamd_enter_initialization(hpamd_instance *c);
int hpamd_exit_initialization(hpamd_instance *c);
int hpamd_terminate(hpamd_instance *c);
int hpamd_reset(hpamd_instance *c);
int hpamd_do_step(hpamd_instance *c, double t, double h);
double hpamd_last_time(const hpamd_instance *c);

/* Values, one value reference at a time (the layer loops and checks the
 * state once per call). */
unsigned hpamd_variable_count(const hpamd_instance *c);
/* HPAMD_REAL.. of vr, or -1 if there is no such variable. */
int hpamd_variable_type(const hpamd_instance *c, unsigned vr);
int hpamd_get_real(hpamd_instance *c, unsigned vr, double *value);
int hpamd_set_real(hpamd_instance *c, unsigned vr, double value);
int hpamd_get_boolean(hpamd_instance *c, unsigned vr, int *value);
int hpamd_set_boolean(hpamd_instance *c, unsigned vr, int value);
int hpamd_get_string(hpamd_instance *c, unsigned vr, const char **value);
int hpamd_set_string(hpamd_instance *c, unsigned vr, const char *value);
/* An unknown value reference of a type the model has none of. */
int hpamd_unknown(hpamd_instance *c, const char *type, unsigned vr);

/* FMU states: copies of the model's run state, tagged with the build's GUID.
 * `call` names the FMI function in messages. */
int hpamd_get_state(hpamd_instance *c, void **state, const char *call);
int hpamd_set_state(hpamd_instance *c, const void *state, const char *call);
int hpamd_free_state(hpamd_instance *c, void **state, const char *call);
int hpamd_serialized_size(hpamd_instance *c, const void *state, size_t *size,
                          const char *call);
int hpamd_serialize(hpamd_instance *c, const void *state, unsigned char *bytes, size_t size,
                    const char *call);
int hpamd_deserialize(hpamd_instance *c, const unsigned char *bytes, size_t size,
                      void **state, const char *call);

#ifdef __cplusplus
}
#endif
#endif
