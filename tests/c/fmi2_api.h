/* The FMI 2.0 C types and the functions the test harnesses call, bound by name from a loaded
 * library (dlopen on Linux, LoadLibrary on Windows: the caller passes its own lookup). */
#ifndef GIMBAL_FMI2_API_H
#define GIMBAL_FMI2_API_H

#include <stddef.h>

typedef void *C;
typedef void *S;
typedef unsigned int VR;
typedef int St;
typedef void (*Logger)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    Logger logger;
    void *(*allocate)(size_t, size_t);
    void (*free)(void *);
    void (*step_finished)(void *, int);
    void *env;
} Callbacks;

static C (*Instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int);
static void (*FreeInstance)(C);
static St (*SetupExperiment)(C, int, double, double, int, double);
static St (*EnterInit)(C), (*ExitInit)(C), (*Terminate)(C), (*Reset)(C);
static St (*SetReal)(C, const VR *, size_t, const double *);
static St (*GetReal)(C, const VR *, size_t, double *);
static St (*SetInteger)(C, const VR *, size_t, const int *);
static St (*SetBoolean)(C, const VR *, size_t, const int *);
static St (*DoStep)(C, double, double, int);
static St (*GetRealStatus)(C, int, double *);
static St (*GetFMUstate)(C, S *), (*SetFMUstate)(C, S), (*FreeFMUstate)(C, S *);
static St (*SerializedSize)(C, S, size_t *);
static St (*Serialize)(C, S, char *, size_t);
static St (*DeSerialize)(C, const char *, size_t, S *);
static St (*SetDebugLogging)(C, int, size_t, const char *const *);

/* Binds every function above with lookup(lib, name), which must not return NULL. */
static void bind_fmi2(void *lib, void *(*lookup)(void *, const char *)) {
    *(void **)&Instantiate = lookup(lib, "fmi2Instantiate");
    *(void **)&FreeInstance = lookup(lib, "fmi2FreeInstance");
    *(void **)&SetupExperiment = lookup(lib, "fmi2SetupExperiment");
    *(void **)&EnterInit = lookup(lib, "fmi2EnterInitializationMode");
    *(void **)&ExitInit = lookup(lib, "fmi2ExitInitializationMode");
    *(void **)&Terminate = lookup(lib, "fmi2Terminate");
    *(void **)&Reset = lookup(lib, "fmi2Reset");
    *(void **)&SetReal = lookup(lib, "fmi2SetReal");
    *(void **)&GetReal = lookup(lib, "fmi2GetReal");
    *(void **)&SetInteger = lookup(lib, "fmi2SetInteger");
    *(void **)&SetBoolean = lookup(lib, "fmi2SetBoolean");
    *(void **)&DoStep = lookup(lib, "fmi2DoStep");
    *(void **)&GetRealStatus = lookup(lib, "fmi2GetRealStatus");
    *(void **)&GetFMUstate = lookup(lib, "fmi2GetFMUstate");
    *(void **)&SetFMUstate = lookup(lib, "fmi2SetFMUstate");
    *(void **)&FreeFMUstate = lookup(lib, "fmi2FreeFMUstate");
    *(void **)&SerializedSize = lookup(lib, "fmi2SerializedFMUstateSize");
    *(void **)&Serialize = lookup(lib, "fmi2SerializeFMUstate");
    *(void **)&DeSerialize = lookup(lib, "fmi2DeSerializeFMUstate");
    *(void **)&SetDebugLogging = lookup(lib, "fmi2SetDebugLogging");
}

#endif
