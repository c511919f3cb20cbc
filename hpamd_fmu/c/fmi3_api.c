/*
 * FMI 3.0 co-simulation API of an HP-AMD FMU: a second thin layer over the
 * shared instance (hpamd_instance.h), as fmi2_api.c.  It owns what is FMI
 * 3.0's: the log callback, the instantiation token and resource path, the
 * independent variable `time`, value counts, fmi3DoStep's flags, and a
 * refusal for every function of event mode, clocks, model exchange and
 * scheduled execution (FMI 3.0 requires every function to be exported).
 * The model is chosen at compile time, as for FMI 2.0 (hpamd_model.h or
 * -DHPAMD_MODEL_OPS=...).
 */
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "hpamd_instance.h"

#ifndef HPAMD_MODEL_OPS
#include "hpamd_model.h"
#endif
#ifndef HPAMD_MODEL_OPS
#error "define HPAMD_MODEL_OPS (hpamd_controller_ops or hpamd_structure_ops)"
#endif
#define OPS (&HPAMD_MODEL_OPS)
/* FMI 3.0's independent variable `time`, after the model's variables (13 for
 * the paper's controller, 18 for its structure). */
#define TIME_VR(c) (hpamd_variable_count(c))

typedef struct {
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} callbacks;

/* FMI 3.0's logger takes the text as is (not printf-like). */
static void emit(void *layer, int status, const char *category, const char *instance,
                 const char *message) {
    const callbacks *cb = (const callbacks *)layer;
    (void)instance;
    if (cb && cb->log) cb->log(cb->env, (fmi3Status)status, category, message);
}

#define BEGIN(c, inst, mask, call)                                                           \
    hpamd_instance *c = hpamd_live(OPS, inst);                                               \
    if (!c) return fmi3Error;                                                                \
    if (!hpamd_allowed(c, mask, call)) return fmi3Error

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

/* --- inquiry, logging ----------------------------------------------------- */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance inst, fmi3Boolean loggingOn, size_t n,
                               const fmi3String categories[]) {
    BEGIN(c, inst, HPAMD_MASK_LOGGING, "fmi3SetDebugLogging");
    (void)n;
    (void)categories;
    hpamd_set_logging(c, loggingOn != fmi3False);
    return fmi3OK;
}

/* --- creation and destruction --------------------------------------------- */
fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    callbacks cb;
    hpamd_instance *c = NULL;
    char *path = NULL, text[256];
    const char *name = instanceName ? instanceName : "";
    (void)visible;
    (void)earlyReturnAllowed; /* steps never return early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate; /* no intermediate variables */
    cb.env = instanceEnvironment;
    cb.log = logMessage;
    if (eventModeUsed) {
        snprintf(text, sizeof text, "%s: this FMU has no event mode (hasEventMode is false): "
                 "instantiate it with eventModeUsed = false", OPS->name);
        emit(&cb, HPAMD_ERROR, "logStatusError", name, text);
    } else if (nRequiredIntermediateVariables > 0) {
        snprintf(text, sizeof text, "%s: this FMU provides no intermediate variables",
                 OPS->name);
        emit(&cb, HPAMD_ERROR, "logStatusError", name, text);
    } else if (!(path = folder_path(resourcePath))) {
        snprintf(text, sizeof text, "%s: no resourcePath", OPS->name);
        emit(&cb, HPAMD_ERROR, "logStatusError", name, text);
    } else {
        c = hpamd_instantiate(OPS, name, instantiationToken, "instantiation token", path,
                              loggingOn != fmi3False, emit, &cb, sizeof cb);
    }
    free(path);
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

void fmi3FreeInstance(fmi3Instance inst) { hpamd_free(hpamd_live(OPS, inst)); }

/* --- initialisation, termination, reset ------------------------------------ */
fmi3Status fmi3EnterInitializationMode(fmi3Instance inst, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    BEGIN(c, inst, HPAMD_MASK_ENTER_INITIALIZATION, "fmi3EnterInitializationMode");
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    hpamd_setup(c, startTime);
    return (fmi3Status)hpamd_enter_initialization(c);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance inst) {
    BEGIN(c, inst, HPAMD_MASK_EXIT_INITIALIZATION, "fmi3ExitInitializationMode");
    return (fmi3Status)hpamd_exit_initialization(c);
}

fmi3Status fmi3EnterEventMode(fmi3Instance inst) {
    BEGIN(c, inst, HPAMD_ANY_STATE, "fmi3EnterEventMode");
    return (fmi3Status)hpamd_error(c, "fmi3EnterEventMode: this FMU has no event mode");
}

fmi3Status fmi3Terminate(fmi3Instance inst) {
    BEGIN(c, inst, HPAMD_MASK_TERMINATE, "fmi3Terminate");
    return (fmi3Status)hpamd_terminate(c);
}

fmi3Status fmi3Reset(fmi3Instance inst) {
    hpamd_instance *c = hpamd_live(OPS, inst);
    if (!c) return fmi3Error;
    return (fmi3Status)hpamd_reset(c);
}

/* --- getting and setting values ------------------------------------------- */
/* Every variable is a scalar: one value per value reference. */
#define CHECK_ARRAYS(c, vr, nvr, values, nvalues)                                            \
    do {                                                                                     \
        if ((nvr) > 0 && (!(vr) || !(values)))                                               \
            return (fmi3Status)hpamd_error(c, "null value array");                          \
        if ((nvalues) != (nvr))                                                              \
            return (fmi3Status)hpamd_error(c, "%u values for %u value references (every "    \
                                           "variable is a scalar)", (unsigned)(nvalues),     \
                                           (unsigned)(nvr));                                 \
    } while (0)

fmi3Status fmi3GetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    size_t i;
    BEGIN(c, inst, HPAMD_MASK_GET, "fmi3GetFloat64");
    CHECK_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; ++i) {
        if (vr[i] == TIME_VR(c)) values[i] = hpamd_last_time(c);
        else if (hpamd_get_real(c, vr[i], &values[i]) != HPAMD_OK) return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    size_t i;
    int worst = HPAMD_OK, s;
    BEGIN(c, inst, HPAMD_MASK_SET, "fmi3SetFloat64");
    CHECK_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; ++i) {
        if (vr[i] == TIME_VR(c))
            s = hpamd_error(c, "time is the independent variable and cannot be set");
        else
            s = hpamd_set_real(c, vr[i], values[i]);
        if (s > worst) worst = s;
    }
    return (fmi3Status)worst;
}

fmi3Status fmi3GetBoolean(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Boolean values[], size_t nValues) {
    size_t i;
    int v;
    BEGIN(c, inst, HPAMD_MASK_GET, "fmi3GetBoolean");
    CHECK_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; ++i) {
        if (hpamd_get_boolean(c, vr[i], &v) != HPAMD_OK) return fmi3Error;
        values[i] = v ? fmi3True : fmi3False;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t nValues) {
    size_t i;
    int worst = HPAMD_OK, s;
    BEGIN(c, inst, HPAMD_MASK_SET, "fmi3SetBoolean");
    CHECK_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; ++i)
        if ((s = hpamd_set_boolean(c, vr[i], values[i] != fmi3False)) > worst) worst = s;
    return (fmi3Status)worst;
}

fmi3Status fmi3GetString(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                         fmi3String values[], size_t nValues) {
    size_t i;
    BEGIN(c, inst, HPAMD_MASK_GET, "fmi3GetString");
    CHECK_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; ++i)
        if (hpamd_get_string(c, vr[i], &values[i]) != HPAMD_OK) return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String values[], size_t nValues) {
    size_t i;
    int worst = HPAMD_OK, s;
    BEGIN(c, inst, HPAMD_MASK_SET, "fmi3SetString");
    CHECK_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; ++i)
        if ((s = hpamd_set_string(c, vr[i], values[i])) > worst) worst = s;
    return (fmi3Status)worst;
}

/* Types these FMUs have no variable of: any value reference is unknown. */
static fmi3Status no_variable(fmi3Instance inst, const char *type,
                              const fmi3ValueReference vr[], size_t nvr) {
    hpamd_instance *c = hpamd_live(OPS, inst);
    if (!c) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    return (fmi3Status)hpamd_unknown(c, type, vr ? (unsigned)vr[0] : 0u);
}

#define NO_VARIABLES(TYPE, CTYPE)                                                            \
    fmi3Status fmi3Get##TYPE(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,  \
                             CTYPE values[], size_t nValues) {                              \
        (void)values;                                                                        \
        (void)nValues;                                                                       \
        return no_variable(inst, #TYPE, vr, nvr);                                            \
    }                                                                                        \
    fmi3Status fmi3Set##TYPE(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,  \
                             const CTYPE values[], size_t nValues) {                        \
        (void)values;                                                                        \
        (void)nValues;                                                                       \
        return no_variable(inst, #TYPE, vr, nvr);                                            \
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
    (void)valueSizes; (void)values; (void)nValues;
    return no_variable(inst, "Binary", vr, nvr);
}

fmi3Status fmi3SetBinary(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueSizes; (void)values; (void)nValues;
    return no_variable(inst, "Binary", vr, nvr);
}

fmi3Status fmi3GetClock(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
    (void)values;
    return no_variable(inst, "Clock", vr, nvr);
}

fmi3Status fmi3SetClock(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
    (void)values;
    return no_variable(inst, "Clock", vr, nvr);
}

/* --- dependencies: ModelStructure says it all (no output depends on an input
 * of the same step); the functions report the same, for every output. ------ */
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance inst, fmi3ValueReference vr,
                                               size_t *nDependencies) {
    BEGIN(c, inst, HPAMD_ANY_STATE, "fmi3GetNumberOfVariableDependencies");
    if (!nDependencies)
        return (fmi3Status)hpamd_error(c, "fmi3GetNumberOfVariableDependencies: null pointer");
    if (vr != TIME_VR(c) && hpamd_variable_type(c, vr) < 0)
        return (fmi3Status)hpamd_error(c, "fmi3GetNumberOfVariableDependencies: unknown value "
                                       "reference");
    *nDependencies = 0;
    return fmi3OK;
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance inst, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    BEGIN(c, inst, HPAMD_ANY_STATE, "fmi3GetVariableDependencies");
    (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    if (dependent != TIME_VR(c) && hpamd_variable_type(c, dependent) < 0)
        return (fmi3Status)hpamd_error(c, "fmi3GetVariableDependencies: unknown value "
                                       "reference");
    if (nDependencies != 0)
        return (fmi3Status)hpamd_error(c, "fmi3GetVariableDependencies: no variable has "
                                       "dependencies");
    return fmi3OK;
}

/* --- FMU states ------------------------------------------------------------- */
fmi3Status fmi3GetFMUState(fmi3Instance inst, fmi3FMUState *state) {
    BEGIN(c, inst, HPAMD_MASK_FMU_STATE, "fmi3GetFMUState");
    return (fmi3Status)hpamd_get_state(c, state, "fmi3GetFMUState");
}

fmi3Status fmi3SetFMUState(fmi3Instance inst, fmi3FMUState state) {
    BEGIN(c, inst, HPAMD_MASK_FMU_STATE, "fmi3SetFMUState");
    return (fmi3Status)hpamd_set_state(c, state, "fmi3SetFMUState");
}

fmi3Status fmi3FreeFMUState(fmi3Instance inst, fmi3FMUState *state) {
    BEGIN(c, inst, HPAMD_MASK_FMU_STATE, "fmi3FreeFMUState");
    return (fmi3Status)hpamd_free_state(c, state, "fmi3FreeFMUState");
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance inst, fmi3FMUState state, size_t *size) {
    BEGIN(c, inst, HPAMD_MASK_FMU_STATE, "fmi3SerializedFMUStateSize");
    return (fmi3Status)hpamd_serialized_size(c, state, size, "fmi3SerializedFMUStateSize");
}

fmi3Status fmi3SerializeFMUState(fmi3Instance inst, fmi3FMUState state, fmi3Byte bytes[],
                                 size_t size) {
    BEGIN(c, inst, HPAMD_MASK_FMU_STATE, "fmi3SerializeFMUState");
    return (fmi3Status)hpamd_serialize(c, state, (unsigned char *)bytes, size,
                                       "fmi3SerializeFMUState");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance inst, const fmi3Byte bytes[], size_t size,
                                   fmi3FMUState *state) {
    BEGIN(c, inst, HPAMD_MASK_FMU_STATE, "fmi3DeserializeFMUState");
    return (fmi3Status)hpamd_deserialize(c, (const unsigned char *)bytes, size, state,
                                         "fmi3DeserializeFMUState");
}

/* --- what these FMUs do not provide ----------------------------------------- */
#define NOT_PROVIDED(inst, what)                                                             \
    do {                                                                                     \
        BEGIN(c, inst, HPAMD_ANY_STATE, what);                                               \
        return (fmi3Status)hpamd_error(c, "%s is not provided by this FMU", what);          \
    } while (0)

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance inst, const fmi3ValueReference u[],
                                        size_t nu, const fmi3ValueReference k[], size_t nk,
                                        const fmi3Float64 seed[], size_t nseed,
                                        fmi3Float64 sensitivity[], size_t nsens) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)nseed; (void)sensitivity;
    (void)nsens;
    NOT_PROVIDED(inst, "fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance inst, const fmi3ValueReference u[],
                                    size_t nu, const fmi3ValueReference k[], size_t nk,
                                    const fmi3Float64 seed[], size_t nseed,
                                    fmi3Float64 sensitivity[], size_t nsens) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)nseed; (void)sensitivity;
    (void)nsens;
    NOT_PROVIDED(inst, "fmi3GetAdjointDerivative");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance inst) {
    NOT_PROVIDED(inst, "configuration mode (no structural parameters)");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance inst) {
    NOT_PROVIDED(inst, "configuration mode (no structural parameters)");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier q[]) {
    (void)intervals; (void)q;
    return no_variable(inst, "Clock", vr, nvr);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance inst, const fmi3ValueReference vr[],
                                   size_t nvr, fmi3UInt64 counters[], fmi3UInt64 res[],
                                   fmi3IntervalQualifier q[]) {
    (void)counters; (void)res; (void)q;
    return no_variable(inst, "Clock", vr, nvr);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[]) {
    (void)shifts;
    return no_variable(inst, "Clock", vr, nvr);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 res[]) {
    (void)counters; (void)res;
    return no_variable(inst, "Clock", vr, nvr);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[]) {
    (void)intervals;
    return no_variable(inst, "Clock", vr, nvr);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance inst, const fmi3ValueReference vr[],
                                   size_t nvr, const fmi3UInt64 counters[],
                                   const fmi3UInt64 res[]) {
    (void)counters; (void)res;
    return no_variable(inst, "Clock", vr, nvr);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[]) {
    (void)shifts;
    return no_variable(inst, "Clock", vr, nvr);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 res[]) {
    (void)counters; (void)res;
    return no_variable(inst, "Clock", vr, nvr);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance inst) {
    NOT_PROVIDED(inst, "fmi3EvaluateDiscreteStates (no event mode)");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance inst, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsChanged, fmi3Boolean *valuesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsChanged;
    (void)valuesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    NOT_PROVIDED(inst, "fmi3UpdateDiscreteStates (no event mode)");
}

/* Model exchange: never instantiated as such. */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance inst) {
    NOT_PROVIDED(inst, "model exchange");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance inst, fmi3Boolean noSetPrior,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    (void)noSetPrior; (void)enterEventMode; (void)terminateSimulation;
    NOT_PROVIDED(inst, "model exchange");
}

fmi3Status fmi3SetTime(fmi3Instance inst, fmi3Float64 time) {
    (void)time;
    NOT_PROVIDED(inst, "model exchange");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance inst, const fmi3Float64 x[], size_t nx) {
    (void)x; (void)nx;
    NOT_PROVIDED(inst, "model exchange");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance inst, fmi3Float64 dx[], size_t nx) {
    (void)dx; (void)nx;
    NOT_PROVIDED(inst, "model exchange");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance inst, fmi3Float64 z[], size_t nz) {
    (void)z; (void)nz;
    NOT_PROVIDED(inst, "model exchange");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance inst, fmi3Float64 x[], size_t nx) {
    (void)x; (void)nx;
    NOT_PROVIDED(inst, "model exchange");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance inst, fmi3Float64 n[], size_t nx) {
    (void)n; (void)nx;
    NOT_PROVIDED(inst, "model exchange");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance inst, size_t *nz) {
    (void)nz;
    NOT_PROVIDED(inst, "model exchange");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance inst, size_t *nx) {
    (void)nx;
    NOT_PROVIDED(inst, "model exchange");
}

/* --- stepping -------------------------------------------------------------- */
fmi3Status fmi3EnterStepMode(fmi3Instance inst) {
    NOT_PROVIDED(inst, "fmi3EnterStepMode (no event mode: the FMU is in step mode after "
                    "initialisation)");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance inst, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues;
    NOT_PROVIDED(inst, "output derivatives (maxOutputDerivativeOrder is 0)");
}

fmi3Status fmi3DoStep(fmi3Instance inst, fmi3Float64 t, fmi3Float64 h,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    int status;
    BEGIN(c, inst, HPAMD_MASK_DO_STEP, "fmi3DoStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return (fmi3Status)hpamd_error(c, "fmi3DoStep: null output pointer");
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    status = hpamd_do_step(c, t, h);
    *lastSuccessfulTime = hpamd_last_time(c);
    return (fmi3Status)status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance inst, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    NOT_PROVIDED(inst, "scheduled execution");
}
