/*
 * A minimal non-Python FMI 2.0 co-simulation host for the HP-AMD FMUs, with
 * nothing but libc, libdl and libm (cc -O2 -o fmu_host fmu_host.c -ldl -lm).
 *
 * One FMU (the structure): a constant actuator force and no ground motion for
 * `steps` steps of `h` seconds; prints the roof displacement every 100 steps.
 *
 *   fmu_host UNZIPPED_DIR MODEL_IDENTIFIER GUID [steps] [h] [force]
 *
 * The loop (controller and structure, Jacobi: both step from t_j with the
 * other's outputs at t_j): ground accelerations (m/s2), one per line on
 * stdin, each held over one step; prints, after each step, t, the roof
 * displacement, the roof absolute acceleration, the AMD stroke and the force.
 *
 *   fmu_host --loop CONTROLLER_DIR CONTROLLER_GUID STRUCTURE_DIR STRUCTURE_GUID h
 *
 * With a last argument `bits` the values are printed as the 16 hexadecimal
 * digits of their IEEE 754 bits, so that runs on two platforms can be compared
 * exactly (make crosscheck).
 *
 * The native FMUs need nothing else.  A pythonfmu FMU's binary does not link
 * libpython: the host process must provide it (LD_PRELOAD), and the embedded
 * interpreter must find numpy (PYTHONPATH); see docs/FMU.md.
 *
 * Built for Windows too (zig cc -target x86_64-windows-gnu): the DLL is
 * loaded by its wide-character (UTF-8 decoded) path, and the resource
 * location is a file URI with the drive letter ("file:///Z:/...").
 */
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#define PLATFORM "win64"
#define SUFFIX ".dll"
static void *load_library(const char *path) {
    wchar_t wide[4096];
    if (!MultiByteToWideChar(CP_UTF8, 0, path, -1, wide, 4096)) return NULL;
    return (void *)LoadLibraryW(wide);
}
static void *symbol(void *lib, const char *name) {
    return (void *)GetProcAddress((HMODULE)lib, name);
}
static const char *load_error(void) { return "LoadLibraryW failed"; }
#include <shellapi.h>
/* The arguments in UTF-8 (main's argv is in the ANSI code page). */
static char **utf8_arguments(int *argc) {
    wchar_t **wide = CommandLineToArgvW(GetCommandLineW(), argc);
    char **out = (char **)calloc((size_t)*argc + 1, sizeof *out);
    int i;
    for (i = 0; wide && out && i < *argc; ++i) {
        int n = WideCharToMultiByte(CP_UTF8, 0, wide[i], -1, NULL, 0, NULL, NULL);
        out[i] = (char *)malloc((size_t)n);
        WideCharToMultiByte(CP_UTF8, 0, wide[i], -1, out[i], n, NULL, NULL);
    }
    return out;
}
#else
#include <dlfcn.h>
#include <unistd.h>
#if defined(__aarch64__)
#define PLATFORM "aarch64-linux"
#else
#define PLATFORM "linux64"
#endif
#define SUFFIX ".so"
static void *load_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *symbol(void *lib, const char *name) { return dlsym(lib, name); }
static const char *load_error(void) { return dlerror(); }
#endif

/* The end of a run that went well.  pythonfmu 0.7's library (the python
 * kind) frees its interpreter state twice when the process exits normally: a
 * static destructor, then its unload hook (PythonFMU issue 228; its library
 * cannot be unloaded, so dlclose does not help).  That aborts in free() after
 * every result is written.  Every instance is freed by now: leave without
 * the exit handlers.  The native FMUs need none of this. */
static int finish(void) {
    fflush(stdout);
    fflush(stderr);
#ifdef _WIN32
    return 0; /* DllMain's detach runs in the right order on Windows */
#else
    _exit(0);
#endif
}

/* The resource location of the folder `dir`: a file URI, non-ASCII bytes and
 * spaces percent-encoded as RFC 3986 asks. */
static int resource_uri(char *uri, size_t cap, const char *folder) {
    /* A URI names an absolute folder: a relative one is resolved first. */
    char dir[4096];
#ifdef _WIN32
    if (!_fullpath(dir, folder, sizeof dir)) {
#else
    if (!realpath(folder, dir)) {
#endif
        fprintf(stderr, "%s: not an unpacked FMU folder\n", folder);
        return 1;
    }
    size_t k = (size_t)snprintf(uri, cap, "file://%s", dir[0] && dir[1] == ':' ? "/" : "");
    const unsigned char *p;
    for (p = (const unsigned char *)dir; *p && k + 4 < cap; ++p) {
        if (*p >= 0x80 || *p == ' ' || *p == '%')
            k += (size_t)snprintf(uri + k, cap - k, "%%%02X", *p);
        else
            uri[k++] = *p == '\\' ? '/' : (char)*p;
    }
    snprintf(uri + k, cap - k, "/resources");
    return 0;
}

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
    type name = (type)symbol(lib, #name);                                      \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 2; }

typedef fmi2Component (*inst_t)(const char *, int, const char *, const char *,
                                const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*setup_t)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                              fmi2Real);
typedef fmi2Status (*comp_t)(fmi2Component);
typedef fmi2Status (*real_t)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*step_t)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef void (*free_t)(fmi2Component);

/* One loaded and initialised FMU. */
typedef struct {
    fmi2Component c;
    real_t set, get;
    step_t step;
    comp_t terminate;
    free_t free;
} fmu;

static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static int open_fmu(fmu *f, const char *dir, const char *id, const char *guid) {
    char path[4096], uri[4096];
    void *lib;
    snprintf(path, sizeof path, "%s/binaries/" PLATFORM "/%s" SUFFIX, dir, id);
    if (resource_uri(uri, sizeof uri, dir)) return 1;
    lib = load_library(path);
    if (!lib) {
        fprintf(stderr, "loading %s failed: %s\n", path, load_error());
        return 1;
    }
    LOAD(inst_t, fmi2Instantiate)
    LOAD(setup_t, fmi2SetupExperiment)
    LOAD(comp_t, fmi2EnterInitializationMode)
    LOAD(comp_t, fmi2ExitInitializationMode)
    LOAD(comp_t, fmi2Terminate)
    LOAD(real_t, fmi2SetReal)
    LOAD(real_t, fmi2GetReal)
    LOAD(step_t, fmi2DoStep)
    LOAD(free_t, fmi2FreeInstance)
    f->c = fmi2Instantiate(id, 1 /* fmi2CoSimulation */, guid, uri, &callbacks, 0, 1);
    if (!f->c) { fprintf(stderr, "fmi2Instantiate of %s failed\n", id); return 1; }
    if (fmi2SetupExperiment(f->c, 0, 0.0, 0.0, 0, 0.0) || fmi2EnterInitializationMode(f->c) ||
        fmi2ExitInitializationMode(f->c)) {
        fprintf(stderr, "initialisation of %s failed\n", id);
        return 1;
    }
    f->set = fmi2SetReal;
    f->get = fmi2GetReal;
    f->step = fmi2DoStep;
    f->terminate = fmi2Terminate;
    f->free = fmi2FreeInstance;
    return 0;
}

/* Value references (see each modelDescription.xml). */
static const fmi2ValueReference S_IN[2] = {0, 1};          /* actuator_force, ground_acc. */
static const fmi2ValueReference S_OUT[5] = {2, 3, 4, 5, 7}; /* v_5, v_a, x_5, roof acc., stroke */
static const fmi2ValueReference C_IN[2] = {0, 1};          /* roof_velocity, amd_velocity */
static const fmi2ValueReference C_OUT[1] = {2};            /* actuator_force */

/* The 16 hexadecimal digits of x's bits. */
static void print_bits(double x) {
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    printf(" %08lx%08lx", (unsigned long)(b >> 32), (unsigned long)(b & 0xffffffffu));
}

static int run_loop(char **argv, int bits) {
    fmu ctrl, st;
    double h = atof(argv[6]), t = 0.0, w, y[5] = {0}, force = 0.0, u[2], v[2];
    long j = 0;
    if (open_fmu(&ctrl, argv[2], "HPAMDController", argv[3]) ||
        open_fmu(&st, argv[4], "HPAMDStructure", argv[5]))
        return 1;
    while (scanf("%lf", &w) == 1) {
        t = j * h;
        u[0] = force;
        u[1] = w;
        v[0] = y[0];
        v[1] = y[1];
        /* fmi2Warning (1) is a step taken: only a discard or worse stops the run. */
        if (st.set(st.c, S_IN, 2, u) > 1 || ctrl.set(ctrl.c, C_IN, 2, v) > 1 ||
            st.step(st.c, t, h, 1) > 1 || ctrl.step(ctrl.c, t, h, 1) > 1 ||
            st.get(st.c, S_OUT, 5, y) > 1 || ctrl.get(ctrl.c, C_OUT, 1, &force) > 1) {
            fprintf(stderr, "step %ld failed\n", j);
            return 1;
        }
        ++j;
        if (bits) {
            printf("%ld", j);
            print_bits(y[2]);
            print_bits(y[3]);
            print_bits(y[4]);
            print_bits(force);
            printf("\n");
        } else {
            printf("%.17g %.17g %.17g %.17g %.17g\n", j * h, y[2], y[3], y[4], force);
        }
    }
    st.terminate(st.c);
    ctrl.terminate(ctrl.c);
    st.free(st.c);
    ctrl.free(ctrl.c);
    return finish();
}

int main(int argc, char **argv) {
#ifdef _WIN32
    argv = utf8_arguments(&argc);
#endif
    if ((argc == 7 || (argc == 8 && strcmp(argv[7], "bits") == 0)) &&
        strcmp(argv[1], "--loop") == 0)
        return run_loop(argv, argc == 8);
    if (argc < 4) {
        fprintf(stderr, "usage: %s UNZIPPED_DIR MODEL_IDENTIFIER GUID [steps] [h] [force]\n"
                "       %s --loop CONTROLLER_DIR CONTROLLER_GUID STRUCTURE_DIR "
                "STRUCTURE_GUID h [bits] < ground_accelerations\n", argv[0], argv[0]);
        return 2;
    }
    const char *dir = argv[1], *id = argv[2], *guid = argv[3];
    int steps = argc > 4 ? atoi(argv[4]) : 1000;
    double h = argc > 5 ? atof(argv[5]) : 1e-3;
    double force = argc > 6 ? atof(argv[6]) : 1000.0;
    char path[4096], uri[4096];
    snprintf(path, sizeof path, "%s/binaries/" PLATFORM "/%s" SUFFIX, dir, id);
    if (resource_uri(uri, sizeof uri, dir)) return 1;
    void *lib = load_library(path);
    if (!lib) {
        fprintf(stderr, "loading %s failed: %s\n", path, load_error());
        return 1;
    }
    LOAD(inst_t, fmi2Instantiate)
    LOAD(setup_t, fmi2SetupExperiment)
    LOAD(comp_t, fmi2EnterInitializationMode)
    LOAD(comp_t, fmi2ExitInitializationMode)
    LOAD(comp_t, fmi2Terminate)
    LOAD(real_t, fmi2SetReal)
    LOAD(real_t, fmi2GetReal)
    LOAD(step_t, fmi2DoStep)
    LOAD(free_t, fmi2FreeInstance)

    fmi2Component c = fmi2Instantiate("structure", 1 /* fmi2CoSimulation */, guid, uri,
                                      &callbacks, 0, 1);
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
    return finish();
}
