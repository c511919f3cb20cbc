/*
 * A minimal non-Python FMI 2.0 co-simulation host for the HP-AMD structure FMU:
 * holds a constant actuator force and zero ground acceleration for `steps`
 * steps of `h` seconds and prints the roof displacement after each 100 steps.
 *
 *   fmu_host UNZIPPED_DIR MODEL_IDENTIFIER GUID [steps] [h] [force]
 *
 * pythonfmu's binary does not link libpython: the host process must provide
 * it (LD_PRELOAD), and the embedded interpreter must find numpy (PYTHONPATH).
 * See docs/FMU.md, "Loading the FMUs in a host that is not Python".
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef int fmi2Status; /* 0 OK, 1 warning, 2 discard, 3 error, 4 fatal */

typedef struct {
    void (*logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} fmi2CallbackFunctions;

static void logger(void *env, const char *name, fmi2Status status, const char *category,
                   const char *message, ...) {
    va_list ap;
    (void)env;
    va_start(ap, message);
    fprintf(stderr, "[%s %s %d] ", name, category, status);
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

#define LOAD(type, name)                                                       \
    type name = (type)dlsym(lib, #name);                                       \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 2; }

int main(int argc, char **argv) {
    if (argc < 4) {
        fprintf(stderr, "usage: %s UNZIPPED_DIR MODEL_IDENTIFIER GUID [steps] [h] [force]\n",
                argv[0]);
        return 2;
    }
    const char *dir = argv[1], *id = argv[2], *guid = argv[3];
    int steps = argc > 4 ? atoi(argv[4]) : 1000;
    double h = argc > 5 ? atof(argv[5]) : 1e-3;
    double force = argc > 6 ? atof(argv[6]) : 1000.0;
    char path[4096], uri[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen failed: %s\n", dlerror());
        return 1;
    }
    typedef fmi2Component (*inst_t)(const char *, int, const char *, const char *,
                                    const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    typedef fmi2Status (*setup_t)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                                  fmi2Real);
    typedef fmi2Status (*comp_t)(fmi2Component);
    typedef fmi2Status (*real_t)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
    typedef fmi2Status (*step_t)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
    typedef void (*free_t)(fmi2Component);
    LOAD(inst_t, fmi2Instantiate)
    LOAD(setup_t, fmi2SetupExperiment)
    LOAD(comp_t, fmi2EnterInitializationMode)
    LOAD(comp_t, fmi2ExitInitializationMode)
    LOAD(comp_t, fmi2Terminate)
    LOAD(real_t, fmi2SetReal)
    LOAD(real_t, fmi2GetReal)
    LOAD(step_t, fmi2DoStep)
    LOAD(free_t, fmi2FreeInstance)

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("structure", 1 /* fmi2CoSimulation */, guid, uri, &cb,
                                      0, 1);
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 1; }
    if (fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) || fmi2EnterInitializationMode(c) ||
        fmi2ExitInitializationMode(c)) {
        fprintf(stderr, "initialisation failed\n");
        return 1;
    }
    /* Value references of HPAMDStructure: 0 actuator_force, 1 ground_acceleration,
       4 roof_displacement (see its modelDescription.xml). */
    const fmi2ValueReference in[2] = {0, 1}, out[1] = {4};
    fmi2Real u[2] = {force, 0.0}, y[1];
    for (int j = 0; j < steps; ++j) {
        if (fmi2SetReal(c, in, 2, u) || fmi2DoStep(c, j * h, h, 1) || fmi2GetReal(c, out, 1, y)) {
            fprintf(stderr, "step %d failed\n", j);
            return 1;
        }
        if ((j + 1) % 100 == 0) printf("%.17g %.17g\n", (j + 1) * h, y[0]);
    }
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    return 0;
}
