/*
 * FMI 2.0 co-simulation API of an HP-AMD FMU: a thin layer over the core
 * (hpamd_core.h).  It owns what is FMI 2.0's: the instance and its
 * callbacks, the phases, the resource URI, FMU states, status codes.  The
 * model is chosen at compile time, by hpamd_model.h (written by the build into
 * each FMU's sources/) or on the command line:
 *
 *   -DHPAMD_MODEL_OPS=hpamd_controller_ops   (HPAMDController)
 *   -DHPAMD_MODEL_OPS=hpamd_structure_ops    (HPAMDStructure)
 */
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "hpamd_core.h"

#ifndef HPAMD_MODEL_OPS
#include "hpamd_model.h"
#endif
#ifndef HPAMD_MODEL_OPS
#error "define HPAMD_MODEL_OPS (hpamd_controller_ops or hpamd_structure_ops)"
#endif

#define OPS (&HPAMD_MODEL_OPS)

enum { PH_INSTANTIATED, PH_INIT, PH_STEP, PH_TERMINATED };

#define INSTANCE_TAG 0x48504d49u /* marks a live instance */
#define STATE_TAG 0x48505354u    /* marks an FMU state of this library */

typedef struct {
    uint32_t tag;
    fmi2CallbackFunctions cb;
    char *name;
    char *resources; /* folder path */
    char guid[128];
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
    char buf[2048];
    size_t i, k = 0;
    if (!c || !c->cb.logger) return;
    if (status == HPAMD_OK && !c->logging) return;
    /* The logger is printf-like: pass the text with every '%' doubled. */
    for (i = 0; message[i] && k + 2 < sizeof buf; ++i) {
        if (message[i] == '%') buf[k++] = '%';
        buf[k++] = message[i];
    }
    buf[k] = '\0';
    c->cb.logger(c->cb.componentEnvironment, c->name ? c->name : "", (fmi2Status)status,
                 CATEGORY[status >= 0 && status <= 4 ? status : 3], buf);
}

static instance *live(fmi2Component comp) {
    instance *c = (instance *)comp;
    return (c && c->tag == INSTANCE_TAG) ? c : NULL;
}

#define GET_INSTANCE(c, comp)                                                                \
    instance *c = live(comp);                                                                \
    if (!c) return fmi2Error

static fmi2Status fail(instance *c, const char *what) {
    hpamd_logf(&c->lg, HPAMD_ERROR, "%s: %s", OPS->name, what);
    return fmi2Error;
}

/* "file:///a/b", "file:/a/b", "file://localhost/a/b" -> "/a/b"; "%20" decoded;
 * "file:///C:/x" -> "C:/x" on Windows. */
static char *uri_to_path(const char *uri) {
    const char *p = uri;
    char *out, *q;
    if (!uri) return NULL;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file:///", 8) == 0) p += 7;
    else if (strncmp(p, "file:/", 6) == 0) p += 5;
#ifdef _WIN32
    if (p[0] == '/' && p[1] && p[2] == ':') ++p;
#endif
    out = (char *)malloc(strlen(p) + 1);
    if (!out) return NULL;
    for (q = out; *p; ++p) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            char *end;
            long v = strtol(hex, &end, 16);
            if (*end == '\0') {
                *q++ = (char)v;
                p += 2;
                continue;
            }
        }
        *q++ = *p;
    }
    while (q > out + 1 && q[-1] == '/') --q;
    *q = '\0';
    return out;
}

/* The build's GUID, from the resource file (the binary is shared by builds). */
static int read_guid(instance *c) {
    hpamd_resource *r = hpamd_resource_open(c->resources, &c->lg);
    int status;
    if (!r) return -1;
    status = hpamd_resource_word(r, "guid", c->guid, sizeof c->guid);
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
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t n,
                               const fmi2String categories[]) {
    GET_INSTANCE(c, comp);
    (void)n;
    (void)categories;
    c->logging = loggingOn != fmi2False;
    return fmi2OK;
}

/* --- creation and destruction --------------------------------------------- */
fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    instance *c = (instance *)calloc(1, sizeof *c);
    (void)visible;
    if (!c) return NULL;
    c->tag = INSTANCE_TAG;
    if (functions) c->cb = *functions;
    c->name = (char *)malloc(strlen(instanceName ? instanceName : "") + 1);
    if (c->name) strcpy(c->name, instanceName ? instanceName : "");
    c->logging = loggingOn != fmi2False;
    c->lg.log = forward;
    c->lg.env = c;
    if (fmuType != fmi2CoSimulation) {
        fail(c, "this FMU supports co-simulation only");
        free_instance(c);
        return NULL;
    }
    c->resources = uri_to_path(fmuResourceLocation);
    c->model = calloc(1, OPS->size);
    if (!c->name || !c->model || !c->resources) {
        fail(c, "out of memory or no fmuResourceLocation");
        free_instance(c);
        return NULL;
    }
    if (read_guid(c) != 0) {
        free_instance(c);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, c->guid) != 0) {
        hpamd_logf(&c->lg, HPAMD_ERROR, "%s: GUID %s does not match the FMU's %s", OPS->name,
                   fmuGUID ? fmuGUID : "(null)", c->guid);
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

void fmi2FreeInstance(fmi2Component comp) { free_instance(live(comp)); }

/* --- initialisation, termination, reset ------------------------------------ */
fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    GET_INSTANCE(c, comp);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (c->phase != PH_INSTANTIATED) return fail(c, "fmi2SetupExperiment after initialisation");
    c->start_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    GET_INSTANCE(c, comp);
    if (c->phase != PH_INSTANTIATED) return fail(c, "fmi2EnterInitializationMode twice");
    c->phase = PH_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    int status;
    GET_INSTANCE(c, comp);
    if (c->phase != PH_INIT)
        return fail(c, "fmi2ExitInitializationMode outside initialisation mode");
    status = OPS->initialize(c->model, c->start_time, &c->lg);
    if (status != HPAMD_OK) return (fmi2Status)status;
    c->last_time = c->start_time;
    c->phase = PH_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    GET_INSTANCE(c, comp);
    c->phase = PH_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    GET_INSTANCE(c, comp);
    if (OPS->load(c->model, c->resources, &c->lg) != HPAMD_OK) return fmi2Error;
    c->phase = PH_INSTANTIATED;
    c->start_time = c->last_time = 0.0;
    return fmi2OK;
}

/* --- getting and setting values ------------------------------------------- */
static int setter_phase(const instance *c) {
    return c->phase == PH_INSTANTIATED ? HPAMD_PHASE_INSTANTIATED
           : c->phase == PH_INIT       ? HPAMD_PHASE_INIT
                                       : HPAMD_PHASE_STEP;
}

#define CHECK_ARRAYS(c, vr, nvr, values)                                                     \
    if ((nvr) > 0 && (!(vr) || !(values))) return fail(c, "null value array")

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    size_t i;
    GET_INSTANCE(c, comp);
    CHECK_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; ++i)
        if (OPS->get_real(c->model, vr[i], &value[i], &c->lg) != HPAMD_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    size_t i;
    int worst = HPAMD_OK, s;
    GET_INSTANCE(c, comp);
    CHECK_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; ++i) {
        s = OPS->set_real(c->model, vr[i], value[i], setter_phase(c), &c->lg);
        if (s > worst) worst = s;
    }
    return (fmi2Status)worst;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    GET_INSTANCE(c, comp);
    CHECK_ARRAYS(c, vr, nvr, value);
    if (nvr == 0) return fmi2OK;
    hpamd_logf(&c->lg, HPAMD_ERROR, "%s: unknown Integer value reference %u", OPS->name,
               (unsigned)vr[0]);
    return fmi2Error;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    GET_INSTANCE(c, comp);
    CHECK_ARRAYS(c, vr, nvr, value);
    if (nvr == 0) return fmi2OK;
    hpamd_logf(&c->lg, HPAMD_ERROR, "%s: unknown Integer value reference %u", OPS->name,
               (unsigned)vr[0]);
    return fmi2Error;
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    size_t i;
    int v;
    GET_INSTANCE(c, comp);
    CHECK_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; ++i) {
        if (OPS->get_boolean(c->model, vr[i], &v, &c->lg) != HPAMD_OK) return fmi2Error;
        value[i] = v ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    size_t i;
    int worst = HPAMD_OK, s;
    GET_INSTANCE(c, comp);
    CHECK_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; ++i) {
        s = OPS->set_boolean(c->model, vr[i], value[i] != fmi2False, setter_phase(c), &c->lg);
        if (s > worst) worst = s;
    }
    return (fmi2Status)worst;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    size_t i;
    GET_INSTANCE(c, comp);
    CHECK_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; ++i)
        if (OPS->get_string(c->model, vr[i], &value[i], &c->lg) != HPAMD_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    size_t i;
    int worst = HPAMD_OK, s;
    GET_INSTANCE(c, comp);
    CHECK_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; ++i) {
        s = OPS->set_string(c->model, vr[i], value[i], setter_phase(c), &c->lg);
        if (s > worst) worst = s;
    }
    return (fmi2Status)worst;
}

/* --- FMU states (hpamd_common.c; this layer names the calls) --------------- */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    GET_INSTANCE(c, comp);
    if (!state) return fail(c, "fmi2GetFMUstate: null pointer");
    if (hpamd_state_get(OPS, STATE_TAG, state, c->model) != HPAMD_OK)
        return fail(c, "fmi2GetFMUstate: not a state of this FMU, or out of memory");
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    GET_INSTANCE(c, comp);
    if (hpamd_state_set(OPS, STATE_TAG, state, c->model) != HPAMD_OK)
        return fail(c, "fmi2SetFMUstate: not a state of this FMU");
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    GET_INSTANCE(c, comp);
    if (hpamd_state_free(OPS, STATE_TAG, state) != HPAMD_OK)
        return fail(c, "fmi2FreeFMUstate: not a state of this FMU");
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    GET_INSTANCE(c, comp);
    if (!hpamd_state_is_ours(OPS, STATE_TAG, state) || !size)
        return fail(c, "fmi2SerializedFMUstateSize: bad state");
    *size = hpamd_serialized_size(OPS);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size) {
    int status;
    GET_INSTANCE(c, comp);
    status = hpamd_state_serialize(OPS, STATE_TAG, state, (unsigned char *)bytes, size);
    if (status == HPAMD_STATE_NOT_OURS)
        return fail(c, "fmi2SerializeFMUstate: bad state or buffer");
    if (status != HPAMD_OK) return fail(c, "fmi2SerializeFMUstate: buffer too small");
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    int status;
    GET_INSTANCE(c, comp);
    if (!state) return fail(c, "fmi2DeSerializeFMUstate: null pointer");
    status = hpamd_state_deserialize(OPS, STATE_TAG, (const unsigned char *)bytes, size,
                                     state, &c->lg);
    if (status == HPAMD_STATE_NOT_OURS) return fail(c, "out of memory");
    return status == HPAMD_OK ? fmi2OK : fmi2Error;
}

/* --- what these FMUs do not provide ----------------------------------------- */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    GET_INSTANCE(c, comp);
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return fail(c, "directional derivatives are not provided");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    GET_INSTANCE(c, comp);
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail(c, "inputs are held over each step (canInterpolateInputs is false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    GET_INSTANCE(c, comp);
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail(c, "output derivatives are not provided (maxOutputDerivativeOrder is 0)");
}

/* --- stepping -------------------------------------------------------------- */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    int status;
    GET_INSTANCE(c, comp);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (c->phase != PH_STEP) return fail(c, "fmi2DoStep before fmi2ExitInitializationMode "
                                            "succeeded, or after fmi2Terminate");
    status = OPS->do_step(c->model, t, h, &c->lg);
    if (status == HPAMD_OK) c->last_time = t + h;
    return (fmi2Status)status;
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    GET_INSTANCE(c, comp);
    return fail(c, "fmi2CancelStep: steps are never asynchronous");
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value) {
    GET_INSTANCE(c, comp);
    (void)s;
    (void)value;
    return fail(c, "fmi2GetStatus: steps are never asynchronous");
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    GET_INSTANCE(c, comp);
    if (s != fmi2LastSuccessfulTime || !value) return fail(c, "fmi2GetRealStatus: "
                                                              "only fmi2LastSuccessfulTime");
    *value = c->last_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s,
                                fmi2Integer *value) {
    GET_INSTANCE(c, comp);
    (void)s;
    (void)value;
    return fail(c, "fmi2GetIntegerStatus: no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s,
                                fmi2Boolean *value) {
    GET_INSTANCE(c, comp);
    if (s != fmi2Terminated || !value) return fail(c, "fmi2GetBooleanStatus: only fmi2Terminated");
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value) {
    GET_INSTANCE(c, comp);
    (void)s;
    (void)value;
    return fail(c, "fmi2GetStringStatus: no string status");
}
