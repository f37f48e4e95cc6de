/* Memory and thread harness for the gimbal FMUs' shared library.
 *
 *   harness LIB.so GUID INPUT_VRS OUTPUT_VRS [ITERATIONS [THREADS [RELOADS]]]
 *
 * INPUT_VRS / OUTPUT_VRS: comma-separated Real value references (from modelDescription.xml).
 * Each thread runs ITERATIONS loops of: instantiate, setup, set inputs, init, steps, get/set
 * FMU state, serialize/deserialize (also a corrupted blob, refused), reset, re-init, steps,
 * bad calls (refused), terminate, free. The library is dlopen'ed RELOADS times (dlclose in
 * between, as importers that unload do; 0, the default: load once, never dlclose). Exit code 0 when every check held; run it under
 * valgrind memcheck / helgrind / drd or build it with -fsanitize=address.
 */
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>

#include "fmi2_api.h"

static const char *guid;
static VR in_vr[64], out_vr[64];
static size_t n_in, n_out;
static int iterations = 20;

/* Per-instance environment: counts the messages (formats them, as importers do). */
typedef struct { int messages, errors; } Env;

static void logger(void *env, const char *name, int status, const char *category, const char *fmt, ...) {
    char buf[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    Env *e = env;
    e->messages++;
    if (status >= 3) e->errors++;
    if (!name || !category) { fprintf(stderr, "NULL name or category\n"); abort(); }
}

#define CHECK(cond, ...) do { if (!(cond)) { fprintf(stderr, "harness: check failed (%s:%d): ", __FILE__, __LINE__); \
    fprintf(stderr, __VA_ARGS__); fprintf(stderr, "\n"); exit(2); } } while (0)

static void *sym(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    CHECK(p, "dlsym %s: %s", name, dlerror());
    return p;
}

static void *load(const char *path) {
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    CHECK(lib, "dlopen %s: %s", path, dlerror());
    bind_fmi2(lib, sym);
    return lib;
}

static void init(C c, double *t) {
    CHECK(SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == 0, "setup");
    double u[64];
    for (size_t i = 0; i < n_in; i++) u[i] = 0.0;
    if (n_in) u[0] = 0.1; /* first input slightly off its start value */
    CHECK(EnterInit(c) == 0, "enter");
    CHECK(SetReal(c, in_vr, n_in, u) == 0, "set inputs");
    CHECK(ExitInit(c) == 0, "exit");
    *t = 0.0;
}

static void steps(C c, double *t, int n) {
    double y[64];
    for (int k = 0; k < n; k++) {
        CHECK(DoStep(c, *t, 0.005, 1) == 0, "step at %g", *t);
        *t += 0.005;
        CHECK(GetReal(c, out_vr, n_out, y) == 0, "get outputs");
        for (size_t i = 0; i < n_out; i++) CHECK(!isnan(y[i]), "output %u NaN", out_vr[i]);
    }
}

static void *run(void *arg) {
    long id = (long)arg;
    for (int it = 0; it < iterations; it++) {
        Env env = {0, 0};
        Callbacks cb = {logger, NULL, NULL, NULL, &env};
        char name[64];
        snprintf(name, sizeof name, "h%ld_%d", id, it);
        C c = Instantiate(name, 1, guid, "file:///tmp/", &cb, 0, it % 3 == 0);
        CHECK(c, "instantiate");
        if (it % 4 == 1) {
            const char *cats[] = {"logEvents", "logCalls"};
            CHECK(SetDebugLogging(c, 1, 2, cats) == 0, "debug logging");
        }
        double t;
        init(c, &t);
        steps(c, &t, 10);

        /* FMU state: take, serialize, deserialize into a second state, restore both. */
        S s = NULL, s2 = NULL;
        CHECK(GetFMUstate(c, &s) == 0 && s, "get state");
        CHECK(GetFMUstate(c, &s) == 0 && s, "get state into the same slot");
        size_t size = 0;
        CHECK(SerializedSize(c, s, &size) == 0 && size > 0, "size");
        char *blob = malloc(size);
        CHECK(Serialize(c, s, blob, size) == 0, "serialize");
        CHECK(Serialize(c, s, blob, size - 1) == 3, "serialize into a short buffer is refused");
        double t_saved = t;
        steps(c, &t, 5);
        CHECK(DeSerialize(c, blob, size, &s2) == 0 && s2, "deserialize");
        CHECK(DeSerialize(c, blob, size, &s2) == 0 && s2, "deserialize into the same slot");
        blob[size / 2] ^= 0x40;
        S bad = NULL;
        CHECK(DeSerialize(c, blob, size, &bad) == 3 && !bad, "corrupted blob refused");
        CHECK(DeSerialize(c, blob, size / 3, &bad) == 3 && !bad, "cut blob refused");
        free(blob);
        CHECK(SetFMUstate(c, s2) == 0, "set state");
        t = t_saved;
        steps(c, &t, 5);
        CHECK(SetFMUstate(c, s) == 0, "set state");
        CHECK(FreeFMUstate(c, &s) == 0 && !s, "free state");
        CHECK(FreeFMUstate(c, &s2) == 0 && !s2, "free state");
        CHECK(FreeFMUstate(c, &s) == 0, "free NULL state");

        /* Refused calls: errors, logged, nothing leaks. */
        VR unknown = 99999;
        double x = NAN;
        int errors = env.errors;
        CHECK(SetReal(c, &unknown, 1, &x) == 3, "unknown vr");
        CHECK(SetReal(c, in_vr, 1, &x) == 3, "NaN input");
        CHECK(DoStep(c, t + 1.0, 0.005, 1) == 3, "gap");
        CHECK(EnterInit(c) == 3, "illegal order");
        CHECK(env.errors == errors + 4, "each refusal logged (%d)", env.errors - errors);

        /* Reset and run again; then a second instance with a wrong GUID (NULL). */
        CHECK(Reset(c) == 0, "reset");
        init(c, &t);
        steps(c, &t, 5);
        CHECK(Terminate(c) == 0, "terminate");
        if (it % 2) CHECK(Reset(c) == 0, "reset after terminate");
        FreeInstance(c);
        CHECK(Instantiate(name, 1, "{not-a-guid}", NULL, &cb, 0, 0) == NULL, "wrong GUID");
        FreeInstance(NULL);
    }
    return NULL;
}

static size_t parse(const char *s, VR *out) {
    size_t n = 0;
    while (*s && n < 64) {
        char *end;
        out[n++] = (VR)strtoul(s, &end, 10);
        s = *end ? end + 1 : end;
    }
    return n;
}

int main(int argc, char **argv) {
    if (argc < 5) {
        fprintf(stderr, "usage: %s LIB.so GUID INPUT_VRS OUTPUT_VRS [ITERATIONS [THREADS [RELOADS]]]\n", argv[0]);
        return 64;
    }
    guid = argv[2];
    n_in = parse(argv[3], in_vr);
    n_out = parse(argv[4], out_vr);
    if (argc > 5) iterations = atoi(argv[5]);
    int threads = argc > 6 ? atoi(argv[6]) : 1;
    /* RELOADS = 0: load once and never dlclose (what a long-running importer does). */
    int reloads = argc > 7 ? atoi(argv[7]) : 0;
    int keep = reloads == 0;
    if (keep) reloads = 1;
    for (int r = 0; r < reloads; r++) {
        void *lib = load(argv[1]);
        pthread_t th[64];
        /* Warm-up in the main thread: the library's one-time caches (GUID registry, tables) are
         * then published to the threads by pthread_create, which helgrind/drd understand (they
         * do not model the futex-based std::sync::Once/Mutex that guards them). */
        Env env0 = {0, 0};
        Callbacks cb0 = {logger, NULL, NULL, NULL, &env0};
        FreeInstance(Instantiate("warm-up", 1, guid, NULL, &cb0, 0, 0));
        CHECK(!Instantiate("warm-up", 1, "{warm-up}", NULL, &cb0, 0, 0), "a wrong GUID"); /* every variant's GUID */
        if (threads <= 1) {
            run((void *)0);
        } else {
            for (long i = 0; i < threads && i < 64; i++) CHECK(pthread_create(&th[i], NULL, run, (void *)i) == 0, "thread");
            for (long i = 0; i < threads && i < 64; i++) pthread_join(th[i], NULL);
        }
        if (!keep) CHECK(dlclose(lib) == 0, "dlclose: %s", dlerror());
    }
    printf("harness: %s: %d load(s) x %d thread(s) x %d iteration(s) passed\n", guid, reloads, threads, iterations);
    return 0;
}
