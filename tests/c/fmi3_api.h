/* The FMI 3.0 C types and the functions the scripted master calls, bound by name from a loaded
 * library (the caller passes its own lookup, as for fmi2_api.h). Signatures as in the FMI 3.0
 * standard's fmi3FunctionTypes.h. */
#ifndef GIMBAL_FMI3_API_H
#define GIMBAL_FMI3_API_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef void *I3;
typedef void *S3;
typedef uint32_t VR3;
typedef int St3;
typedef void (*Log3)(void *env, int status, const char *category, const char *message);

static I3 (*Fmi3InstantiateCS)(const char *, const char *, const char *, bool, bool, bool, bool, const VR3 *,
                               size_t, void *, Log3, void *);
static I3 (*Fmi3InstantiateME)(const char *, const char *, const char *, bool, bool, void *, Log3);
static void (*Fmi3FreeInstance)(I3);
static St3 (*Fmi3EnterInit)(I3, bool, double, double, bool, double);
static St3 (*Fmi3ExitInit)(I3), (*Fmi3Terminate)(I3), (*Fmi3Reset)(I3);
static St3 (*Fmi3SetFloat64)(I3, const VR3 *, size_t, const double *, size_t);
static St3 (*Fmi3GetFloat64)(I3, const VR3 *, size_t, double *, size_t);
static St3 (*Fmi3SetInt32)(I3, const VR3 *, size_t, const int32_t *, size_t);
static St3 (*Fmi3SetBoolean)(I3, const VR3 *, size_t, const bool *, size_t);
static St3 (*Fmi3DoStep)(I3, double, double, bool, bool *, bool *, bool *, double *);
static St3 (*Fmi3GetFMUState)(I3, S3 *), (*Fmi3SetFMUState)(I3, S3), (*Fmi3FreeFMUState)(I3, S3 *);
static St3 (*Fmi3SerializedSize)(I3, S3, size_t *);
static St3 (*Fmi3Serialize)(I3, S3, uint8_t *, size_t);
static St3 (*Fmi3Deserialize)(I3, const uint8_t *, size_t, S3 *);
static St3 (*Fmi3SetDebugLogging)(I3, bool, size_t, const char *const *);

/* Binds every function above with lookup(lib, name), which must not return NULL. */
static void bind_fmi3(void *lib, void *(*lookup)(void *, const char *)) {
    *(void **)&Fmi3InstantiateCS = lookup(lib, "fmi3InstantiateCoSimulation");
    *(void **)&Fmi3InstantiateME = lookup(lib, "fmi3InstantiateModelExchange");
    *(void **)&Fmi3FreeInstance = lookup(lib, "fmi3FreeInstance");
    *(void **)&Fmi3EnterInit = lookup(lib, "fmi3EnterInitializationMode");
    *(void **)&Fmi3ExitInit = lookup(lib, "fmi3ExitInitializationMode");
    *(void **)&Fmi3Terminate = lookup(lib, "fmi3Terminate");
    *(void **)&Fmi3Reset = lookup(lib, "fmi3Reset");
    *(void **)&Fmi3SetFloat64 = lookup(lib, "fmi3SetFloat64");
    *(void **)&Fmi3GetFloat64 = lookup(lib, "fmi3GetFloat64");
    *(void **)&Fmi3SetInt32 = lookup(lib, "fmi3SetInt32");
    *(void **)&Fmi3SetBoolean = lookup(lib, "fmi3SetBoolean");
    *(void **)&Fmi3DoStep = lookup(lib, "fmi3DoStep");
    *(void **)&Fmi3GetFMUState = lookup(lib, "fmi3GetFMUState");
    *(void **)&Fmi3SetFMUState = lookup(lib, "fmi3SetFMUState");
    *(void **)&Fmi3FreeFMUState = lookup(lib, "fmi3FreeFMUState");
    *(void **)&Fmi3SerializedSize = lookup(lib, "fmi3SerializedFMUStateSize");
    *(void **)&Fmi3Serialize = lookup(lib, "fmi3SerializeFMUState");
    *(void **)&Fmi3Deserialize = lookup(lib, "fmi3DeserializeFMUState");
    *(void **)&Fmi3SetDebugLogging = lookup(lib, "fmi3SetDebugLogging");
}

#endif
