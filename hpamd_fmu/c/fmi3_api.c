/*
 * FMI 3.0 co-simulation API of an HP-AMD FMU: a second thin layer over the
 * same core as fmi2_api.c (hpamd_core.h).  It owns what is FMI 3.0's: the
 * instance and its log callback, the phases (instantiated, initialisation,
 * step mode, terminated), the resource path, FMU states, status codes
 * (fmi3OK .. fmi3Fatal have the values of the core's HPAMD_* codes).  The
 * model is chosen at compile time, as for FMI 2.0 (hpamd_model.h or
 * -DHPAMD_MODEL_OPS=...).
 *
 * These FMUs have no event mode, no clocks, no model exchange and no
 * scheduled execution: every function of those returns fmi3Error with a
 * message (FMI 3.0 requires every function to be exported).
 */
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "hpamd_core.h"

#ifndef HPAMD_MODEL_OPS
#include "hpamd_model.h"
#endif
#ifndef HPAMD_MODEL_OPS
#error "define HPAMD_MODEL_OPS (hpamd_controller_ops or hpamd_structure_ops)"
#endif
#define OPS (&HPAMD_MODEL_OPS)
/* FMI 3.0's independent variable `time`, after the model's variables (13 for
 * the paper's controller, 18 for its structure). */
#define TIME_VR(c) (OPS->vr_count((c)->model))

enum { PH_INSTANTIATED, PH_INIT, PH_STEP, PH_TERMINATED };

#define INSTANCE_TAG 0x48504d33u /* marks a live FMI 3.0 instance */
#define STATE_TAG 0x48503353u    /* marks an FMU state of this library */

typedef struct {
    uint32_t tag;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    char *name;
    char *resources; /* folder path, no trailing separator */
    char token[128];
    int logging;
    int phase;
    double start_time, last_time;
    hpamd_logger lg;
    void *model;
} instance;

static void forward(void *env, int status, const char *message) {
    instance *c = (instance *)env;
    static const char *const CATEGORY[] = {"logAll", "logStatusWarning", "logStatusDiscard",
                                           "logStatusError", "logStatusFatal"};
    if (!c || !c->log) return;
    if (status == HPAMD_OK && !c->logging) return;
    /* FMI 3.0's logger takes the text as is (not printf-like). */
    c->log(c->env, (fmi3Status)status, CATEGORY[status >= 0 && status <= 4 ? status : 3],
           message);
}

static instance *live(fmi3Instance inst) {
    instance *c = (instance *)inst;
    return (c && c->tag == INSTANCE_TAG) ? c : NULL;
}

#define GET_INSTANCE(c, inst)                                                                \
    instance *c = live(inst);                                                                \
    if (!c) return fmi3Error

static fmi3Status fail(instance *c, const char *what) {
    hpamd_logf(&c->lg, HPAMD_ERROR, "%s: %s", OPS->name, what);
    return fmi3Error;
}

/* FMI 3.0 passes the resources folder as a native path, usually with a
 * trailing separator; the core wants it without. */
static char *folder_path(const char *path) {
    size_t n;
    char *out;
    if (!path) return NULL;
    n = strlen(path);
    while (n > 1 && (path[n - 1] == '/' || path[n - 1] == '\\')) --n;
    out = (char *)malloc(n + 1);
    if (!out) return NULL;
    memcpy(out, path, n);
    out[n] = '\0';
    return out;
}

/* The build's instantiation token, from the resource file. */
static int read_token(instance *c) {
    hpamd_resource *r = hpamd_resource_open(c->resources, &c->lg);
    int status;
    if (!r) return -1;
    status = hpamd_resource_word(r, "guid", c->token, sizeof c->token);
    hpamd_resource_close(r);
    return status;
}

static void free_instance(instance *c) {
    if (!c) return;
    c->tag = 0;
    free(c->model);
    free(c->name);
    free(c->resources);
    free(c);
}

/* --- inquiry, logging ----------------------------------------------------- */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance inst, fmi3Boolean loggingOn, size_t n,
                               const fmi3String categories[]) {
    GET_INSTANCE(c, inst);
    (void)n;
    (void)categories;
    c->logging = loggingOn != fmi3False;
    return fmi3OK;
}

/* --- creation and destruction --------------------------------------------- */
fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    instance *c = (instance *)calloc(1, sizeof *c);
    (void)visible;
    (void)earlyReturnAllowed; /* steps never return early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate; /* no intermediate variables */
    if (!c) return NULL;
    c->tag = INSTANCE_TAG;
    c->env = instanceEnvironment;
    c->log = logMessage;
    c->name = (char *)malloc(strlen(instanceName ? instanceName : "") + 1);
    if (c->name) strcpy(c->name, instanceName ? instanceName : "");
    c->logging = loggingOn != fmi3False;
    c->lg.log = forward;
    c->lg.env = c;
    if (eventModeUsed) {
        fail(c, "this FMU has no event mode (hasEventMode is false): instantiate it with "
                "eventModeUsed = false");
        free_instance(c);
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        fail(c, "this FMU provides no intermediate variables");
        free_instance(c);
        return NULL;
    }
    c->resources = folder_path(resourcePath);
    c->model = calloc(1, OPS->size);
    if (!c->name || !c->model || !c->resources) {
        fail(c, "out of memory or no resourcePath");
        free_instance(c);
        return NULL;
    }
    if (read_token(c) != 0) {
        free_instance(c);
        return NULL;
    }
    if (!instantiationToken || strcmp(instantiationToken, c->token) != 0) {
        hpamd_logf(&c->lg, HPAMD_ERROR, "%s: instantiation token %s does not match the "
                   "FMU's %s", OPS->name, instantiationToken ? instantiationToken : "(null)",
                   c->token);
        free_instance(c);
        return NULL;
    }
    if (OPS->load(c->model, c->resources, &c->lg) != HPAMD_OK) {
        free_instance(c);
        return NULL;
    }
    c->phase = PH_INSTANTIATED;
    return c;
}

static void refuse_instantiation(fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                 const char *what) {
    char text[256];
    if (!log) return;
    snprintf(text, sizeof text, "%s: %s: this FMU supports co-simulation only", OPS->name, what);
    log(env, fmi3Error, "logStatusError", text);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName,
                                          fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn;
    refuse_instantiation(instanceEnvironment, logMessage, "model exchange");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn; (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    refuse_instantiation(instanceEnvironment, logMessage, "scheduled execution");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance inst) { free_instance(live(inst)); }

/* --- initialisation, termination, reset ------------------------------------ */
fmi3Status fmi3EnterInitializationMode(fmi3Instance inst, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    GET_INSTANCE(c, inst);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (c->phase != PH_INSTANTIATED) return fail(c, "fmi3EnterInitializationMode twice");
    c->start_time = startTime;
    c->phase = PH_INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance inst) {
    int status;
    GET_INSTANCE(c, inst);
    if (c->phase != PH_INIT)
        return fail(c, "fmi3ExitInitializationMode outside initialisation mode");
    status = OPS->initialize(c->model, c->start_time, &c->lg);
    if (status != HPAMD_OK) return (fmi3Status)status;
    c->last_time = c->start_time;
    c->phase = PH_STEP;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance inst) {
    GET_INSTANCE(c, inst);
    return fail(c, "fmi3EnterEventMode: this FMU has no event mode");
}

fmi3Status fmi3Terminate(fmi3Instance inst) {
    GET_INSTANCE(c, inst);
    c->phase = PH_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance inst) {
    GET_INSTANCE(c, inst);
    if (OPS->load(c->model, c->resources, &c->lg) != HPAMD_OK) return fmi3Error;
    c->phase = PH_INSTANTIATED;
    c->start_time = c->last_time = 0.0;
    return fmi3OK;
}

/* --- getting and setting values ------------------------------------------- */
static int setter_phase(const instance *c) {
    return c->phase == PH_INSTANTIATED ? HPAMD_PHASE_INSTANTIATED
           : c->phase == PH_INIT       ? HPAMD_PHASE_INIT
                                       : HPAMD_PHASE_STEP;
}

/* Every variable is a scalar: one value per value reference. */
#define CHECK_ARRAYS(c, vr, nvr, values, nvalues)                                            \
    do {                                                                                     \
        if ((nvr) > 0 && (!(vr) || !(values))) return fail(c, "null value array");          \
        if ((nvalues) != (nvr)) {                                                            \
            hpamd_logf(&(c)->lg, HPAMD_ERROR, "%s: %u values for %u value references (every " \
                       "variable is a scalar)", OPS->name, (unsigned)(nvalues),              \
                       (unsigned)(nvr));                                                     \
            return fmi3Error;                                                                \
        }                                                                                    \
    } while (0)

fmi3Status fmi3GetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    size_t i;
    GET_INSTANCE(c, inst);
    CHECK_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; ++i) {
        if (vr[i] == TIME_VR(c)) values[i] = c->last_time;
        else if (OPS->get_real(c->model, vr[i], &values[i], &c->lg) != HPAMD_OK)
            return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    size_t i;
    int worst = HPAMD_OK, s;
    GET_INSTANCE(c, inst);
    CHECK_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; ++i) {
        if (vr[i] == TIME_VR(c)) {
            hpamd_logf(&c->lg, HPAMD_ERROR, "%s: time is the independent variable and cannot "
                       "be set", OPS->name);
            s = HPAMD_ERROR;
        } else {
            s = OPS->set_real(c->model, vr[i], values[i], setter_phase(c), &c->lg);
        }
        if (s > worst) worst = s;
    }
    return (fmi3Status)worst;
}

fmi3Status fmi3GetBoolean(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Boolean values[], size_t nValues) {
    size_t i;
    int v;
    GET_INSTANCE(c, inst);
    CHECK_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; ++i) {
        if (OPS->get_boolean(c->model, vr[i], &v, &c->lg) != HPAMD_OK) return fmi3Error;
        values[i] = v ? fmi3True : fmi3False;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t nValues) {
    size_t i;
    int worst = HPAMD_OK, s;
    GET_INSTANCE(c, inst);
    CHECK_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; ++i) {
        s = OPS->set_boolean(c->model, vr[i], values[i] != fmi3False, setter_phase(c), &c->lg);
        if (s > worst) worst = s;
    }
    return (fmi3Status)worst;
}

fmi3Status fmi3GetString(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                         fmi3String values[], size_t nValues) {
    size_t i;
    GET_INSTANCE(c, inst);
    CHECK_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; ++i)
        if (OPS->get_string(c->model, vr[i], &values[i], &c->lg) != HPAMD_OK) return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String values[], size_t nValues) {
    size_t i;
    int worst = HPAMD_OK, s;
    GET_INSTANCE(c, inst);
    CHECK_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; ++i) {
        s = OPS->set_string(c->model, vr[i], values[i], setter_phase(c), &c->lg);
        if (s > worst) worst = s;
    }
    return (fmi3Status)worst;
}

/* Types these FMUs have no variable of: any value reference is unknown. */
static fmi3Status no_variable(instance *c, const char *type, const fmi3ValueReference vr[],
                              size_t nvr) {
    if (nvr == 0) return fmi3OK;
    hpamd_logf(&c->lg, HPAMD_ERROR, "%s: unknown %s value reference %u", OPS->name, type,
               vr ? (unsigned)vr[0] : 0u);
    return fmi3Error;
}

#define NO_VARIABLES(TYPE, CTYPE)                                                            \
    fmi3Status fmi3Get##TYPE(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,  \
                             CTYPE values[], size_t nValues) {                              \
        GET_INSTANCE(c, inst);                                                               \
        (void)values;                                                                        \
        (void)nValues;                                                                       \
        return no_variable(c, #TYPE, vr, nvr);                                               \
    }                                                                                        \
    fmi3Status fmi3Set##TYPE(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,  \
                             const CTYPE values[], size_t nValues) {                        \
        GET_INSTANCE(c, inst);                                                               \
        (void)values;                                                                        \
        (void)nValues;                                                                       \
        return no_variable(c, #TYPE, vr, nvr);                                               \
    }

NO_VARIABLES(Float32, fmi3Float32)
NO_VARIABLES(Int8, fmi3Int8)
NO_VARIABLES(UInt8, fmi3UInt8)
NO_VARIABLES(Int16, fmi3Int16)
NO_VARIABLES(UInt16, fmi3UInt16)
NO_VARIABLES(Int32, fmi3Int32)
NO_VARIABLES(UInt32, fmi3UInt32)
NO_VARIABLES(Int64, fmi3Int64)
NO_VARIABLES(UInt64, fmi3UInt64)

fmi3Status fmi3GetBinary(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    GET_INSTANCE(c, inst);
    (void)valueSizes; (void)values; (void)nValues;
    return no_variable(c, "Binary", vr, nvr);
}

fmi3Status fmi3SetBinary(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    GET_INSTANCE(c, inst);
    (void)valueSizes; (void)values; (void)nValues;
    return no_variable(c, "Binary", vr, nvr);
}

fmi3Status fmi3GetClock(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
    GET_INSTANCE(c, inst);
    (void)values;
    return no_variable(c, "Clock", vr, nvr);
}

fmi3Status fmi3SetClock(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
    GET_INSTANCE(c, inst);
    (void)values;
    return no_variable(c, "Clock", vr, nvr);
}

/* --- dependencies: ModelStructure says it all (no output depends on an input
 * of the same step); the functions report the same, for every output. ------ */
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance inst, fmi3ValueReference vr,
                                               size_t *nDependencies) {
    GET_INSTANCE(c, inst);
    if (!nDependencies) return fail(c, "fmi3GetNumberOfVariableDependencies: null pointer");
    if (vr != TIME_VR(c) && OPS->vr_type(c->model, vr) == HPAMD_NONE)
        return fail(c, "fmi3GetNumberOfVariableDependencies: unknown value reference");
    *nDependencies = 0;
    return fmi3OK;
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance inst, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    GET_INSTANCE(c, inst);
    (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    if (dependent != TIME_VR(c) && OPS->vr_type(c->model, dependent) == HPAMD_NONE)
        return fail(c, "fmi3GetVariableDependencies: unknown value reference");
    if (nDependencies != 0)
        return fail(c, "fmi3GetVariableDependencies: no variable has dependencies");
    return fmi3OK;
}

/* --- FMU states (hpamd_common.c; this layer names the calls) --------------- */
fmi3Status fmi3GetFMUState(fmi3Instance inst, fmi3FMUState *state) {
    GET_INSTANCE(c, inst);
    if (!state) return fail(c, "fmi3GetFMUState: null pointer");
    if (hpamd_state_get(OPS, STATE_TAG, state, c->model) != HPAMD_OK)
        return fail(c, "fmi3GetFMUState: not a state of this FMU, or out of memory");
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance inst, fmi3FMUState state) {
    GET_INSTANCE(c, inst);
    if (hpamd_state_set(OPS, STATE_TAG, state, c->model) != HPAMD_OK)
        return fail(c, "fmi3SetFMUState: not a state of this FMU");
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance inst, fmi3FMUState *state) {
    GET_INSTANCE(c, inst);
    if (hpamd_state_free(OPS, STATE_TAG, state) != HPAMD_OK)
        return fail(c, "fmi3FreeFMUState: not a state of this FMU");
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance inst, fmi3FMUState state, size_t *size) {
    GET_INSTANCE(c, inst);
    if (!hpamd_state_is_ours(OPS, STATE_TAG, state) || !size)
        return fail(c, "fmi3SerializedFMUStateSize: bad state");
    *size = hpamd_serialized_size(OPS);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance inst, fmi3FMUState state, fmi3Byte bytes[],
                                 size_t size) {
    int status;
    GET_INSTANCE(c, inst);
    status = hpamd_state_serialize(OPS, STATE_TAG, state, (unsigned char *)bytes, size);
    if (status == HPAMD_STATE_NOT_OURS)
        return fail(c, "fmi3SerializeFMUState: bad state or buffer");
    if (status != HPAMD_OK) return fail(c, "fmi3SerializeFMUState: buffer too small");
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance inst, const fmi3Byte bytes[], size_t size,
                                   fmi3FMUState *state) {
    int status;
    GET_INSTANCE(c, inst);
    if (!state) return fail(c, "fmi3DeserializeFMUState: null pointer");
    status = hpamd_state_deserialize(OPS, STATE_TAG, (const unsigned char *)bytes, size,
                                     state, &c->lg);
    if (status == HPAMD_STATE_NOT_OURS) return fail(c, "out of memory");
    return status == HPAMD_OK ? fmi3OK : fmi3Error;
}

/* --- what these FMUs do not provide ----------------------------------------- */
#define NOT_PROVIDED(c, what) return fail(c, what " is not provided by this FMU")

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance inst, const fmi3ValueReference u[],
                                        size_t nu, const fmi3ValueReference k[], size_t nk,
                                        const fmi3Float64 seed[], size_t nseed,
                                        fmi3Float64 sensitivity[], size_t nsens) {
    GET_INSTANCE(c, inst);
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)nseed; (void)sensitivity;
    (void)nsens;
    NOT_PROVIDED(c, "fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance inst, const fmi3ValueReference u[],
                                    size_t nu, const fmi3ValueReference k[], size_t nk,
                                    const fmi3Float64 seed[], size_t nseed,
                                    fmi3Float64 sensitivity[], size_t nsens) {
    GET_INSTANCE(c, inst);
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)nseed; (void)sensitivity;
    (void)nsens;
    NOT_PROVIDED(c, "fmi3GetAdjointDerivative");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance inst) {
    GET_INSTANCE(c, inst);
    NOT_PROVIDED(c, "configuration mode (no structural parameters)");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance inst) {
    GET_INSTANCE(c, inst);
    NOT_PROVIDED(c, "configuration mode (no structural parameters)");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier q[]) {
    GET_INSTANCE(c, inst);
    (void)intervals; (void)q;
    return no_variable(c, "Clock", vr, nvr);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance inst, const fmi3ValueReference vr[],
                                   size_t nvr, fmi3UInt64 counters[], fmi3UInt64 res[],
                                   fmi3IntervalQualifier q[]) {
    GET_INSTANCE(c, inst);
    (void)counters; (void)res; (void)q;
    return no_variable(c, "Clock", vr, nvr);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[]) {
    GET_INSTANCE(c, inst);
    (void)shifts;
    return no_variable(c, "Clock", vr, nvr);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 res[]) {
    GET_INSTANCE(c, inst);
    (void)counters; (void)res;
    return no_variable(c, "Clock", vr, nvr);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[]) {
    GET_INSTANCE(c, inst);
    (void)intervals;
    return no_variable(c, "Clock", vr, nvr);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance inst, const fmi3ValueReference vr[],
                                   size_t nvr, const fmi3UInt64 counters[],
                                   const fmi3UInt64 res[]) {
    GET_INSTANCE(c, inst);
    (void)counters; (void)res;
    return no_variable(c, "Clock", vr, nvr);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[]) {
    GET_INSTANCE(c, inst);
    (void)shifts;
    return no_variable(c, "Clock", vr, nvr);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 res[]) {
    GET_INSTANCE(c, inst);
    (void)counters; (void)res;
    return no_variable(c, "Clock", vr, nvr);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance inst) {
    GET_INSTANCE(c, inst);
    NOT_PROVIDED(c, "fmi3EvaluateDiscreteStates (no event mode)");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance inst, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsChanged, fmi3Boolean *valuesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    GET_INSTANCE(c, inst);
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsChanged;
    (void)valuesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    NOT_PROVIDED(c, "fmi3UpdateDiscreteStates (no event mode)");
}

/* Model exchange: never instantiated as such. */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance inst) {
    GET_INSTANCE(c, inst);
    NOT_PROVIDED(c, "model exchange");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance inst, fmi3Boolean noSetPrior,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    GET_INSTANCE(c, inst);
    (void)noSetPrior; (void)enterEventMode; (void)terminateSimulation;
    NOT_PROVIDED(c, "model exchange");
}

fmi3Status fmi3SetTime(fmi3Instance inst, fmi3Float64 time) {
    GET_INSTANCE(c, inst);
    (void)time;
    NOT_PROVIDED(c, "model exchange");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance inst, const fmi3Float64 x[], size_t nx) {
    GET_INSTANCE(c, inst);
    (void)x; (void)nx;
    NOT_PROVIDED(c, "model exchange");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance inst, fmi3Float64 dx[], size_t nx) {
    GET_INSTANCE(c, inst);
    (void)dx; (void)nx;
    NOT_PROVIDED(c, "model exchange");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance inst, fmi3Float64 z[], size_t nz) {
    GET_INSTANCE(c, inst);
    (void)z; (void)nz;
    NOT_PROVIDED(c, "model exchange");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance inst, fmi3Float64 x[], size_t nx) {
    GET_INSTANCE(c, inst);
    (void)x; (void)nx;
    NOT_PROVIDED(c, "model exchange");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance inst, fmi3Float64 n[], size_t nx) {
    GET_INSTANCE(c, inst);
    (void)n; (void)nx;
    NOT_PROVIDED(c, "model exchange");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance inst, size_t *nz) {
    GET_INSTANCE(c, inst);
    (void)nz;
    NOT_PROVIDED(c, "model exchange");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance inst, size_t *nx) {
    GET_INSTANCE(c, inst);
    (void)nx;
    NOT_PROVIDED(c, "model exchange");
}

/* --- stepping -------------------------------------------------------------- */
fmi3Status fmi3EnterStepMode(fmi3Instance inst) {
    GET_INSTANCE(c, inst);
    NOT_PROVIDED(c, "fmi3EnterStepMode (no event mode: the FMU is in step mode after "
                    "initialisation)");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance inst, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    GET_INSTANCE(c, inst);
    (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues;
    NOT_PROVIDED(c, "output derivatives (maxOutputDerivativeOrder is 0)");
}

fmi3Status fmi3DoStep(fmi3Instance inst, fmi3Float64 t, fmi3Float64 h,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    int status;
    GET_INSTANCE(c, inst);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return fail(c, "fmi3DoStep: null output pointer");
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = c->last_time;
    if (c->phase != PH_STEP) return fail(c, "fmi3DoStep before fmi3ExitInitializationMode "
                                            "succeeded, or after fmi3Terminate");
    status = OPS->do_step(c->model, t, h, &c->lg);
    if (status == HPAMD_OK) c->last_time = t + h;
    *lastSuccessfulTime = c->last_time;
    return (fmi3Status)status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance inst, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    GET_INSTANCE(c, inst);
    (void)clockReference; (void)activationTime;
    NOT_PROVIDED(c, "scheduled execution");
}
