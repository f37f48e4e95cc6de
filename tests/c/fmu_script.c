/* A scripted FMI 2.0 / FMI 3.0 master that builds for Linux (dlopen) and Windows (LoadLibrary)
 * and for any CPU, so that the same calls can be made on the x86_64 Linux library natively, on
 * the Windows DLL under Wine and on the aarch64 Linux library under qemu-aarch64, and the
 * transcripts compared.
 *
 *   fmu_script [--fmi3] LIBRARY < SCRIPT > TRANSCRIPT
 *
 * --fmi3 drives the FMI 3.0 functions with the same commands: instantiate calls
 * fmi3InstantiateCoSimulation / ModelExchange (GUID is then the instantiationToken), setup
 * only records its arguments and prints status 0 (FMI 3.0 passes them to
 * fmi3EnterInitializationMode, called by enter), set/get use Float64, seti Int32, and
 * last_successful_time prints the lastSuccessfulTime of the last fmi3DoStep. Status numbers are
 * the same in both standards (OK 0 ... Error 3, Fatal 4).
 *
 * Each line of SCRIPT is one command; each command prints one line "<command> <status> ...".
 * Reals travel as the 16 hex digits of their IEEE-754 bits, both ways, so that neither
 * platform's strtod/printf can change a value: what differs between the transcripts comes
 * from the library alone.
 *
 *   instantiate TYPE GUID NAME      TYPE 0 = Model Exchange, 1 = Co-Simulation; prints ok/null
 *   instantiate_null_guid           instantiation with a NULL GUID / token (refused: null)
 *   setup START STOP                (stop < 0: stopTimeDefined = false); no tolerance
 *   setup_tol TOL START STOP
 *   enter | exit | terminate | reset | free
 *   set VR BITS                     fmi2SetReal of one value
 *   seti VR INT | setb VR 0/1       fmi2SetInteger / fmi2SetBoolean
 *   get VR...                       fmi2GetReal; prints the values' bits
 *   step T_BITS H_BITS              fmi2DoStep
 *   last_successful_time            fmi2GetRealStatus(fmi2LastSuccessfulTime)
 *   save FILE                       fmi2GetFMUstate + fmi2SerializeFMUstate into FILE
 *   load FILE                       fmi2DeSerializeFMUstate from FILE + fmi2SetFMUstate
 *   load_corrupted FILE             the same with one byte flipped (refused)
 *   debug CATEGORY                  fmi2SetDebugLogging(on, that one category)
 *   step_null                       fmi2DoStep on a NULL instance (refused)
 *   get_bad_vr                      fmi2GetReal of value reference 4000000000 (refused)
 *
 * The logger prints every message to stderr, and a line "errors N" at the end counts those
 * with status fmi2Error or worse. Exit code 0 unless the script itself is malformed.
 */
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Lib;
static Lib open_lib(const char *path) { return LoadLibraryA(path); }
static void *lib_sym(Lib lib, const char *name) { return (void *)GetProcAddress(lib, name); }
#else
#include <dlfcn.h>
typedef void *Lib;
static Lib open_lib(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(Lib lib, const char *name) { return dlsym(lib, name); }
#endif

#include "fmi2_api.h"
#include "fmi3_api.h"

static int errors = 0;

static void logger2(void *env, const char *name, int status, const char *category, const char *fmt, ...) {
    char buf[4096];
    va_list ap;
    (void)env;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (status >= 3) errors++;
    fprintf(stderr, "[%s] %d %s: %s\n", name ? name : "(NULL name)", status, category ? category : "(NULL category)", buf);
}

static void logger3(void *env, int status, const char *category, const char *message) {
    (void)env;
    if (status >= 3) errors++;
    fprintf(stderr, "[fmi3] %d %s: %s\n", status, category ? category : "(NULL category)",
            message ? message : "(NULL message)");
}

static void die(const char *what, const char *detail) {
    fprintf(stderr, "fmu_script: %s %s\n", what, detail ? detail : "");
    exit(2);
}

static void *sym(void *lib, const char *name) {
    void *p = lib_sym((Lib)lib, name);
    if (!p) die("missing symbol", name);
    return p;
}

/* The calls a command makes, in one standard or the other. */
typedef struct {
    void *(*instantiate)(int type, const char *token, const char *name);
    int (*setup)(void *c, int tol_defined, double tol, double start, int stop_defined, double stop);
    int (*enter)(void *c), (*exit)(void *c), (*terminate)(void *c), (*reset)(void *c);
    void (*free_instance)(void *c);
    int (*set_real)(void *c, unsigned vr, double x);
    int (*set_int)(void *c, unsigned vr, int x);
    int (*set_bool)(void *c, unsigned vr, int x);
    int (*get_real)(void *c, const unsigned *vrs, size_t n, double *ys);
    int (*step)(void *c, double t, double h);
    int (*last_successful_time)(void *c, double *t);
    int (*get_state)(void *c, void **s), (*set_state)(void *c, void *s), (*free_state)(void *c, void **s);
    int (*state_size)(void *c, void *s, size_t *n);
    int (*serialize)(void *c, void *s, char *buf, size_t n);
    int (*deserialize)(void *c, const char *buf, size_t n, void **s);
    int (*debug)(void *c, const char *category);
} Api;

/* ---- FMI 2.0 */
static Callbacks callbacks2 = {logger2, calloc, free, NULL, NULL};
static void *i2(int type, const char *guid, const char *name) {
    return Instantiate(name, type, guid, "file:///nonexistent/resources", &callbacks2, 0, 1);
}
static int setup2(void *c, int td, double tol, double start, int sd, double stop) {
    return SetupExperiment(c, td, tol, start, sd, stop);
}
static int set_real2(void *c, unsigned vr, double x) { return SetReal(c, &vr, 1, &x); }
static int set_int2(void *c, unsigned vr, int x) { return SetInteger(c, &vr, 1, &x); }
static int set_bool2(void *c, unsigned vr, int x) { return SetBoolean(c, &vr, 1, &x); }
static int get_real2(void *c, const unsigned *vrs, size_t n, double *ys) { return GetReal(c, vrs, n, ys); }
static int step2(void *c, double t, double h) { return DoStep(c, t, h, 1); }
static int last2(void *c, double *t) { return GetRealStatus(c, 2 /* fmi2LastSuccessfulTime */, t); }
static int serialize2(void *c, void *s, char *buf, size_t n) { return Serialize(c, s, buf, n); }
static int debug2(void *c, const char *category) { return SetDebugLogging(c, 1, 1, &category); }

static Api fmi2(void) {
    Api a = {i2, setup2, EnterInit, ExitInit, Terminate, Reset, FreeInstance, set_real2, set_int2, set_bool2,
             get_real2, step2, last2, GetFMUstate, SetFMUstate, FreeFMUstate, SerializedSize, serialize2,
             DeSerialize, debug2};
    return a;
}

/* ---- FMI 3.0 */
static struct { bool tol_defined, stop_defined; double tol, start, stop, last_successful; } exp3;
static void *i3(int type, const char *token, const char *name) {
    if (type == 0) return Fmi3InstantiateME(name, token, "/nonexistent/resources/", false, true, NULL, logger3);
    return Fmi3InstantiateCS(name, token, "/nonexistent/resources/", false, true, false, false, NULL, 0, NULL,
                             logger3, NULL);
}
static int setup3(void *c, int td, double tol, double start, int sd, double stop) {
    (void)c;
    exp3.tol_defined = td;
    exp3.tol = tol;
    exp3.start = start;
    exp3.stop_defined = sd;
    exp3.stop = stop;
    return 0;
}
static int enter3(void *c) {
    return Fmi3EnterInit(c, exp3.tol_defined, exp3.tol, exp3.start, exp3.stop_defined, exp3.stop);
}
static int set_real3(void *c, unsigned vr, double x) { return Fmi3SetFloat64(c, &vr, 1, &x, 1); }
static int set_int3(void *c, unsigned vr, int x) {
    int32_t v = x;
    return Fmi3SetInt32(c, &vr, 1, &v, 1);
}
static int set_bool3(void *c, unsigned vr, int x) {
    bool v = x != 0;
    return Fmi3SetBoolean(c, &vr, 1, &v, 1);
}
static int get_real3(void *c, const unsigned *vrs, size_t n, double *ys) { return Fmi3GetFloat64(c, vrs, n, ys, n); }
static int step3(void *c, double t, double h) {
    bool event = false, terminate = false, early = false;
    return Fmi3DoStep(c, t, h, true, &event, &terminate, &early, &exp3.last_successful);
}
static int last3(void *c, double *t) {
    (void)c;
    *t = exp3.last_successful;
    return 0;
}
static int serialize3(void *c, void *s, char *buf, size_t n) { return Fmi3Serialize(c, s, (uint8_t *)buf, n); }
static int deserialize3(void *c, const char *buf, size_t n, void **s) {
    return Fmi3Deserialize(c, (const uint8_t *)buf, n, s);
}
static int debug3(void *c, const char *category) { return Fmi3SetDebugLogging(c, true, 1, &category); }

static Api fmi3(void) {
    Api a = {i3, setup3, enter3, Fmi3ExitInit, Fmi3Terminate, Fmi3Reset, Fmi3FreeInstance, set_real3, set_int3,
             set_bool3, get_real3, step3, last3, Fmi3GetFMUState, Fmi3SetFMUState, Fmi3FreeFMUState,
             Fmi3SerializedSize, serialize3, deserialize3, debug3};
    return a;
}

static Api api;

static void load(const char *path, int fmi3_abi) {
    Lib lib = open_lib(path);
    if (!lib) die("cannot load", path);
    if (fmi3_abi) {
        bind_fmi3((void *)lib, sym);
        api = fmi3();
    } else {
        bind_fmi2((void *)lib, sym);
        api = fmi2();
    }
}

static double from_bits(const char *hex) {
    uint64_t u = strtoull(hex, NULL, 16);
    double x;
    memcpy(&x, &u, sizeof x);
    return x;
}

static void print_bits(double x) {
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    printf(" %016llx", (unsigned long long)u);
}

static char *next(char **rest) {
    char *tok = strtok(*rest, " \t\r\n");
    *rest = NULL;
    if (!tok) die("missing argument", NULL);
    return tok;
}

static void save(void *c, const char *file) {
    void *s = NULL;
    size_t n = 0;
    int st = api.get_state(c, &s);
    if (st == 0) st = api.state_size(c, s, &n);
    char *buf = st == 0 ? malloc(n) : NULL;
    if (st == 0) st = api.serialize(c, s, buf, n);
    if (st == 0) {
        FILE *f = fopen(file, "wb");
        if (!f || fwrite(buf, 1, n, f) != n) die("cannot write", file);
        fclose(f);
    }
    if (s) api.free_state(c, &s);
    free(buf);
    printf("save %d %zu\n", st, n);
}

static void restore(void *c, const char *file, int corrupt) {
    FILE *f = fopen(file, "rb");
    if (!f) die("cannot read", file);
    char buf[1 << 16];
    size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    if (corrupt && n > 20) buf[n / 2] ^= 0x5a;
    void *s = NULL;
    int st = api.deserialize(c, buf, n, &s);
    if (st == 0) st = api.set_state(c, s);
    if (s) api.free_state(c, &s);
    printf("%s %d\n", corrupt ? "load_corrupted" : "load", st);
}

int main(int argc, char **argv) {
    int fmi3_abi = argc == 3 && !strcmp(argv[1], "--fmi3");
    if (argc != 2 && !fmi3_abi) die("usage: fmu_script [--fmi3] LIBRARY < SCRIPT", NULL);
    load(argv[argc - 1], fmi3_abi);
    void *c = NULL;
    char line[8192];
    while (fgets(line, sizeof line, stdin)) {
        char *rest = line;
        char *cmd = strtok(rest, " \t\r\n");
        rest = NULL;
        if (!cmd || cmd[0] == '#') continue;
        if (!strcmp(cmd, "instantiate")) {
            int type = atoi(next(&rest));
            char *guid = next(&rest);
            char *name = next(&rest);
            c = api.instantiate(type, guid, name);
            printf("instantiate %s\n", c ? "ok" : "null");
        } else if (!strcmp(cmd, "instantiate_null_guid")) {
            void *bad = api.instantiate(1, NULL, "bad");
            printf("instantiate_null_guid %s\n", bad ? "ok" : "null");
            if (bad) api.free_instance(bad);
        } else if (!strcmp(cmd, "setup") || !strcmp(cmd, "setup_tol")) {
            int tol_defined = !strcmp(cmd, "setup_tol");
            double tol = tol_defined ? from_bits(next(&rest)) : 0.0;
            double start = from_bits(next(&rest));
            double stop = from_bits(next(&rest));
            printf("%s %d\n", cmd, api.setup(c, tol_defined, tol, start, stop >= 0.0, stop));
        } else if (!strcmp(cmd, "enter")) {
            printf("enter %d\n", api.enter(c));
        } else if (!strcmp(cmd, "exit")) {
            printf("exit %d\n", api.exit(c));
        } else if (!strcmp(cmd, "terminate")) {
            printf("terminate %d\n", api.terminate(c));
        } else if (!strcmp(cmd, "reset")) {
            printf("reset %d\n", api.reset(c));
        } else if (!strcmp(cmd, "free")) {
            api.free_instance(c);
            c = NULL;
            printf("free 0\n");
        } else if (!strcmp(cmd, "set")) {
            unsigned vr = (unsigned)strtoul(next(&rest), NULL, 10);
            double x = from_bits(next(&rest));
            printf("set %d\n", api.set_real(c, vr, x));
        } else if (!strcmp(cmd, "seti") || !strcmp(cmd, "setb")) {
            unsigned vr = (unsigned)strtoul(next(&rest), NULL, 10);
            int v = atoi(next(&rest));
            int st = cmd[3] == 'i' ? api.set_int(c, vr, v) : api.set_bool(c, vr, v);
            printf("%s %d\n", cmd, st);
        } else if (!strcmp(cmd, "get")) {
            unsigned vrs[256];
            double ys[256];
            size_t n = 0;
            char *tok;
            while (n < 256 && (tok = strtok(NULL, " \t\r\n"))) vrs[n++] = (unsigned)strtoul(tok, NULL, 10);
            int st = api.get_real(c, vrs, n, ys);
            printf("get %d", st);
            for (size_t i = 0; st == 0 && i < n; i++) print_bits(ys[i]);
            printf("\n");
        } else if (!strcmp(cmd, "step")) {
            double t = from_bits(next(&rest));
            double h = from_bits(next(&rest));
            printf("step %d\n", api.step(c, t, h));
        } else if (!strcmp(cmd, "last_successful_time")) {
            double t = -1.0;
            int st = api.last_successful_time(c, &t);
            printf("last_successful_time %d", st);
            print_bits(t);
            printf("\n");
        } else if (!strcmp(cmd, "save")) {
            save(c, next(&rest));
        } else if (!strcmp(cmd, "load")) {
            restore(c, next(&rest), 0);
        } else if (!strcmp(cmd, "load_corrupted")) {
            restore(c, next(&rest), 1);
        } else if (!strcmp(cmd, "debug")) {
            const char *cat = next(&rest);
            printf("debug %d\n", api.debug(c, cat));
        } else if (!strcmp(cmd, "step_null")) {
            printf("step_null %d\n", api.step(NULL, 0.0, 0.005));
        } else if (!strcmp(cmd, "get_bad_vr")) {
            unsigned vr = 4000000000u;
            double y = 0.0;
            printf("get_bad_vr %d\n", api.get_real(c, &vr, 1, &y));
        } else {
            die("unknown command", cmd);
        }
        fflush(stdout);
    }
    printf("errors %d\n", errors);
    return 0;
}
