/*
 * FMI 2.0 co-simulation API of an HP-AMD FMU: a thin layer over the shared
 * instance (hpamd_instance.h).  It owns only what is FMI 2.0's: the
 * callbacks, the resource URI, the types and the names of its functions.
 * The model is chosen at compile time, by hpamd_model.h (written by the
 * build into each FMU's sources/) or on the command line:
 *
 *   -DHPAMD_MODEL_OPS=hpamd_controller_ops   (HPAMDController)
 *   -DHPAMD_MODEL_OPS=hpamd_structure_ops    (HPAMDStructure)
 */
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "hpamd_instance.h"

#ifndef HPAMD_MODEL_OPS
#include "hpamd_model.h"
#endif
#ifndef HPAMD_MODEL_OPS
#error "define HPAMD_MODEL_OPS (hpamd_controller_ops or hpamd_structure_ops)"
#endif

#define OPS (&HPAMD_MODEL_OPS)
#ifdef _WIN32
#define ON_WINDOWS 1
#else
#define ON_WINDOWS 0
#endif

/* The host's logger is printf-like: the text goes with every '%' doubled. */
static void emit(void *layer, int status, const char *category, const char *instance,
                 const char *message) {
    const fmi2CallbackFunctions *cb = (const fmi2CallbackFunctions *)layer;
    char buf[2048];
    size_t i, k = 0;
    if (!cb || !cb->logger) return;
    for (i = 0; message[i] && k + 2 < sizeof buf; ++i) {
        if (message[i] == '%') buf[k++] = '%';
        buf[k++] = message[i];
    }
    buf[k] = '\0';
    cb->logger(cb->componentEnvironment, instance, (fmi2Status)status, category, buf);
}

#define BEGIN(c, comp, mask, call)                                                           \
    hpamd_instance *c = hpamd_live(OPS, comp);                                               \
    if (!c) return fmi2Error;                                                                \
    if (!hpamd_allowed(c, mask, call)) return fmi2Error

#define CHECK_ARRAYS(c, vr, nvr, values)                                                     \
    if ((nvr) > 0 && (!(vr) || !(values))) return (fmi2Status)hpamd_error(c, "null value array")

/* --- inquiry, logging ----------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t n,
                               const fmi2String categories[]) {
    BEGIN(c, comp, HPAMD_MASK_LOGGING, "fmi2SetDebugLogging");
    (void)n;
    (void)categories;
    hpamd_set_logging(c, loggingOn != fmi2False);
    return fmi2OK;
}

/* --- creation and destruction --------------------------------------------- */
fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    fmi2CallbackFunctions cb;
    hpamd_instance *c = NULL;
    char *path = NULL;
    const char *name = instanceName ? instanceName : "";
    (void)visible;
    memset(&cb, 0, sizeof cb);
    if (functions) cb = *functions;
    if (fmuType != fmi2CoSimulation)
        emit(&cb, HPAMD_ERROR, "logStatusError", name, "this FMU supports co-simulation only");
    else if (!(path = hpamd_uri_path(fmuResourceLocation, ON_WINDOWS)))
        emit(&cb, HPAMD_ERROR, "logStatusError", name, "fmuResourceLocation is missing, or a "
             "file URI with a host (only Windows opens those)");
    else
        c = hpamd_instantiate(OPS, name, fmuGUID, "GUID", path, loggingOn != fmi2False, emit,
                              &cb, sizeof cb);
    free(path);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) { hpamd_free(hpamd_live(OPS, comp)); }

/* --- initialisation, termination, reset ------------------------------------ */
fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    BEGIN(c, comp, HPAMD_MASK_SETUP_EXPERIMENT, "fmi2SetupExperiment");
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    return (fmi2Status)hpamd_setup(c, startTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    BEGIN(c, comp, HPAMD_MASK_ENTER_INITIALIZATION, "fmi2EnterInitializationMode");
    return (fmi2Status)hpamd_enter_initialization(c);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    BEGIN(c, comp, HPAMD_MASK_EXIT_INITIALIZATION, "fmi2ExitInitializationMode");
    return (fmi2Status)hpamd_exit_initialization(c);
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    BEGIN(c, comp, HPAMD_MASK_TERMINATE, "fmi2Terminate");
    return (fmi2Status)hpamd_terminate(c);
}

fmi2Status fmi2Reset(fmi2Component comp) {
    hpamd_instance *c = hpamd_live(OPS, comp);
    if (!c) return fmi2Error;
    return (fmi2Status)hpamd_reset(c);
}

/* --- getting and setting values ------------------------------------------- */
fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    size_t i;
    BEGIN(c, comp, HPAMD_MASK_GET, "fmi2GetReal");
    CHECK_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; ++i)
        if (hpamd_get_real(c, vr[i], &value[i]) != HPAMD_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    size_t i;
    int worst = HPAMD_OK, s;
    BEGIN(c, comp, HPAMD_MASK_SET, "fmi2SetReal");
    CHECK_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; ++i)
        if ((s = hpamd_set_real(c, vr[i], value[i])) > worst) worst = s;
    return (fmi2Status)worst;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    BEGIN(c, comp, HPAMD_MASK_GET, "fmi2GetInteger");
    CHECK_ARRAYS(c, vr, nvr, value);
    return nvr == 0 ? fmi2OK : (fmi2Status)hpamd_unknown(c, "Integer", vr[0]);
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    BEGIN(c, comp, HPAMD_MASK_SET, "fmi2SetInteger");
    CHECK_ARRAYS(c, vr, nvr, value);
    return nvr == 0 ? fmi2OK : (fmi2Status)hpamd_unknown(c, "Integer", vr[0]);
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    size_t i;
    int v;
    BEGIN(c, comp, HPAMD_MASK_GET, "fmi2GetBoolean");
    CHECK_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; ++i) {
        if (hpamd_get_boolean(c, vr[i], &v) != HPAMD_OK) return fmi2Error;
        value[i] = v ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    size_t i;
    int worst = HPAMD_OK, s;
    BEGIN(c, comp, HPAMD_MASK_SET, "fmi2SetBoolean");
    CHECK_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; ++i)
        if ((s = hpamd_set_boolean(c, vr[i], value[i] != fmi2False)) > worst) worst = s;
    return (fmi2Status)worst;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    size_t i;
    BEGIN(c, comp, HPAMD_MASK_GET, "fmi2GetString");
    CHECK_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; ++i)
        if (hpamd_get_string(c, vr[i], &value[i]) != HPAMD_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    size_t i;
    int worst = HPAMD_OK, s;
    BEGIN(c, comp, HPAMD_MASK_SET, "fmi2SetString");
    CHECK_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; ++i)
        if ((s = hpamd_set_string(c, vr[i], value[i])) > worst) worst = s;
    return (fmi2Status)worst;
}

/* --- FMU states ------------------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    BEGIN(c, comp, HPAMD_MASK_FMU_STATE, "fmi2GetFMUstate");
    return (fmi2Status)hpamd_get_state(c, state, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    BEGIN(c, comp, HPAMD_MASK_FMU_STATE, "fmi2SetFMUstate");
    return (fmi2Status)hpamd_set_state(c, state, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    BEGIN(c, comp, HPAMD_MASK_FMU_STATE, "fmi2FreeFMUstate");
    return (fmi2Status)hpamd_free_state(c, state, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    BEGIN(c, comp, HPAMD_MASK_FMU_STATE, "fmi2SerializedFMUstateSize");
    return (fmi2Status)hpamd_serialized_size(c, state, size, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size) {
    BEGIN(c, comp, HPAMD_MASK_FMU_STATE, "fmi2SerializeFMUstate");
    return (fmi2Status)hpamd_serialize(c, state, (unsigned char *)bytes, size,
                                       "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    BEGIN(c, comp, HPAMD_MASK_FMU_STATE, "fmi2DeSerializeFMUstate");
    return (fmi2Status)hpamd_deserialize(c, (const unsigned char *)bytes, size, state,
                                         "fmi2DeSerializeFMUstate");
}

/* --- what these FMUs do not provide ----------------------------------------- */
#define NOT_PROVIDED(comp, what)                                                             \
    BEGIN(c, comp, HPAMD_ANY_STATE, what);                                                   \
    return (fmi2Status)hpamd_error(c, "%s", what)

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    NOT_PROVIDED(comp, "directional derivatives are not provided");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    NOT_PROVIDED(comp, "inputs are held over each step (canInterpolateInputs is false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    NOT_PROVIDED(comp, "output derivatives are not provided (maxOutputDerivativeOrder is 0)");
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    NOT_PROVIDED(comp, "fmi2CancelStep: steps are never asynchronous");
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    NOT_PROVIDED(comp, "fmi2GetStatus: steps are never asynchronous");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s,
                                fmi2Integer *value) {
    (void)s; (void)value;
    NOT_PROVIDED(comp, "fmi2GetIntegerStatus: no integer status");
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    NOT_PROVIDED(comp, "fmi2GetStringStatus: no string status");
}

/* --- stepping -------------------------------------------------------------- */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    BEGIN(c, comp, HPAMD_MASK_DO_STEP, "fmi2DoStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)hpamd_do_step(c, t, h);
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    BEGIN(c, comp, HPAMD_MASK_STATUS, "fmi2GetRealStatus");
    if (s != fmi2LastSuccessfulTime || !value)
        return (fmi2Status)hpamd_error(c, "fmi2GetRealStatus: only fmi2LastSuccessfulTime");
    *value = hpamd_last_time(c);
    return fmi2OK;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s,
                                fmi2Boolean *value) {
    BEGIN(c, comp, HPAMD_MASK_STATUS, "fmi2GetBooleanStatus");
    if (s != fmi2Terminated || !value)
        return (fmi2Status)hpamd_error(c, "fmi2GetBooleanStatus: only fmi2Terminated");
    *value = fmi2False;
    return fmi2OK;
}
