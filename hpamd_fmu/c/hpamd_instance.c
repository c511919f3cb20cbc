/*
 * The instance and state machine of every HP-AMD FMU, shared by the FMI 2.0
 * (fmi2_api.c) and FMI 3.0 (fmi3_api.c) layers.
 *
 * How a model plugs in
 * --------------------
 * 1. Its variables: one entry in MODELS of hpamd_fmu/variable_table.py (its
 *    dimensions and its groups of variables, in value-reference order), then
 *    `python -m hpamd_fmu.variable_table` to rewrite hpamd_variables.[ch];
 *    its variables' names are written by the build into the resource file
 *    (line `variables`), so nothing here or in the model derives a name or a
 *    value reference.
 * 2. One C file, hpamd_<model>.c, defining a `const hpamd_model_ops` (see
 *    hpamd_core.h) with the model's layout: `load` reads its dimensions and
 *    constant data from the resource file and returns the model (the start
 *    values of its parameters are set afterwards, here, from the lines named
 *    after them); `real`/`boolean`/`string` give the storage of a variable by
 *    group and index; `check` lists the problems of the parameters;
 *    `initialize` and `do_step` compute; `state` is the run state, one
 *    block of plain bytes proportional to the model (an FMU state is a copy
 *    of it), with `check_state` and `restored` for a state that comes back.
 * 3. Its name in hpamd_fmu/native.py (_MODEL_FILES, _OPS) and the build.
 * The rules of causality, variability, states, the resource file's header
 * and checksum, and FMU states are applied here for every model.
 */
#include "hpamd_instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define INSTANCE_TAG 0x48504d49u /* marks a live instance */
#define STATE_TAG 0x48505354u    /* marks an FMU state */
#define GUID_CAP 96
#define RESOURCE_FORMAT 2

struct hpamd_instance {
    uint32_t tag;
    const hpamd_model_ops *ops;
    hpamd_env env;
    hpamd_emit emit;
    void *layer;
    char *name;
    char *resources;
    char guid[GUID_CAP];
    int logging;
    unsigned state;
    double start_time, last_time;
    void *model;
    int32_t dims[HPAMD_MAX_LAYOUT_DIMS];
    long start[HPAMD_MAX_GROUPS + 1]; /* first value reference of each group */
    char *names;                      /* every variable's name, HPAMD_NAME_CAP each */
};

static void forward(void *owner, int status, const char *message) {
    hpamd_instance *c = (hpamd_instance *)owner;
    static const char *const CATEGORY[] = {"logAll", "logStatusWarning", "logStatusDiscard",
                                           "logStatusError", "logStatusFatal"};
    if (!c || !c->emit) return;
    if (status == HPAMD_OK && !c->logging) return;
    c->emit(c->layer, status, CATEGORY[status >= 0 && status <= 4 ? status : 3],
            c->name ? c->name : "", message);
}

static const char *variable_name(const void *owner, int group, int index) {
    const hpamd_instance *c = (const hpamd_instance *)owner;
    long vr;
    if (!c->names || group < 0 || group >= c->ops->layout->ngroups) return NULL;
    vr = c->start[group] + index;
    if (index < 0 || vr >= c->start[group + 1]) return NULL;
    return c->names + (size_t)vr * HPAMD_NAME_CAP;
}

int hpamd_error(hpamd_instance *c, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    hpamd_logf(&c->env, HPAMD_ERROR, "%s: %s", c->ops->name, buf);
    return HPAMD_ERROR;
}

static const char *state_name(unsigned state) {
    switch (state) {
    case HPAMD_INSTANTIATED: return "instantiated (before initialisation mode)";
    case HPAMD_INITIALIZATION_MODE: return "initialisation mode";
    case HPAMD_STEP_MODE: return "step mode";
    default: return "terminated";
    }
}

int hpamd_allowed(hpamd_instance *c, unsigned mask, const char *call) {
    if (c->state & mask) return 1;
    if (c->state == 0) {
        hpamd_error(c, "%s: the instance has no model since a failed reset", call);
        return 0;
    }
    hpamd_error(c, "%s is not allowed when the instance is %s", call, state_name(c->state));
    return 0;
}

/* --- loading: resource header, model, names, start values ------------------- */
static int read_header(hpamd_instance *c, hpamd_resource *r) {
    char word[GUID_CAP];
    int32_t format;
    if (hpamd_resource_int(r, "format", 0, 1000, &format) != 0) return -1;
    if (format != RESOURCE_FORMAT) {
        hpamd_error(c, "%s has format %d, this binary reads format %d: rebuild the FMU with "
                    "this toolbox", hpamd_resource_path(r), (int)format, RESOURCE_FORMAT);
        return -1;
    }
    if (hpamd_resource_word(r, "model", 0, word, sizeof word) != 0) return -1;
    if (strcmp(word, c->ops->name) != 0) {
        hpamd_error(c, "%s is the parameter file of %s, not of this model",
                    hpamd_resource_path(r), word);
        return -1;
    }
    return hpamd_resource_word(r, "guid", 0, c->guid, sizeof c->guid);
}

static int read_names(hpamd_instance *c, hpamd_resource *r) {
    const hpamd_layout *layout = c->ops->layout;
    long n;
    int g, i;
    c->ops->dims(c->model, c->dims);
    c->start[0] = 0;
    for (g = 0; g < layout->ngroups; ++g)
        c->start[g + 1] = c->start[g] + hpamd_group_count(layout, c->dims, g);
    n = c->start[layout->ngroups];
    if (hpamd_resource_count(r, "variables") != n) {
        hpamd_error(c, "%s: 'variables' must name the model's %ld variables",
                    hpamd_resource_path(r), n);
        return -1;
    }
    free(c->names);
    c->names = (char *)calloc((size_t)n, HPAMD_NAME_CAP);
    if (!c->names) {
        hpamd_error(c, "out of memory");
        return -1;
    }
    for (i = 0; i < n; ++i)
        if (hpamd_resource_word(r, "variables", i, c->names + (size_t)i * HPAMD_NAME_CAP,
                                HPAMD_NAME_CAP) != 0)
            return -1;
    return 0;
}

static int read_starts(hpamd_instance *c, hpamd_resource *r) {
    const hpamd_layout *layout = c->ops->layout;
    int g, i;
    for (g = 0; g < layout->ngroups; ++g) {
        const hpamd_group *gr = &layout->groups[g];
        if (gr->causality != HPAMD_PARAMETER) continue;
        for (i = 0; i < c->start[g + 1] - c->start[g]; ++i) {
            const char *name = variable_name(c, g, i);
            double v;
            if (gr->type == HPAMD_STRING) {
                if (hpamd_resource_word(r, name, 0, c->ops->string(c->model, g, i),
                                        HPAMD_NAME_CAP) != 0)
                    return -1;
                continue;
            }
            if (hpamd_resource_reals(r, name, 1, &v) != 0) return -1;
            if (gr->type == HPAMD_REAL) {
                *c->ops->real(c->model, g, i) = v;
            } else if (v == 0.0 || v == 1.0) {
                *c->ops->boolean(c->model, g, i) = v != 0.0;
            } else {
                hpamd_error(c, "%s: '%s' must be 0 or 1", hpamd_resource_path(r), name);
                return -1;
            }
        }
    }
    return 0;
}

/* The model from the resource file, every value checked. */
static int load(hpamd_instance *c) {
    hpamd_resource *r = hpamd_resource_open(c->resources, &c->env);
    hpamd_problems pr;
    int status = -1;
    if (!r) return -1;
    if (c->model) c->ops->free(c->model);
    c->model = NULL;
    if (read_header(c, r) == 0 && (c->model = c->ops->load(r, &c->env)) != NULL &&
        read_names(c, r) == 0 && read_starts(c, r) == 0) {
        memset(&pr, 0, sizeof pr);
        c->ops->check(c->model, &pr, &c->env);
        if (pr.count == 0) status = 0;
        else hpamd_error(c, "the parameter file's start values are refused: %s", pr.text);
    }
    hpamd_resource_close(r);
    return status;
}

static char *copy_text(const char *s) {
    char *out = (char *)malloc(strlen(s) + 1);
    if (out) strcpy(out, s);
    return out;
}

hpamd_instance *hpamd_instantiate(const hpamd_model_ops *ops, const char *name,
                                  const char *token, const char *token_name,
                                  const char *resources, int logging, hpamd_emit emit,
                                  const void *layer, size_t layer_size) {
    hpamd_instance *c = (hpamd_instance *)calloc(1, sizeof *c);
    if (!c) return NULL;
    c->tag = INSTANCE_TAG;
    c->ops = ops;
    c->emit = emit;
    c->layer = malloc(layer_size ? layer_size : 1);
    if (c->layer) memcpy(c->layer, layer, layer_size);
    c->logging = logging != 0;
    c->env.log = forward;
    c->env.name = variable_name;
    c->env.owner = c;
    c->name = copy_text(name ? name : "");
    c->resources = resources ? copy_text(resources) : NULL;
    if (!c->name || !c->resources || !c->layer) {
        hpamd_error(c, "out of memory, or no resource location");
        hpamd_free(c);
        return NULL;
    }
    if (load(c) != 0) {
        hpamd_free(c);
        return NULL;
    }
    if (!token || strcmp(token, c->guid) != 0) {
        hpamd_error(c, "%s %s does not match the FMU's %s", token_name,
                    token ? token : "(null)", c->guid);
        hpamd_free(c);
        return NULL;
    }
    c->state = HPAMD_INSTANTIATED;
    return c;
}

void hpamd_free(hpamd_instance *c) {
    if (!c) return;
    c->tag = 0;
    if (c->model) c->ops->free(c->model);
    free(c->names);
    free(c->name);
    free(c->resources);
    free(c->layer);
    free(c);
}

hpamd_instance *hpamd_live(const hpamd_model_ops *ops, void *p) {
    hpamd_instance *c = (hpamd_instance *)p;
    return (c && c->tag == INSTANCE_TAG && c->ops == ops) ? c : NULL;
}

void hpamd_set_logging(hpamd_instance *c, int on) { c->logging = on != 0; }

/* --- phases ------------------------------------------------------------------- */
int hpamd_setup(hpamd_instance *c, double start_time) {
    c->start_time = start_time;
    return HPAMD_OK;
}

int hpamd_enter_initialization(hpamd_instance *c) {
    c->state = HPAMD_INITIALIZATION_MODE;
    return HPAMD_OK;
}

int hpamd_exit_initialization(hpamd_instance *c) {
    hpamd_problems pr;
    memset(&pr, 0, sizeof pr);
    if (!isfinite(c->start_time))
        hpamd_problem(&pr, &c->env, c->ops->name, "start time must be finite, got %g",
                      c->start_time);
    c->ops->check(c->model, &pr, &c->env);
    if (pr.count == 0 && c->ops->initialize(c->model, c->start_time, &c->env) != HPAMD_OK)
        return HPAMD_ERROR;
    if (pr.count > 0)
        return hpamd_error(c, "refused at initialisation: %s", pr.text);
    c->last_time = c->start_time;
    c->state = HPAMD_STEP_MODE;
    return HPAMD_OK;
}

int hpamd_terminate(hpamd_instance *c) {
    c->state = HPAMD_TERMINATED;
    return HPAMD_OK;
}

int hpamd_reset(hpamd_instance *c) {
    if (load(c) != 0) {
        c->state = 0; /* no model: only hpamd_reset and hpamd_free are possible */
        return HPAMD_ERROR;
    }
    c->state = HPAMD_INSTANTIATED;
    c->start_time = c->last_time = 0.0;
    return HPAMD_OK;
}

int hpamd_do_step(hpamd_instance *c, double t, double h) {
    int status = c->ops->do_step(c->model, t, h, &c->env);
    if (status <= HPAMD_WARNING) c->last_time = t + h;
    return status;
}

double hpamd_last_time(const hpamd_instance *c) { return c->last_time; }

/* --- values -------------------------------------------------------------------- */
unsigned hpamd_variable_count(const hpamd_instance *c) {
    return (unsigned)c->start[c->ops->layout->ngroups];
}

/* The group of vr and its index in it, or -1. */
static int locate(const hpamd_instance *c, unsigned vr, int *index) {
    int g;
    for (g = 0; g < c->ops->layout->ngroups; ++g)
        if ((long)vr >= c->start[g] && (long)vr < c->start[g + 1]) {
            *index = (int)((long)vr - c->start[g]);
            return g;
        }
    return -1;
}

int hpamd_variable_type(const hpamd_instance *c, unsigned vr) {
    int i, g = locate(c, vr, &i);
    return g < 0 ? -1 : c->ops->layout->groups[g].type;
}

static const char *const TYPE_NAME[] = {"Real", "Boolean", "String"};

int hpamd_unknown(hpamd_instance *c, const char *type, unsigned vr) {
    return hpamd_error(c, "unknown %s value reference %u", type, vr);
}

/* The group of vr if it is of `type`, else -1 (logged). */
static int typed(hpamd_instance *c, unsigned vr, int type, int *index) {
    int g = locate(c, vr, index);
    if (g < 0 || c->ops->layout->groups[g].type != type) {
        hpamd_unknown(c, TYPE_NAME[type], vr);
        return -1;
    }
    return g;
}

/* HPAMD_OK if the variable of group g may be set now, else the logged error. */
static int settable(hpamd_instance *c, int g, int i, const char *kept) {
    const hpamd_group *gr = &c->ops->layout->groups[g];
    if (gr->causality == HPAMD_OUTPUT)
        return hpamd_error(c, "%s is an output and cannot be set", variable_name(c, g, i));
    if (c->state == HPAMD_STEP_MODE && gr->variability == HPAMD_FIXED)
        return hpamd_error(c, "%s is a fixed parameter and cannot be changed after "
                           "initialisation (kept at %s)", variable_name(c, g, i), kept);
    return HPAMD_OK;
}

int hpamd_get_real(hpamd_instance *c, unsigned vr, double *value) {
    int i, g = typed(c, vr, HPAMD_REAL, &i);
    if (g < 0) return HPAMD_ERROR;
    *value = *c->ops->real(c->model, g, i);
    return HPAMD_OK;
}

int hpamd_set_real(hpamd_instance *c, unsigned vr, double value) {
    char b1[32], b2[32];
    double *target;
    int i, g = typed(c, vr, HPAMD_REAL, &i);
    if (g < 0) return HPAMD_ERROR;
    target = c->ops->real(c->model, g, i);
    if (settable(c, g, i, hpamd_num(b1, *target)) != HPAMD_OK) return HPAMD_ERROR;
    if (c->state == HPAMD_STEP_MODE && c->ops->layout->groups[g].variability == HPAMD_TUNABLE) {
        const char *problem = c->ops->tunable_problem(c->model, g, i, value);
        if (problem)
            return hpamd_error(c, "%s %s, got %s; kept at %s", variable_name(c, g, i), problem,
                               hpamd_num(b2, value), b1);
    }
    *target = value;
    return HPAMD_OK;
}

int hpamd_get_boolean(hpamd_instance *c, unsigned vr, int *value) {
    int i, g = typed(c, vr, HPAMD_BOOLEAN, &i);
    if (g < 0) return HPAMD_ERROR;
    *value = *c->ops->boolean(c->model, g, i) != 0;
    return HPAMD_OK;
}

int hpamd_set_boolean(hpamd_instance *c, unsigned vr, int value) {
    int32_t *target;
    int i, g = typed(c, vr, HPAMD_BOOLEAN, &i);
    if (g < 0) return HPAMD_ERROR;
    target = c->ops->boolean(c->model, g, i);
    if (settable(c, g, i, *target ? "true" : "false") != HPAMD_OK) return HPAMD_ERROR;
    *target = value != 0;
    return HPAMD_OK;
}

int hpamd_get_string(hpamd_instance *c, unsigned vr, const char **value) {
    int i, g = typed(c, vr, HPAMD_STRING, &i);
    if (g < 0) return HPAMD_ERROR;
    *value = c->ops->string(c->model, g, i);
    return HPAMD_OK;
}

int hpamd_set_string(hpamd_instance *c, unsigned vr, const char *value) {
    char *target;
    int i, g = typed(c, vr, HPAMD_STRING, &i);
    if (g < 0) return HPAMD_ERROR;
    target = c->ops->string(c->model, g, i);
    if (settable(c, g, i, target) != HPAMD_OK) return HPAMD_ERROR;
    if (!value) value = "";
    if (strlen(value) >= HPAMD_NAME_CAP)
        return hpamd_error(c, "%s: a value of %lu characters is longer than %d",
                           variable_name(c, g, i), (unsigned long)strlen(value),
                           HPAMD_NAME_CAP - 1);
    strcpy(target, value); /* an unknown value is refused at initialisation */
    return HPAMD_OK;
}

/* --- FMU states ------------------------------------------------------------------ */
typedef struct {
    uint32_t tag, model_id;
    char guid[GUID_CAP];
    size_t size;
    double data[1]; /* `size` bytes, aligned for the model's doubles */
} fmu_state;

static fmu_state *ours(const hpamd_instance *c, const void *state) {
    fmu_state *s = (fmu_state *)state;
    return (s && s->tag == STATE_TAG && s->model_id == c->ops->id) ? s : NULL;
}

/* NULL (logged) unless `state` is one of this build's states. */
static fmu_state *this_build(hpamd_instance *c, const void *state, const char *call) {
    fmu_state *s = ours(c, state);
    if (!s) {
        hpamd_error(c, "%s: not an FMU state of this model", call);
        return NULL;
    }
    if (strcmp(s->guid, c->guid) != 0) {
        hpamd_error(c, "%s: the state was saved by another build (GUID %s), this FMU is %s: "
                    "refused", call, s->guid, c->guid);
        return NULL;
    }
    return s;
}

static fmu_state *new_state(hpamd_instance *c, size_t size) {
    fmu_state *s = (fmu_state *)malloc(offsetof(fmu_state, data) + size);
    if (!s) return NULL;
    s->tag = STATE_TAG;
    s->model_id = c->ops->id;
    memcpy(s->guid, c->guid, GUID_CAP);
    s->size = size;
    return s;
}

int hpamd_get_state(hpamd_instance *c, void **state, const char *call) {
    size_t size;
    void *bytes = c->ops->state(c->model, &size);
    fmu_state *s;
    if (!state) return hpamd_error(c, "%s: null pointer", call);
    if (*state) {
        s = this_build(c, *state, call);
        if (!s) return HPAMD_ERROR;
        if (s->size != size) {
            free(s);
            *state = s = NULL;
        }
    } else {
        s = NULL;
    }
    if (!s && !(s = new_state(c, size))) return hpamd_error(c, "%s: out of memory", call);
    memcpy(s->data, bytes, size);
    *state = s;
    return HPAMD_OK;
}

/* Copy `bytes` (of the state's size) into the model, if it accepts them. */
static int restore(hpamd_instance *c, const void *bytes) {
    size_t size;
    void *target = c->ops->state(c->model, &size);
    if (c->ops->check_state(c->model, bytes, &c->env) != HPAMD_OK) return HPAMD_ERROR;
    memcpy(target, bytes, size);
    return c->ops->restored(c->model, &c->env);
}

int hpamd_set_state(hpamd_instance *c, const void *state, const char *call) {
    size_t size;
    fmu_state *s = this_build(c, state, call);
    if (!s) return HPAMD_ERROR;
    c->ops->state(c->model, &size);
    if (s->size != size) return hpamd_error(c, "%s: the state has %lu bytes, this instance's "
                                            "%lu", call, (unsigned long)s->size,
                                            (unsigned long)size);
    return restore(c, s->data);
}

int hpamd_free_state(hpamd_instance *c, void **state, const char *call) {
    fmu_state *s;
    if (!state || !*state) return HPAMD_OK;
    s = ours(c, *state);
    if (!s) return hpamd_error(c, "%s: not an FMU state of this model", call);
    s->tag = 0;
    free(s);
    *state = NULL;
    return HPAMD_OK;
}

/* Serialized: "HPAMDFMU", format, model tag, byte order, data size (u32
 * each), the GUID (GUID_CAP bytes), the data, FNV-1a of all before it. */
static const unsigned char MAGIC[8] = {'H', 'P', 'A', 'M', 'D', 'F', 'M', 'U'};
#define STATE_FORMAT 2u
#define ENDIAN_MARK 0x01020304u
#define HEADER_SIZE (8 + 4 * 4 + GUID_CAP)

static size_t serialized_size(size_t data) { return HEADER_SIZE + data + sizeof(uint64_t); }

int hpamd_serialized_size(hpamd_instance *c, const void *state, size_t *size,
                          const char *call) {
    fmu_state *s = this_build(c, state, call);
    if (!s) return HPAMD_ERROR;
    if (!size) return hpamd_error(c, "%s: null pointer", call);
    *size = serialized_size(s->size);
    return HPAMD_OK;
}

int hpamd_serialize(hpamd_instance *c, const void *state, unsigned char *bytes, size_t size,
                    const char *call) {
    uint32_t head[4];
    uint64_t sum;
    fmu_state *s = this_build(c, state, call);
    if (!s) return HPAMD_ERROR;
    if (!bytes) return hpamd_error(c, "%s: null buffer", call);
    if (size < serialized_size(s->size))
        return hpamd_error(c, "%s: buffer of %lu bytes, the state needs %lu", call,
                           (unsigned long)size, (unsigned long)serialized_size(s->size));
    head[0] = STATE_FORMAT;
    head[1] = c->ops->id;
    head[2] = ENDIAN_MARK;
    head[3] = (uint32_t)s->size;
    memcpy(bytes, MAGIC, 8);
    memcpy(bytes + 8, head, sizeof head);
    memcpy(bytes + 8 + sizeof head, s->guid, GUID_CAP);
    memcpy(bytes + HEADER_SIZE, s->data, s->size);
    sum = hpamd_fnv1a(bytes, HEADER_SIZE + s->size, HPAMD_FNV_OFFSET);
    memcpy(bytes + HEADER_SIZE + s->size, &sum, sizeof sum);
    return HPAMD_OK;
}

int hpamd_deserialize(hpamd_instance *c, const unsigned char *bytes, size_t size,
                      void **state, const char *call) {
    uint32_t head[4];
    uint64_t sum;
    char guid[GUID_CAP];
    size_t data;
    fmu_state *s;
    c->ops->state(c->model, &data);
    if (!state) return hpamd_error(c, "%s: null pointer", call);
    if (!bytes) return hpamd_error(c, "serialized state is a null pointer");
    if (size < HEADER_SIZE || memcmp(bytes, MAGIC, 8) != 0)
        return hpamd_error(c, "serialized state of %lu bytes is not an HP-AMD FMU state (no "
                           "HPAMDFMU header)", (unsigned long)size);
    memcpy(head, bytes + 8, sizeof head);
    memcpy(guid, bytes + 8 + sizeof head, GUID_CAP);
    guid[GUID_CAP - 1] = '\0';
    if (head[0] != STATE_FORMAT || head[2] != ENDIAN_MARK)
        return hpamd_error(c, "serialized state has format %lu or byte order 0x%08lx, this FMU "
                           "reads format %u written on this platform", (unsigned long)head[0],
                           (unsigned long)head[2], STATE_FORMAT);
    if (head[1] != c->ops->id)
        return hpamd_error(c, "serialized state belongs to another model (model tag %lu; "
                           "expected %lu)", (unsigned long)head[1], (unsigned long)c->ops->id);
    if (strcmp(guid, c->guid) != 0)
        return hpamd_error(c, "serialized state belongs to another build (GUID %s), this FMU "
                           "is %s: refused", guid, c->guid);
    if (head[3] != data || size != serialized_size(data))
        return hpamd_error(c, "serialized state has %lu bytes, expected %lu (truncated or "
                           "padded)", (unsigned long)size, (unsigned long)serialized_size(data));
    memcpy(&sum, bytes + HEADER_SIZE + data, sizeof sum);
    if (sum != hpamd_fnv1a(bytes, HEADER_SIZE + data, HPAMD_FNV_OFFSET))
        return hpamd_error(c, "serialized state is corrupt (checksum mismatch)");
    s = new_state(c, data);
    if (!s) return hpamd_error(c, "%s: out of memory", call);
    memcpy(s->data, bytes + HEADER_SIZE, data);
    if (c->ops->check_state(c->model, s->data, &c->env) != HPAMD_OK) {
        free(s);
        return HPAMD_ERROR;
    }
    if (*state && ours(c, *state)) {
        fmu_state *old = (fmu_state *)*state;
        old->tag = 0;
        free(old);
    }
    *state = s;
    return HPAMD_OK;
}
