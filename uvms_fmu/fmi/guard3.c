/*
 * FMI 3.0 face of the guard: the shared library of a uvms_fmu FMU's FMI 3.0 variant
 * (binaries/x86_64-linux/<id>.so). It is guard.c (included whole: the same state machine,
 * statuses, non-finite checks, state serialisation and value fast paths, in front of the same
 * pythonfmu wrapper <id>.pythonfmu.so and the same Python slave) plus the FMI 3.0 co-simulation
 * functions, each mapped onto the FMI 2.0 call of the guard:
 *
 *  - fmi3InstantiateCoSimulation -> fmi2Instantiate (the resource path becomes a file URI; the
 *    FMI 3.0 log callback is called with the guard's formatted messages); event mode, early
 *    return and intermediate updates are not provided (the model description says so);
 *  - fmi3EnterInitializationMode -> fmi2SetupExperiment + fmi2EnterInitializationMode;
 *  - fmi3Get/SetFloat64, Int32, Int64 (Enumerations), Boolean, String: an FMI 3.0 value reference
 *    names a whole variable (an array is one variable); the table UVMS3_MAP (generated per FMU by
 *    uvms_fmu/fmi/fmi3.py into uvms_fmi3_map.h, included from the compiler's -I folder) gives its FMI 2.0
 *    value references, element by element in row-major order; the independent variable time
 *    is read from the guard's clock;
 *  - fmi3DoStep -> fmi2DoStep (no event handling, no early return; lastSuccessfulTime);
 *  - the FMU state functions one to one; every other FMI 3.0 function (model exchange,
 *    scheduled execution, clocks, other integer and float widths, binaries, derivatives) is
 *    exported as the standard requires and returns fmi3Error with a message.
 *
 * Messages name the FMI 2.0 call the face mapped onto (e.g. "fmi2DoStep: ..."), as the FMI 2.0
 * variant's do.
 */
#include "guard.c"

#include <stdbool.h>

/* this FMU's variable table (generated, found through -I) */
#include "uvms_fmi3_map.h"

typedef void* fmi3Instance;
typedef void* fmi3InstanceEnvironment;
typedef void* fmi3FMUState;
typedef uint32_t fmi3ValueReference;
typedef float fmi3Float32;
typedef double fmi3Float64;
typedef int8_t fmi3Int8;
typedef uint8_t fmi3UInt8;
typedef int16_t fmi3Int16;
typedef uint16_t fmi3UInt16;
typedef int32_t fmi3Int32;
typedef uint32_t fmi3UInt32;
typedef int64_t fmi3Int64;
typedef uint64_t fmi3UInt64;
typedef bool fmi3Boolean;
typedef char fmi3Char;
typedef const fmi3Char* fmi3String;
typedef uint8_t fmi3Byte;
typedef const fmi3Byte* fmi3Binary;
typedef bool fmi3Clock;
typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef enum { fmi3IntervalNotYetKnown, fmi3IntervalUnchanged, fmi3IntervalChanged } fmi3IntervalQualifier;
typedef enum { fmi3Independent, fmi3Constant, fmi3Fixed, fmi3Tunable, fmi3Discrete, fmi3Dependent } fmi3DependencyKind;
typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String);
typedef void (*fmi3IntermediateUpdateCallback)(fmi3InstanceEnvironment, fmi3Float64, fmi3Boolean, fmi3Boolean,
                                               fmi3Boolean, fmi3Boolean, fmi3Boolean*, fmi3Float64*);
typedef void (*fmi3ClockUpdateCallback)(fmi3InstanceEnvironment);
typedef void (*fmi3LockPreemptionCallback)(void);
typedef void (*fmi3UnlockPreemptionCallback)(void);

/* the variable table of this FMU (uvms_fmi3_map.h): UVMS3_N variables; variable
 * with FMI 3.0 value reference k is UVMS3_MAP[k] (value references are 0 .. UVMS3_N-1) */
enum { T_TIME = 'T', T_FLOAT64 = 'R', T_INT32 = 'I', T_ENUM = 'E', T_BOOLEAN = 'B', T_STRING = 'S' };
/* Uvms3Var (the header's): type, first (index into UVMS3_VR2), n (elements) */
#ifndef UVMS3_N
#error "uvms_fmi3_map.h must define UVMS3_N (uvms_fmu/fmi/fmi3.py)"
#endif

typedef struct {
    fmi2CallbackFunctions cb; /* handed to the guard: must live as long as the instance */
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    Guard* g;
    char name[256];
} Face;

static void face_logger(fmi2ComponentEnvironment env, fmi2String instanceName, fmi2Status status, fmi2String category,
                        fmi2String message, ...) {
    (void)instanceName;
    Face* f = (Face*)env;
    if (!f || !f->log) return;
    char msg[4096];
    va_list ap;
    va_start(ap, message);
    vsnprintf(msg, sizeof msg, message ? message : "", ap);
    va_end(ap);
    f->log(f->env, (fmi3Status)(status > fmi2Fatal ? fmi2Fatal : status), category ? category : "logAll", msg);
}

static void face_log(Face* f, fmi3Status s, const char* fmt, ...) {
    if (!f || !f->log) return;
    char msg[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    f->log(f->env, s, s >= fmi3Error ? "logStatusError" : "logAll", msg);
}

static void* face_calloc(size_t n, size_t size) { return calloc(n, size); }

/* "file://" + the percent-encoded path without its trailing separator (FMI 2.0 resource URI) */
static int path_to_uri(const char* path, char* out, size_t cap) {
    static const char hex[] = "0123456789ABCDEF";
    size_t k = 0, n = strlen(path);
    while (n > 1 && path[n - 1] == '/') n--;
    const char* pre = "file://";
    for (const char* p = pre; *p; p++) {
        if (k + 1 >= cap) return 0;
        out[k++] = *p;
    }
    for (size_t i = 0; i < n; i++) {
        unsigned char c = (unsigned char)path[i];
        int plain = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '/' || c == '-' ||
                    c == '_' || c == '.' || c == '~';
        if (k + 4 >= cap) return 0;
        if (plain) {
            out[k++] = (char)c;
        } else {
            out[k++] = '%';
            out[k++] = hex[c >> 4];
            out[k++] = hex[c & 15];
        }
    }
    out[k] = 0;
    return 1;
}

#define FACE(inst)                 \
    Face* f = (Face*)(inst);       \
    if (!f || !f->g) return fmi3Error

/* ---- instantiation -------------------------------------------------------------------------- */
EXPORT const char* fmi3GetVersion(void) { return "3.0"; }

EXPORT fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                                fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                                fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                                const fmi3ValueReference requiredIntermediateVariables[],
                                                size_t nRequiredIntermediateVariables,
                                                fmi3InstanceEnvironment instanceEnvironment,
                                                fmi3LogMessageCallback logMessage,
                                                fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    Face* f = (Face*)calloc(1, sizeof(Face));
    if (!f) return NULL;
    f->env = instanceEnvironment;
    f->log = logMessage;
    snprintf(f->name, sizeof f->name, "%s", instanceName ? instanceName : "");
    fmi2CallbackFunctions cb = {face_logger, face_calloc, free, NULL, (fmi2ComponentEnvironment)f};
    memcpy(&f->cb, &cb, sizeof cb);
    if (eventModeUsed) {
        face_log(f, fmi3Error, "fmi3InstantiateCoSimulation: this FMU has no event mode (hasEventMode = false)");
        free(f);
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        face_log(f, fmi3Error, "fmi3InstantiateCoSimulation: this FMU provides no intermediate updates");
        free(f);
        return NULL;
    }
    if (!resourcePath || !*resourcePath) {
        face_log(f, fmi3Error, "fmi3InstantiateCoSimulation: no resource path given (the Python model lives there)");
        free(f);
        return NULL;
    }
    char uri[8192];
    if (!path_to_uri(resourcePath, uri, sizeof uri)) {
        face_log(f, fmi3Error, "fmi3InstantiateCoSimulation: resource path too long");
        free(f);
        return NULL;
    }
    f->g = (Guard*)fmi2Instantiate(instanceName, fmi2CoSimulation, instantiationToken, uri, &f->cb, visible, loggingOn);
    if (!f->g) {
        free(f);
        return NULL;
    }
    return f;
}

EXPORT void fmi3FreeInstance(fmi3Instance inst) {
    Face* f = (Face*)inst;
    if (!f) return;
    if (f->g) fmi2FreeInstance(f->g);
    free(f);
}

EXPORT fmi3Status fmi3SetDebugLogging(fmi3Instance inst, fmi3Boolean loggingOn, size_t n, const fmi3String categories[]) {
    FACE(inst);
    return (fmi3Status)fmi2SetDebugLogging(f->g, loggingOn, n, categories);
}

EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance inst, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                              fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    FACE(inst);
    int s = fmi2SetupExperiment(f->g, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime);
    if (s > fmi2Warning) return (fmi3Status)s;
    int s2 = fmi2EnterInitializationMode(f->g);
    return (fmi3Status)(s2 > s ? s2 : s);
}

EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance inst) {
    FACE(inst);
    return (fmi3Status)fmi2ExitInitializationMode(f->g);
}

EXPORT fmi3Status fmi3Terminate(fmi3Instance inst) {
    FACE(inst);
    return (fmi3Status)fmi2Terminate(f->g);
}

EXPORT fmi3Status fmi3Reset(fmi3Instance inst) {
    FACE(inst);
    return (fmi3Status)fmi2Reset(f->g);
}

/* ---- values ---------------------------------------------------------------------------------- */
static const char* type_name(char t) {
    switch (t) {
    case T_TIME: return "Float64 (time)";
    case T_FLOAT64: return "Float64";
    case T_INT32: return "Int32";
    case T_ENUM: return "Enumeration (Int64 functions)";
    case T_BOOLEAN: return "Boolean";
    case T_STRING: return "String";
    }
    return "?";
}

/* the FMI 2.0 value references of vr[0..nvr-1], all of a type in `types`, into *out (malloc'd);
 * the number of elements, or -1 after logging the problem */
static long expand(Face* f, const char* fname, const fmi3ValueReference vr[], size_t nvr, size_t nValues,
                   const char* types, fmi2ValueReference** out, int* has_time) {
    size_t total = 0;
    *has_time = 0;
    if (nvr > 0 && !vr) {
        face_log(f, fmi3Error, "%s: null value-reference array", fname);
        return -1;
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= UVMS3_N) {
            face_log(f, fmi3Error, "%s: unknown value reference %u (this FMU has 0 .. %u)", fname, (unsigned)vr[i],
                     (unsigned)(UVMS3_N - 1));
            return -1;
        }
        const Uvms3Var* v = &UVMS3_MAP[vr[i]];
        if (!strchr(types, v->type)) {
            face_log(f, fmi3Error, "%s: value reference %u is a %s variable", fname, (unsigned)vr[i], type_name(v->type));
            return -1;
        }
        if (v->type == T_TIME) *has_time = 1;
        total += v->n;
    }
    if (total != nValues) {
        face_log(f, fmi3Error, "%s: the %zu value references have %zu values, the call gives nValues = %zu", fname, nvr,
                 total, nValues);
        return -1;
    }
    fmi2ValueReference* r = (fmi2ValueReference*)malloc((total ? total : 1) * sizeof *r);
    if (!r) return -1;
    size_t k = 0;
    for (size_t i = 0; i < nvr; i++) {
        const Uvms3Var* v = &UVMS3_MAP[vr[i]];
        for (uint32_t j = 0; j < v->n; j++) r[k++] = UVMS3_VR2[v->first + j];
    }
    *out = r;
    return (long)total;
}

EXPORT fmi3Status fmi3GetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                                 size_t nValues) {
    FACE(inst);
    fmi2ValueReference* r;
    int has_time;
    long n = expand(f, "fmi3GetFloat64", vr, nvr, nValues, "RT", &r, &has_time);
    if (n < 0) return fmi3Error;
    int s = fmi2OK;
    if (!has_time) {
        s = n ? fmi2GetReal(f->g, r, (size_t)n, values) : fmi2OK;
    } else { /* variable by variable: time is the guard's clock */
        size_t k = 0;
        for (size_t i = 0; i < nvr && s <= fmi2Warning; i++) {
            const Uvms3Var* v = &UVMS3_MAP[vr[i]];
            if (v->type == T_TIME) {
                values[k] = f->g->time;
            } else {
                int si = fmi2GetReal(f->g, r + k, v->n, values + k);
                if (si > s) s = si;
            }
            k += v->n;
        }
    }
    free(r);
    return (fmi3Status)s;
}

EXPORT fmi3Status fmi3SetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[],
                                 size_t nValues) {
    FACE(inst);
    fmi2ValueReference* r;
    int has_time;
    long n = expand(f, "fmi3SetFloat64", vr, nvr, nValues, "R", &r, &has_time);
    if (n < 0) return fmi3Error;
    int s = n ? fmi2SetReal(f->g, r, (size_t)n, values) : fmi2OK;
    free(r);
    return (fmi3Status)s;
}

EXPORT fmi3Status fmi3GetInt32(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 values[],
                               size_t nValues) {
    FACE(inst);
    fmi2ValueReference* r;
    int has_time;
    long n = expand(f, "fmi3GetInt32", vr, nvr, nValues, "I", &r, &has_time);
    if (n < 0) return fmi3Error;
    int s = n ? fmi2GetInteger(f->g, r, (size_t)n, (fmi2Integer*)values) : fmi2OK;
    free(r);
    return (fmi3Status)s;
}

EXPORT fmi3Status fmi3SetInt32(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 values[],
                               size_t nValues) {
    FACE(inst);
    fmi2ValueReference* r;
    int has_time;
    long n = expand(f, "fmi3SetInt32", vr, nvr, nValues, "I", &r, &has_time);
    if (n < 0) return fmi3Error;
    int s = n ? fmi2SetInteger(f->g, r, (size_t)n, (const fmi2Integer*)values) : fmi2OK;
    free(r);
    return (fmi3Status)s;
}

/* Enumerations: the Int64 functions (FMI 3.0 section 2.2.6.6) */
EXPORT fmi3Status fmi3GetInt64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, fmi3Int64 values[],
                               size_t nValues) {
    FACE(inst);
    fmi2ValueReference* r;
    int has_time;
    long n = expand(f, "fmi3GetInt64", vr, nvr, nValues, "E", &r, &has_time);
    if (n < 0) return fmi3Error;
    int* tmp = (int*)malloc((n ? n : 1) * sizeof(int));
    int s = tmp ? (n ? fmi2GetInteger(f->g, r, (size_t)n, tmp) : fmi2OK) : fmi2Error;
    if (tmp && s <= fmi2Warning)
        for (long i = 0; i < n; i++) values[i] = tmp[i];
    free(tmp);
    free(r);
    return (fmi3Status)s;
}

EXPORT fmi3Status fmi3SetInt64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, const fmi3Int64 values[],
                               size_t nValues) {
    FACE(inst);
    fmi2ValueReference* r;
    int has_time;
    long n = expand(f, "fmi3SetInt64", vr, nvr, nValues, "E", &r, &has_time);
    if (n < 0) return fmi3Error;
    int* tmp = (int*)malloc((n ? n : 1) * sizeof(int));
    int s = fmi2Error;
    if (tmp) {
        s = fmi2OK;
        for (long i = 0; i < n; i++) {
            if (values[i] < INT32_MIN || values[i] > INT32_MAX) {
                face_log(f, fmi3Error, "fmi3SetInt64: value %lld of value reference %u is out of range", (long long)values[i],
                         (unsigned)vr[0]);
                s = fmi2Error;
                break;
            }
            tmp[i] = (int)values[i];
        }
        if (s == fmi2OK && n) s = fmi2SetInteger(f->g, r, (size_t)n, tmp);
    }
    free(tmp);
    free(r);
    return (fmi3Status)s;
}

EXPORT fmi3Status fmi3GetBoolean(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean values[],
                                 size_t nValues) {
    FACE(inst);
    fmi2ValueReference* r;
    int has_time;
    long n = expand(f, "fmi3GetBoolean", vr, nvr, nValues, "B", &r, &has_time);
    if (n < 0) return fmi3Error;
    int* tmp = (int*)malloc((n ? n : 1) * sizeof(int));
    int s = tmp ? (n ? fmi2GetBoolean(f->g, r, (size_t)n, tmp) : fmi2OK) : fmi2Error;
    if (tmp && s <= fmi2Warning)
        for (long i = 0; i < n; i++) values[i] = tmp[i] != 0;
    free(tmp);
    free(r);
    return (fmi3Status)s;
}

EXPORT fmi3Status fmi3SetBoolean(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, const fmi3Boolean values[],
                                 size_t nValues) {
    FACE(inst);
    fmi2ValueReference* r;
    int has_time;
    long n = expand(f, "fmi3SetBoolean", vr, nvr, nValues, "B", &r, &has_time);
    if (n < 0) return fmi3Error;
    int* tmp = (int*)malloc((n ? n : 1) * sizeof(int));
    int s = fmi2Error;
    if (tmp) {
        for (long i = 0; i < n; i++) tmp[i] = values[i] ? 1 : 0;
        s = n ? fmi2SetBoolean(f->g, r, (size_t)n, tmp) : fmi2OK;
    }
    free(tmp);
    free(r);
    return (fmi3Status)s;
}

EXPORT fmi3Status fmi3GetString(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, fmi3String values[],
                                size_t nValues) {
    FACE(inst);
    fmi2ValueReference* r;
    int has_time;
    long n = expand(f, "fmi3GetString", vr, nvr, nValues, "S", &r, &has_time);
    if (n < 0) return fmi3Error;
    int s = n ? fmi2GetString(f->g, r, (size_t)n, values) : fmi2OK;
    free(r);
    return (fmi3Status)s;
}

EXPORT fmi3Status fmi3SetString(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, const fmi3String values[],
                                size_t nValues) {
    FACE(inst);
    fmi2ValueReference* r;
    int has_time;
    long n = expand(f, "fmi3SetString", vr, nvr, nValues, "S", &r, &has_time);
    if (n < 0) return fmi3Error;
    int s = n ? fmi2SetString(f->g, r, (size_t)n, values) : fmi2OK;
    free(r);
    return (fmi3Status)s;
}

/* ---- stepping and state --------------------------------------------------------------------- */
EXPORT fmi3Status fmi3DoStep(fmi3Instance inst, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                             fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean* eventHandlingNeeded,
                             fmi3Boolean* terminateSimulation, fmi3Boolean* earlyReturn,
                             fmi3Float64* lastSuccessfulTime) {
    FACE(inst);
    int s = fmi2DoStep(f->g, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint);
    if (eventHandlingNeeded) *eventHandlingNeeded = false;
    if (terminateSimulation) *terminateSimulation = false;
    if (earlyReturn) *earlyReturn = false;
    if (lastSuccessfulTime) *lastSuccessfulTime = f->g->time;
    return (fmi3Status)s;
}

EXPORT fmi3Status fmi3GetFMUState(fmi3Instance inst, fmi3FMUState* state) {
    FACE(inst);
    return (fmi3Status)fmi2GetFMUstate(f->g, (fmi2FMUstate*)state);
}

EXPORT fmi3Status fmi3SetFMUState(fmi3Instance inst, fmi3FMUState state) {
    FACE(inst);
    return (fmi3Status)fmi2SetFMUstate(f->g, (fmi2FMUstate)state);
}

EXPORT fmi3Status fmi3FreeFMUState(fmi3Instance inst, fmi3FMUState* state) {
    FACE(inst);
    return (fmi3Status)fmi2FreeFMUstate(f->g, (fmi2FMUstate*)state);
}

EXPORT fmi3Status fmi3SerializedFMUStateSize(fmi3Instance inst, fmi3FMUState state, size_t* size) {
    FACE(inst);
    return (fmi3Status)fmi2SerializedFMUstateSize(f->g, (fmi2FMUstate)state, size);
}

EXPORT fmi3Status fmi3SerializeFMUState(fmi3Instance inst, fmi3FMUState state, fmi3Byte serializedState[], size_t size) {
    FACE(inst);
    return (fmi3Status)fmi2SerializeFMUstate(f->g, (fmi2FMUstate)state, (fmi2Byte*)serializedState, size);
}

EXPORT fmi3Status fmi3DeserializeFMUState(fmi3Instance inst, const fmi3Byte serializedState[], size_t size,
                                          fmi3FMUState* state) {
    FACE(inst);
    return (fmi3Status)fmi2DeSerializeFMUstate(f->g, (const fmi2Byte*)serializedState, size, (fmi2FMUstate*)state);
}

/* ---- what this FMU does not provide ---------------------------------------------------------- */
#define UNSUPPORTED(fname)                                                                       \
    do {                                                                                         \
        Face* f_ = (Face*)(inst);                                                                \
        face_log(f_, fmi3Error, "%s: not provided by this co-simulation FMU (uvms_fmu guard3.c)", fname); \
        return fmi3Error;                                                                        \
    } while (0)

EXPORT fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                                 fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                                 fmi3InstanceEnvironment instanceEnvironment,
                                                 fmi3LogMessageCallback logMessage) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "this FMU supports co-simulation only");
    return NULL;
}

EXPORT fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                                      fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                                      fmi3InstanceEnvironment instanceEnvironment,
                                                      fmi3LogMessageCallback logMessage,
                                                      fmi3ClockUpdateCallback clockUpdate,
                                                      fmi3LockPreemptionCallback lockPreemption,
                                                      fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "this FMU supports co-simulation only");
    return NULL;
}

EXPORT fmi3Status fmi3EnterEventMode(fmi3Instance inst) { UNSUPPORTED("fmi3EnterEventMode"); }
EXPORT fmi3Status fmi3EnterStepMode(fmi3Instance inst) { UNSUPPORTED("fmi3EnterStepMode"); }
EXPORT fmi3Status fmi3EnterConfigurationMode(fmi3Instance inst) { UNSUPPORTED("fmi3EnterConfigurationMode"); }
EXPORT fmi3Status fmi3ExitConfigurationMode(fmi3Instance inst) { UNSUPPORTED("fmi3ExitConfigurationMode"); }
EXPORT fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance inst) { UNSUPPORTED("fmi3EvaluateDiscreteStates"); }
EXPORT fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance inst) { UNSUPPORTED("fmi3EnterContinuousTimeMode"); }

#define UNSUPPORTED_GETSET(T, Name)                                                                          \
    EXPORT fmi3Status fmi3Get##Name(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, T values[], \
                                    size_t nValues) {                                                        \
        (void)vr, (void)nvr, (void)values, (void)nValues;                                                    \
        UNSUPPORTED("fmi3Get" #Name " (this FMU has no " #Name " variables)");                               \
    }                                                                                                        \
    EXPORT fmi3Status fmi3Set##Name(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,            \
                                    const T values[], size_t nValues) {                                      \
        (void)vr, (void)nvr, (void)values, (void)nValues;                                                    \
        UNSUPPORTED("fmi3Set" #Name " (this FMU has no " #Name " variables)");                               \
    }
UNSUPPORTED_GETSET(fmi3Float32, Float32)
UNSUPPORTED_GETSET(fmi3Int8, Int8)
UNSUPPORTED_GETSET(fmi3UInt8, UInt8)
UNSUPPORTED_GETSET(fmi3Int16, Int16)
UNSUPPORTED_GETSET(fmi3UInt16, UInt16)
UNSUPPORTED_GETSET(fmi3UInt32, UInt32)
UNSUPPORTED_GETSET(fmi3UInt64, UInt64)

EXPORT fmi3Status fmi3GetBinary(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                                fmi3Binary values[], size_t nValues) {
    (void)vr, (void)nvr, (void)valueSizes, (void)values, (void)nValues;
    UNSUPPORTED("fmi3GetBinary");
}
EXPORT fmi3Status fmi3SetBinary(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                                const fmi3Binary values[], size_t nValues) {
    (void)vr, (void)nvr, (void)valueSizes, (void)values, (void)nValues;
    UNSUPPORTED("fmi3SetBinary");
}
EXPORT fmi3Status fmi3GetClock(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    (void)vr, (void)nvr, (void)values;
    UNSUPPORTED("fmi3GetClock");
}
EXPORT fmi3Status fmi3SetClock(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
    (void)vr, (void)nvr, (void)values;
    UNSUPPORTED("fmi3SetClock");
}
EXPORT fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance inst, fmi3ValueReference vr, size_t* n) {
    (void)vr, (void)n;
    UNSUPPORTED("fmi3GetNumberOfVariableDependencies");
}
EXPORT fmi3Status fmi3GetVariableDependencies(fmi3Instance inst, fmi3ValueReference dependent,
                                              size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                              size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                              size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    UNSUPPORTED("fmi3GetVariableDependencies");
}
EXPORT fmi3Status fmi3GetDirectionalDerivative(fmi3Instance inst, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                               const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                               size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    UNSUPPORTED("fmi3GetDirectionalDerivative");
}
EXPORT fmi3Status fmi3GetAdjointDerivative(fmi3Instance inst, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                           const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                           size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    UNSUPPORTED("fmi3GetAdjointDerivative");
}
EXPORT fmi3Status fmi3GetIntervalDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                         fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)intervals, (void)qualifiers;
    UNSUPPORTED("fmi3GetIntervalDecimal");
}
EXPORT fmi3Status fmi3GetIntervalFraction(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                          fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                          fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions, (void)qualifiers;
    UNSUPPORTED("fmi3GetIntervalFraction");
}
EXPORT fmi3Status fmi3GetShiftDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    UNSUPPORTED("fmi3GetShiftDecimal");
}
EXPORT fmi3Status fmi3GetShiftFraction(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                       fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    UNSUPPORTED("fmi3GetShiftFraction");
}
EXPORT fmi3Status fmi3SetIntervalDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                         const fmi3Float64 intervals[]) {
    (void)vr, (void)nvr, (void)intervals;
    UNSUPPORTED("fmi3SetIntervalDecimal");
}
EXPORT fmi3Status fmi3SetIntervalFraction(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                          const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    UNSUPPORTED("fmi3SetIntervalFraction");
}
EXPORT fmi3Status fmi3SetShiftDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                      const fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    UNSUPPORTED("fmi3SetShiftDecimal");
}
EXPORT fmi3Status fmi3SetShiftFraction(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                       const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    UNSUPPORTED("fmi3SetShiftFraction");
}
EXPORT fmi3Status fmi3UpdateDiscreteStates(fmi3Instance inst, fmi3Boolean* discreteStatesNeedUpdate,
                                           fmi3Boolean* terminateSimulation, fmi3Boolean* nominalsOfContinuousStatesChanged,
                                           fmi3Boolean* valuesOfContinuousStatesChanged, fmi3Boolean* nextEventTimeDefined,
                                           fmi3Float64* nextEventTime) {
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged, (void)nextEventTimeDefined, (void)nextEventTime;
    UNSUPPORTED("fmi3UpdateDiscreteStates");
}
EXPORT fmi3Status fmi3CompletedIntegratorStep(fmi3Instance inst, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                              fmi3Boolean* enterEventMode, fmi3Boolean* terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    UNSUPPORTED("fmi3CompletedIntegratorStep");
}
EXPORT fmi3Status fmi3SetTime(fmi3Instance inst, fmi3Float64 time) {
    (void)time;
    UNSUPPORTED("fmi3SetTime");
}
EXPORT fmi3Status fmi3SetContinuousStates(fmi3Instance inst, const fmi3Float64 x[], size_t nx) {
    (void)x, (void)nx;
    UNSUPPORTED("fmi3SetContinuousStates");
}
EXPORT fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance inst, fmi3Float64 derivatives[], size_t nx) {
    (void)derivatives, (void)nx;
    UNSUPPORTED("fmi3GetContinuousStateDerivatives");
}
EXPORT fmi3Status fmi3GetEventIndicators(fmi3Instance inst, fmi3Float64 eventIndicators[], size_t n) {
    (void)eventIndicators, (void)n;
    UNSUPPORTED("fmi3GetEventIndicators");
}
EXPORT fmi3Status fmi3GetContinuousStates(fmi3Instance inst, fmi3Float64 x[], size_t nx) {
    (void)x, (void)nx;
    UNSUPPORTED("fmi3GetContinuousStates");
}
EXPORT fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance inst, fmi3Float64 nominals[], size_t nx) {
    (void)nominals, (void)nx;
    UNSUPPORTED("fmi3GetNominalsOfContinuousStates");
}
EXPORT fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance inst, size_t* n) {
    (void)n;
    UNSUPPORTED("fmi3GetNumberOfEventIndicators");
}
EXPORT fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance inst, size_t* n) {
    (void)n;
    UNSUPPORTED("fmi3GetNumberOfContinuousStates");
}
EXPORT fmi3Status fmi3GetOutputDerivatives(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                           const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    (void)vr, (void)nvr, (void)orders, (void)values, (void)nValues;
    UNSUPPORTED("fmi3GetOutputDerivatives");
}
EXPORT fmi3Status fmi3ActivateModelPartition(fmi3Instance inst, fmi3ValueReference clockReference,
                                             fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    UNSUPPORTED("fmi3ActivateModelPartition");
}
