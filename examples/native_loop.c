/* Minimal native FMI 2.0 co-simulation loop for the benchmark (examples/benchmark.py builds and runs it).
 *
 *   native_loop BINARY.so GUID RESOURCE_URI STOP STEP CHIRP_DURATION VR_A_B_Z REPEATS VR_OUT... -- PARAM...
 *
 * PARAM is R:vr=value, I:vr=value or B:vr=0|1, set after instantiation (before initialization).
 * Per repeat: instantiate, set parameters, initialize, then for k = 0 .. n-1:
 *   setReal(a_B_z = 9.81 + 8 sin(2 pi (0.1 t + 9.9 t^2 / (2 CHIRP_DURATION)))); doStep(t, STEP); getReal(VR_OUT...)
 * Prints one line per repeat: "loop_s=<wall of the stepping loop> total_s=<with instantiation and init>"
 * and the RMS of the first output minus 0.2 for t >= 1 s and its final value, so the caller can check
 * the run against fmpy's. No FMI headers needed: the few types are declared here (FMI 2.0 ABI).
 * The chirp is gimbal_sweep.scenario.chirp written in C (tests/test_examples.py checks they agree).
 */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef int fmi2Status; /* 0 OK, 1 Warning, 2 Discard, 3 Error, 4 Fatal, 5 Pending */

typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate)(fmi2String, int, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                     fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status (*NoArg)(fmi2Component);
typedef void (*FreeInstance)(fmi2Component);
typedef fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
typedef fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*SetInteger)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Integer *);
typedef fmi2Status (*SetBoolean)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Boolean *);
typedef fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "[%s %d %s] ", name, status, category);
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static void *sym(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (!p) {
        fprintf(stderr, "native_loop: %s not exported: %s\n", name, dlerror());
        exit(2);
    }
    return p;
}

/* The paper's vertical vibration (Sec. IV) over `duration`: gimbal_sweep.scenario.chirp's defaults. */
static double paper_chirp(double t, double duration) {
    return 9.81 + 8.0 * sin(2.0 * M_PI * (0.1 * t + (10.0 - 0.1) * t * t / (2.0 * duration)));
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

#define CHECK(call)                                                                      \
    do {                                                                                 \
        fmi2Status s_ = (call);                                                          \
        if (s_ > 1) {                                                                    \
            fprintf(stderr, "native_loop: %s returned status %d\n", #call, s_);          \
            exit(3);                                                                     \
        }                                                                                \
    } while (0)

int main(int argc, char **argv) {
    if (argc < 10) {
        fprintf(stderr, "usage: %s BINARY.so GUID RESOURCE_URI STOP STEP CHIRP_DURATION VR_A_B_Z REPEATS VR_OUT... -- "
                        "PARAM...\n", argv[0]);
        return 1;
    }
    const char *so = argv[1], *guid = argv[2], *resources = argv[3];
    double stop = atof(argv[4]), h = atof(argv[5]), chirp = atof(argv[6]);
    fmi2ValueReference vr_a = (fmi2ValueReference)strtoul(argv[7], NULL, 10);
    int repeats = atoi(argv[8]);
    fmi2ValueReference vr_out[64];
    size_t n_out = 0;
    int i = 9;
    for (; i < argc && strcmp(argv[i], "--") != 0 && n_out < 64; i++) vr_out[n_out++] = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
    if (i < argc) i++; /* skip "--" */
    int first_param = i;

    void *lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "native_loop: dlopen %s: %s\n", so, dlerror());
        return 2;
    }
    Instantiate instantiate = (Instantiate)sym(lib, "fmi2Instantiate");
    SetupExperiment setup = (SetupExperiment)sym(lib, "fmi2SetupExperiment");
    NoArg enter_init = (NoArg)sym(lib, "fmi2EnterInitializationMode");
    NoArg exit_init = (NoArg)sym(lib, "fmi2ExitInitializationMode");
    NoArg terminate = (NoArg)sym(lib, "fmi2Terminate");
    FreeInstance free_instance = (FreeInstance)sym(lib, "fmi2FreeInstance");
    SetReal set_real = (SetReal)sym(lib, "fmi2SetReal");
    GetReal get_real = (GetReal)sym(lib, "fmi2GetReal");
    SetInteger set_integer = (SetInteger)sym(lib, "fmi2SetInteger");
    SetBoolean set_boolean = (SetBoolean)sym(lib, "fmi2SetBoolean");
    DoStep do_step = (DoStep)sym(lib, "fmi2DoStep");

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    long n = lround(stop / h);
    fmi2Real out[64];

    for (int rep = 0; rep < repeats; rep++) {
        double t0 = now();
        fmi2Component c = instantiate("native", 1 /* fmi2CoSimulation */, guid, resources, &cb, 0, 0);
        if (!c) {
            fprintf(stderr, "native_loop: fmi2Instantiate failed\n");
            return 3;
        }
        for (int j = first_param; j < argc; j++) {
            char type;
            unsigned vr;
            double value;
            if (sscanf(argv[j], "%c:%u=%lf", &type, &vr, &value) != 3) {
                fprintf(stderr, "native_loop: bad parameter %s (want R:vr=value, I:vr=value or B:vr=0|1)\n", argv[j]);
                return 1;
            }
            fmi2ValueReference r = vr;
            if (type == 'R') {
                fmi2Real x = value;
                CHECK(set_real(c, &r, 1, &x));
            } else if (type == 'I') {
                fmi2Integer x = (fmi2Integer)value;
                CHECK(set_integer(c, &r, 1, &x));
            } else {
                fmi2Boolean x = value != 0.0;
                CHECK(set_boolean(c, &r, 1, &x));
            }
        }
        CHECK(setup(c, 0, 0.0, 0.0, 1, stop));
        CHECK(enter_init(c));
        CHECK(exit_init(c));
        double t1 = now();
        double sum2 = 0.0;
        long count = 0;
        for (long k = 0; k < n; k++) {
            double t = k * h;
            fmi2Real a = paper_chirp(t, chirp);
            CHECK(set_real(c, &vr_a, 1, &a));
            CHECK(do_step(c, t, h, 1));
            CHECK(get_real(c, vr_out, n_out, out));
            if ((k + 1) * h >= 1.0 - 1e-12) {
                double e = out[0] - 0.2;
                sum2 += e * e;
                count++;
            }
        }
        double t2 = now();
        CHECK(terminate(c));
        free_instance(c);
        printf("loop_s=%.6f total_s=%.6f steps=%ld rms_out0_minus_0.2=%.9e final_out0=%.12e\n", t2 - t1, now() - t0, n,
               count ? sqrt(sum2 / count) : 0.0, out[0]);
    }
    dlclose(lib);
    return 0;
}
