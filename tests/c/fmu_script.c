/* A scripted FMI 2.0 master that builds for Linux (dlopen) and Windows (LoadLibrary), so that the
 * same calls can be made on the linux64 .so natively and on the win64 .dll under Wine, and the
 * two transcripts compared.
 *
 *   fmu_script LIBRARY < SCRIPT > TRANSCRIPT
 *
 * Each line of SCRIPT is one command; each command prints one line "<command> <status> ...".
 * Reals travel as the 16 hex digits of their IEEE-754 bits, both ways, so that neither
 * platform's strtod/printf can change a value: what differs between the transcripts comes
 * from the library alone.
 *
 *   instantiate TYPE GUID NAME      TYPE 0 = Model Exchange, 1 = Co-Simulation; prints ok/null
 *   instantiate_null_guid           fmi2Instantiate with a NULL GUID (refused: null)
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

static int errors = 0;

static void logger(void *env, const char *name, int status, const char *category, const char *fmt, ...) {
    char buf[4096];
    va_list ap;
    (void)env;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (status >= 3) errors++;
    fprintf(stderr, "[%s] %d %s: %s\n", name ? name : "(NULL name)", status, category ? category : "(NULL category)", buf);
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

static void load(const char *path) {
    Lib lib = open_lib(path);
    if (!lib) die("cannot load", path);
    bind_fmi2((void *)lib, sym);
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

static void save(C c, const char *file) {
    S s = NULL;
    size_t n = 0;
    St st = GetFMUstate(c, &s);
    if (st == 0) st = SerializedSize(c, s, &n);
    char *buf = st == 0 ? malloc(n) : NULL;
    if (st == 0) st = Serialize(c, s, buf, n);
    if (st == 0) {
        FILE *f = fopen(file, "wb");
        if (!f || fwrite(buf, 1, n, f) != n) die("cannot write", file);
        fclose(f);
    }
    if (s) FreeFMUstate(c, &s);
    free(buf);
    printf("save %d %zu\n", st, n);
}

static void restore(C c, const char *file, int corrupt) {
    FILE *f = fopen(file, "rb");
    if (!f) die("cannot read", file);
    char buf[1 << 16];
    size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    if (corrupt && n > 20) buf[n / 2] ^= 0x5a;
    S s = NULL;
    St st = DeSerialize(c, buf, n, &s);
    if (st == 0) st = SetFMUstate(c, s);
    if (s) FreeFMUstate(c, &s);
    printf("%s %d\n", corrupt ? "load_corrupted" : "load", st);
}

int main(int argc, char **argv) {
    if (argc != 2) die("usage: fmu_script LIBRARY < SCRIPT", NULL);
    load(argv[1]);
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    C c = NULL;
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
            c = Instantiate(name, type, guid, "file:///nonexistent/resources", &cb, 0, 1);
            printf("instantiate %s\n", c ? "ok" : "null");
        } else if (!strcmp(cmd, "instantiate_null_guid")) {
            C bad = Instantiate("bad", 1, NULL, NULL, &cb, 0, 1);
            printf("instantiate_null_guid %s\n", bad ? "ok" : "null");
            if (bad) FreeInstance(bad);
        } else if (!strcmp(cmd, "setup") || !strcmp(cmd, "setup_tol")) {
            int tol_defined = !strcmp(cmd, "setup_tol");
            double tol = tol_defined ? from_bits(next(&rest)) : 0.0;
            double start = from_bits(next(&rest));
            double stop = from_bits(next(&rest));
            printf("%s %d\n", cmd, SetupExperiment(c, tol_defined, tol, start, stop >= 0.0, stop));
        } else if (!strcmp(cmd, "enter")) {
            printf("enter %d\n", EnterInit(c));
        } else if (!strcmp(cmd, "exit")) {
            printf("exit %d\n", ExitInit(c));
        } else if (!strcmp(cmd, "terminate")) {
            printf("terminate %d\n", Terminate(c));
        } else if (!strcmp(cmd, "reset")) {
            printf("reset %d\n", Reset(c));
        } else if (!strcmp(cmd, "free")) {
            FreeInstance(c);
            c = NULL;
            printf("free 0\n");
        } else if (!strcmp(cmd, "set")) {
            VR vr = (VR)strtoul(next(&rest), NULL, 10);
            double x = from_bits(next(&rest));
            printf("set %d\n", SetReal(c, &vr, 1, &x));
        } else if (!strcmp(cmd, "seti") || !strcmp(cmd, "setb")) {
            VR vr = (VR)strtoul(next(&rest), NULL, 10);
            int v = atoi(next(&rest));
            St st = cmd[3] == 'i' ? SetInteger(c, &vr, 1, &v) : SetBoolean(c, &vr, 1, &v);
            printf("%s %d\n", cmd, st);
        } else if (!strcmp(cmd, "get")) {
            VR vrs[256];
            double ys[256];
            size_t n = 0;
            char *tok;
            while (n < 256 && (tok = strtok(NULL, " \t\r\n"))) vrs[n++] = (VR)strtoul(tok, NULL, 10);
            St st = GetReal(c, vrs, n, ys);
            printf("get %d", st);
            for (size_t i = 0; st == 0 && i < n; i++) print_bits(ys[i]);
            printf("\n");
        } else if (!strcmp(cmd, "step")) {
            double t = from_bits(next(&rest));
            double h = from_bits(next(&rest));
            printf("step %d\n", DoStep(c, t, h, 1));
        } else if (!strcmp(cmd, "last_successful_time")) {
            double t = -1.0;
            St st = GetRealStatus(c, 2 /* fmi2LastSuccessfulTime */, &t);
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
            printf("debug %d\n", SetDebugLogging(c, 1, 1, &cat));
        } else if (!strcmp(cmd, "step_null")) {
            printf("step_null %d\n", DoStep(NULL, 0.0, 0.005, 1));
        } else if (!strcmp(cmd, "get_bad_vr")) {
            VR vr = 4000000000u;
            double y = 0.0;
            printf("get_bad_vr %d\n", GetReal(c, &vr, 1, &y));
        } else {
            die("unknown command", cmd);
        }
        fflush(stdout);
    }
    printf("errors %d\n", errors);
    return 0;
}
