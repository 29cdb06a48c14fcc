/*
 * FMI 2.0 guard: the shared library a uvms_fmu FMU exposes as binaries/<platform>/<id>.so.
 *
 * It forwards every FMI 2.0 co-simulation call to pythonfmu's native wrapper (shipped beside it
 * as <id>.pythonfmu.so) and adds what that wrapper (pythonfmu 0.7.0) lacks:
 *
 *  - the FMI 2.0 state machine (section 4.2.4): a call in the wrong state returns fmi2Error and
 *    logs the call and the state; fmi2DoStep rejects a step size that is not positive and finite
 *    and a communication point that does not match the FMU's time;
 *  - fmi2Error as a status: pythonfmu turns any Python exception into fmi2Fatal and then frees the
 *    Python instance while still using it (the next call crashes the host). The Python side of
 *    these FMUs never raises into pythonfmu; it reports a rejected value through
 *    uvms_fmi_report(), and the guard returns the worst reported status;
 *  - error messages always reach the host's logger (pythonfmu forwards messages only when the
 *    host switched debug logging on);
 *  - a fatal error leaves the instance marked unusable: later calls return fmi2Error instead of
 *    touching freed memory, and fmi2FreeInstance does not free it twice;
 *  - serialised FMU states carry a versioned header (magic, format version, GUID, length,
 *    CRC-32); bytes that this FMU did not write are rejected with fmi2Error;
 *  - plain values without entering Python: the Python slave (uvms_fmu/fmi/slave.py) shares its
 *    value arrays, its per-value-reference tables (type, settable before/after initialisation,
 *    output, bounds) and its flags (outputs stale, set up, initialised) through
 *    uvms_fmi_share() when it is created; fmi2Get/SetReal, Integer and Boolean are then served
 *    here from that memory when every value reference of the call is of the call's type, every
 *    value to set is settable and within its bounds, and no output read is stale. Any other call
 *    (a rejected value, an unknown value reference, an output to recompute, a String) goes to
 *    the Python side as before, which gives the same statuses and messages as always. fmi2DoStep
 *    calls the slave's do_step directly (a ctypes callback it shared) and checks the outputs
 *    for finiteness here; the Python side formats the message when one is not.
 *
 * Plain C99 + POSIX (dlopen, dladdr); it includes no FMI header, declaring the few FMI 2.0 types
 * it needs itself, so that the build needs nothing but a C compiler.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EXPORT __attribute__((visibility("default")))

/* ---- FMI 2.0 types (fmi2TypesPlatform.h, fmi2FunctionTypes.h) ------------------------------ */
typedef void* fmi2Component;
typedef void* fmi2ComponentEnvironment;
typedef void* fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char* fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void* (*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void*);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

/* ---- states (bit flags, so that a call's allowed states are one mask) ---------------------- */
enum {
    S_INSTANTIATED = 1, S_INIT = 2, S_STEP_COMPLETE = 4, S_STEP_FAILED = 8,
    S_TERMINATED = 16, S_ERROR = 32, S_FATAL = 64
};
#define S_ANY_ALIVE (S_INSTANTIATED | S_INIT | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)

static const char* state_name(int s) {
    switch (s) {
    case S_INSTANTIATED: return "Instantiated";
    case S_INIT: return "InitializationMode";
    case S_STEP_COMPLETE: return "StepComplete";
    case S_STEP_FAILED: return "StepFailed";
    case S_TERMINATED: return "Terminated";
    case S_ERROR: return "Error";
    case S_FATAL: return "Fatal";
    }
    return "?";
}

/* what the Python slave shares (uvms_fmu/fmi/slave.py _Shared, the same layout); the memory
 * belongs to the Python instance and lives as long as it does (until fmi2FreeInstance, or
 * fmi2Reset, which creates a new instance that shares again) */
#define SHARE_VERSION 2u
enum { FLAG_DIRTY = 0, FLAG_SET_UP = 1, FLAG_INITIALIZED = 2 };
enum { KIND_REAL = 0, KIND_INTEGER = 1, KIND_BOOLEAN = 2, KIND_STRING = 3 };
typedef struct {
    uint32_t version;
    uint32_t n_real;              /* value references 0 .. n_real-1 are Real, index into real */
    uint32_t n;                   /* value references n_real .. n-1: index vr - n_real into ints */
    int32_t has_compute;          /* the slave recomputes outputs after a set (direct feedthrough) */
    double* real;                 /* [n_real] */
    int32_t* ints;                /* [n - n_real] Integer and Boolean values (0/1) */
    const uint8_t* kind;          /* [n] KIND_* */
    const uint8_t* settable_init; /* [n] settable before the end of initialisation */
    const uint8_t* settable_run;  /* [n] settable afterwards */
    const uint8_t* is_output;     /* [n] */
    const double* lo;             /* [n_real] bounds (-DBL_MAX/DBL_MAX when none) */
    const double* hi;
    const int64_t* ilo;           /* [n - n_real] Integer bounds (INT64_MIN/MAX when none) */
    const int64_t* ihi;
    int32_t* flags;               /* [3] FLAG_*: outputs stale, setup() done, initialised */
    /* into Python (ctypes callbacks; each reports its own failure through uvms_fmi_report):
     * recompute the stale outputs (0: done, else failed); report the non-finite outputs among
     * vr[0..n-1] of an fmi2GetReal; report the non-finite outputs after a step from t by h */
    int (*refresh)(void);
    void (*report_get)(const fmi2ValueReference* vr, size_t n);
    void (*report_step)(double t, double h);
    /* TableSlave.do_step(t, h): 0 when it succeeded, else the status it reported */
    int (*do_step)(double t, double h);
    /* the FMU state calls (version 2): TableSlave._get_fmu_state, a new reference to the Python
     * state object in the form pythonfmu's wrapper keeps (a PyObject*, which its
     * fmi2FreeFMUstate and fmi2SerializeFMUstate then take as their own), or a borrowed None
     * after reporting a failure; TableSlave._set_fmu_state of such an object (or of one
     * pythonfmu made: fmi2DeSerializeFMUstate), 0 (a failure is reported) */
    void* (*get_state)(void);
    int (*set_state)(void* state);
} Shared;

typedef struct {
    fmi2Component inner;
    const fmi2CallbackFunctions* cb;
    int shared;   /* sh holds what the Python instance shared */
    Shared sh;
    char name[256];
    char guid[64];
    int state;
    double time;
} Guard;

/* the saved state: pythonfmu's state object plus the guard's own */
typedef struct {
    uint32_t magic;
    fmi2FMUstate inner;
    int state;
    double time;
} GState;
#define GSTATE_MAGIC 0x55564d53u

/* ---- the inner library (pythonfmu's wrapper) ------------------------------------------------ */
typedef struct {
    void* handle;
    fmi2Component (*instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions*, fmi2Boolean, fmi2Boolean);
    void (*freeInstance)(fmi2Component);
    fmi2Status (*setDebugLogging)(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
    fmi2Status (*setupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
    fmi2Status (*enterInitializationMode)(fmi2Component);
    fmi2Status (*exitInitializationMode)(fmi2Component);
    fmi2Status (*terminate)(fmi2Component);
    fmi2Status (*reset)(fmi2Component);
    fmi2Status (*getReal)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
    fmi2Status (*getInteger)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Integer[]);
    fmi2Status (*getBoolean)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Boolean[]);
    fmi2Status (*getString)(fmi2Component, const fmi2ValueReference[], size_t, fmi2String[]);
    fmi2Status (*setReal)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Real[]);
    fmi2Status (*setInteger)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[]);
    fmi2Status (*setBoolean)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Boolean[]);
    fmi2Status (*setString)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2String[]);
    fmi2Status (*getFMUstate)(fmi2Component, fmi2FMUstate*);
    fmi2Status (*setFMUstate)(fmi2Component, fmi2FMUstate);
    fmi2Status (*freeFMUstate)(fmi2Component, fmi2FMUstate*);
    fmi2Status (*serializedFMUstateSize)(fmi2Component, fmi2FMUstate, size_t*);
    fmi2Status (*serializeFMUstate)(fmi2Component, fmi2FMUstate, fmi2Byte[], size_t);
    fmi2Status (*deSerializeFMUstate)(fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate*);
    fmi2Status (*doStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
    fmi2Status (*getBooleanStatus)(fmi2Component, const fmi2StatusKind, fmi2Boolean*);
    fmi2Status (*getRealStatus)(fmi2Component, const fmi2StatusKind, fmi2Real*);
} Inner;

static Inner g_inner;
static char g_inner_error[8192];
static pthread_once_t g_inner_once = PTHREAD_ONCE_INIT;

static void close_inner(void) {
    if (!g_inner.handle) return;
    /* the first copy of the wrapper a process loads is marked NODELETE by the loader (it binds
     * libstdc++'s unique symbols) and stays loaded whatever dlclose does: release its PyState
     * explicitly, so that the exit sequence finds it already reset */
    void (*fin)(void) = (void (*)(void))dlsym(g_inner.handle, "finalizePythonInterpreter");
    if (fin) fin();
    dlclose(g_inner.handle);
    g_inner.handle = NULL;
}

static void load_inner(void) {
    Dl_info info;
    char path[4096];
    if (!dladdr((void*)&load_inner, &info) || !info.dli_fname) {
        snprintf(g_inner_error, sizeof g_inner_error, "cannot locate the FMU's own binary (dladdr failed)");
        return;
    }
    size_t n = strlen(info.dli_fname);
    const char* ext = strrchr(info.dli_fname, '.');
    size_t stem = ext ? (size_t)(ext - info.dli_fname) : n;
    if (stem + 32 >= sizeof path) {
        snprintf(g_inner_error, sizeof g_inner_error, "binary path too long");
        return;
    }
    memcpy(path, info.dli_fname, stem);
    snprintf(path + stem, sizeof path - stem, ".pythonfmu%s", ext ? ext : "");
    void* h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        snprintf(g_inner_error, sizeof g_inner_error, "cannot load %s: %s", path, dlerror());
        return;
    }
#define SYM(field, name) *(void**)(&g_inner.field) = dlsym(h, name)
    SYM(instantiate, "fmi2Instantiate");
    SYM(freeInstance, "fmi2FreeInstance");
    SYM(setDebugLogging, "fmi2SetDebugLogging");
    SYM(setupExperiment, "fmi2SetupExperiment");
    SYM(enterInitializationMode, "fmi2EnterInitializationMode");
    SYM(exitInitializationMode, "fmi2ExitInitializationMode");
    SYM(terminate, "fmi2Terminate");
    SYM(reset, "fmi2Reset");
    SYM(getReal, "fmi2GetReal");
    SYM(getInteger, "fmi2GetInteger");
    SYM(getBoolean, "fmi2GetBoolean");
    SYM(getString, "fmi2GetString");
    SYM(setReal, "fmi2SetReal");
    SYM(setInteger, "fmi2SetInteger");
    SYM(setBoolean, "fmi2SetBoolean");
    SYM(setString, "fmi2SetString");
    SYM(getFMUstate, "fmi2GetFMUstate");
    SYM(setFMUstate, "fmi2SetFMUstate");
    SYM(freeFMUstate, "fmi2FreeFMUstate");
    SYM(serializedFMUstateSize, "fmi2SerializedFMUstateSize");
    SYM(serializeFMUstate, "fmi2SerializeFMUstate");
    SYM(deSerializeFMUstate, "fmi2DeSerializeFMUstate");
    SYM(doStep, "fmi2DoStep");
    SYM(getBooleanStatus, "fmi2GetBooleanStatus");
    SYM(getRealStatus, "fmi2GetRealStatus");
#undef SYM
    if (!g_inner.instantiate || !g_inner.freeInstance || !g_inner.doStep || !g_inner.getReal) {
        snprintf(g_inner_error, sizeof g_inner_error, "%s lacks FMI 2.0 functions", path);
        return;
    }
    g_inner.handle = h;
    /* pythonfmu 0.7.0's wrapper must not reach the process's exit with its PyState alive:
     * exit() first runs the C++ destructor of its static PyState pointer, then the loader runs
     * its __attribute__((destructor)), which resets that already destroyed pointer and frees
     * the control block a second time ("corrupted double-linked list" at exit, found with
     * valgrind and LD_DEBUG). close_inner resets it first. atexit() from a shared library runs
     * at exit or when this library is unloaded, whichever comes first, and before the
     * wrapper's own exit handlers (registered earlier, run later). */
    atexit(close_inner);
}

/* ---- the channel from the Python side --------------------------------------------------------
 * Calls are synchronous: the guard records which instance it is serving on this thread; the
 * Python code of that instance reports through uvms_fmi_report() (via ctypes) and the guard
 * returns the worst status reported during the call. */
static __thread Guard* t_current;
static __thread int t_reported;

static const char* category_of(int status) {
    switch (status) {
    case fmi2OK: return "logAll";
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    default: return "logStatusFatal";
    }
}

static void glog(const Guard* g, int status, const char* fmt, ...) {
    char msg[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (g && g->cb && g->cb->logger)
        g->cb->logger(g->cb->componentEnvironment, g->name, (fmi2Status)status, category_of(status), "%s", msg);
}

EXPORT void uvms_fmi_report(int status, const char* message) {
    if (status > t_reported) t_reported = status;
    if (message && t_current) glog(t_current, status, "%s", message);
}

/* 1 when this library is the guard (the Python side checks before using the channel); 2: it
 * also takes the values through uvms_fmi_share; 3: and the FMU state calls (Shared version 2) */
EXPORT int uvms_fmi_guard_version(void) { return 3; }

/* called by the Python instance being created (inside fmi2Instantiate or fmi2Reset): the guard
 * serves plain values from the memory described by *s from now on; 1 when accepted */
EXPORT int uvms_fmi_share(const Shared* s) {
    if (!t_current || !s || s->version != SHARE_VERSION || s->n < s->n_real || !s->flags ||
        (s->n_real && (!s->real || !s->lo || !s->hi)) || (s->n > s->n_real && (!s->ints || !s->ilo || !s->ihi)) ||
        (s->n && (!s->kind || !s->settable_init || !s->settable_run || !s->is_output)) || !s->refresh ||
        !s->report_get || !s->report_step || !s->do_step || !s->get_state || !s->set_state)
        return 0;
    t_current->sh = *s;
    t_current->shared = 1;
    return 1;
}

/* ---- plain values served from the shared memory: each returns 1 when it served the call, 0
 * when the call must go to the Python side (which then checks and reports as it always did) */
static int fast_get_real(const Shared* s, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    if (!s->flags[FLAG_SET_UP]) {
        /* initialisation mode before setup(): an output read builds the model first (Python) */
        for (size_t i = 0; i < nvr; i++)
            if (vr[i] >= s->n_real || s->is_output[vr[i]]) return 0;
    } else {
        int outputs = 0;
        for (size_t i = 0; i < nvr; i++) {
            if (vr[i] >= s->n_real) return 0;
            outputs |= s->is_output[vr[i]];
        }
        if (outputs && s->flags[FLAG_DIRTY]) {
            /* stale outputs with direct feedthrough: recomputed by the Python side, then checked
             * here as TableSlave.get_real does (the requested outputs must be finite); on a
             * failure (reported) the values are zeros as there */
            int failed = s->refresh() != 0;
            for (size_t i = 0; i < nvr && !failed; i++)
                if (s->is_output[vr[i]] && !isfinite(s->real[vr[i]])) {
                    s->report_get(vr, nvr);
                    failed = 1;
                }
            if (failed) {
                for (size_t i = 0; i < nvr; i++) value[i] = 0.0;
                return 1;
            }
        }
    }
    for (size_t i = 0; i < nvr; i++) value[i] = s->real[vr[i]];
    return 1;
}

/* 1 when every Real output is finite (checked after each step, as TableSlave.do_step did) */
static int outputs_finite(const Shared* s) {
    for (uint32_t r = 0; r < s->n_real; r++)
        if (s->is_output[r] && !isfinite(s->real[r])) return 0;
    return 1;
}

static int fast_get_int(const Shared* s, int kind, const fmi2ValueReference vr[], size_t nvr, int value[]) {
    for (size_t i = 0; i < nvr; i++)
        if (vr[i] < s->n_real || vr[i] >= s->n || s->kind[vr[i]] != kind) return 0;
    for (size_t i = 0; i < nvr; i++) value[i] = s->ints[vr[i] - s->n_real];
    return 1;
}

/* after a set (as TableSlave.set_real): before the end of initialisation the model is rebuilt
 * before the next read; outputs with direct feedthrough are recomputed before the next read */
static void after_set(Shared* s) {
    if (!s->flags[FLAG_INITIALIZED]) s->flags[FLAG_SET_UP] = 0;
    s->flags[FLAG_DIRTY] = s->has_compute ? 1 : 0;
}

static int fast_set_real(Shared* s, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    const uint8_t* ok = s->flags[FLAG_INITIALIZED] ? s->settable_run : s->settable_init;
    for (size_t i = 0; i < nvr; i++) {
        fmi2ValueReference r = vr[i];
        /* the negated test also sends NaN to the Python side */
        if (r >= s->n_real || !ok[r] || !(value[i] >= s->lo[r] && value[i] <= s->hi[r])) return 0;
    }
    for (size_t i = 0; i < nvr; i++) s->real[vr[i]] = value[i];
    after_set(s);
    return 1;
}

static int fast_set_int(Shared* s, int kind, const fmi2ValueReference vr[], size_t nvr, const int value[]) {
    const uint8_t* ok = s->flags[FLAG_INITIALIZED] ? s->settable_run : s->settable_init;
    for (size_t i = 0; i < nvr; i++) {
        fmi2ValueReference r = vr[i];
        if (r < s->n_real || r >= s->n || s->kind[r] != kind || !ok[r]) return 0;
        if (kind == KIND_INTEGER && (value[i] < s->ilo[r - s->n_real] || value[i] > s->ihi[r - s->n_real])) return 0;
    }
    for (size_t i = 0; i < nvr; i++)
        s->ints[vr[i] - s->n_real] = kind == KIND_BOOLEAN ? (value[i] != 0) : value[i];
    after_set(s);
    return 1;
}

/* 1 while this copy of the library is serving an FMI call on this thread: the Python side
 * checks it when its instance is created (inside fmi2Instantiate), so that it reports to the
 * copy the host loaded, not to another copy of the same file */
EXPORT int uvms_fmi_guard_serving(void) { return t_current != NULL; }

/* ---- the registry of live instances ----------------------------------------------------------
 * Every instance fmi2Instantiate returned and fmi2FreeInstance has not yet freed. A call on any
 * other pointer (freed, never created, another FMU's, garbage) is answered with fmi2Error before
 * anything behind the pointer is read: the host gets an error, not a crash or a silent write into
 * freed memory. A handful of instances per process: a linear scan under a mutex. */
static pthread_mutex_t g_live_lock = PTHREAD_MUTEX_INITIALIZER;
static Guard** g_live;
static size_t g_live_n, g_live_cap;

static int live_add(Guard* g) {
    int ok = 1;
    pthread_mutex_lock(&g_live_lock);
    if (g_live_n == g_live_cap) {
        size_t cap = g_live_cap ? 2 * g_live_cap : 16;
        Guard** p = (Guard**)realloc(g_live, cap * sizeof *p);
        if (p) {
            g_live = p;
            g_live_cap = cap;
        } else {
            ok = 0;
        }
    }
    if (ok) g_live[g_live_n++] = g;
    pthread_mutex_unlock(&g_live_lock);
    return ok;
}

static int live_has(const void* c) {
    int hit = 0;
    pthread_mutex_lock(&g_live_lock);
    for (size_t i = 0; i < g_live_n && !hit; i++) hit = (const void*)g_live[i] == c;
    pthread_mutex_unlock(&g_live_lock);
    return hit;
}

static int live_remove(const void* c) {
    int hit = 0;
    pthread_mutex_lock(&g_live_lock);
    for (size_t i = 0; i < g_live_n; i++) {
        if ((const void*)g_live[i] == c) {
            g_live[i] = g_live[--g_live_n];
            hit = 1;
            break;
        }
    }
    pthread_mutex_unlock(&g_live_lock);
    return hit;
}

/* the number of live instances (tests) */
EXPORT int uvms_fmi_live_instances(void) {
    pthread_mutex_lock(&g_live_lock);
    int n = (int)g_live_n;
    pthread_mutex_unlock(&g_live_lock);
    return n;
}

#define ENTER(c, fname, allowed)                                                               \
    Guard* g = (Guard*)(c);                                                                    \
    if (!g || !live_has(g)) return fmi2Error; /* freed or unknown: never dereferenced */      \
    if (g->state == S_FATAL) {                                                                 \
        glog(g, fmi2Error, "%s: the instance is unusable after a fatal error", fname);         \
        return fmi2Error;                                                                      \
    }                                                                                          \
    if (!(g->state & (allowed))) {                                                             \
        glog(g, fmi2Error, "%s is not allowed in state %s (FMI 2.0 section 4.2.4)", fname,     \
             state_name(g->state));                                                            \
        return fmi2Error;                                                                      \
    }                                                                                          \
    Guard* prev_current = t_current;                                                           \
    int prev_reported = t_reported;                                                            \
    t_current = g;                                                                             \
    t_reported = fmi2OK

/* combine the inner status with what the Python side reported; a fatal status marks the
 * instance unusable */
static int finish(Guard* g, int inner_status, Guard* prev_current, int prev_reported) {
    int s = inner_status > t_reported ? inner_status : t_reported;
    t_current = prev_current;
    t_reported = prev_reported;
    if (inner_status == fmi2Fatal) g->state = S_FATAL;
    return s;
}
#define LEAVE(status) finish(g, (status), prev_current, prev_reported)

/* ---- FMI 2.0 functions ---------------------------------------------------------------------- */
EXPORT const char* fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char* fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                     fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    Guard tmp;
    memset(&tmp, 0, sizeof tmp);
    tmp.cb = functions;
    snprintf(tmp.name, sizeof tmp.name, "%s", instanceName ? instanceName : "");
    if (fmuType != fmi2CoSimulation) {
        glog(&tmp, fmi2Error, "fmi2Instantiate: this FMU supports co-simulation only (fmuType = %d)", (int)fmuType);
        return NULL;
    }
    if (!fmuResourceLocation || !*fmuResourceLocation) {
        glog(&tmp, fmi2Error, "fmi2Instantiate: no resource location given");
        return NULL;
    }
    pthread_once(&g_inner_once, load_inner);
    if (!g_inner.handle) {
        glog(&tmp, fmi2Error, "fmi2Instantiate: %s", g_inner_error);
        return NULL;
    }
    Guard* g = (Guard*)calloc(1, sizeof(Guard));
    if (!g) return NULL;
    *g = tmp;
    snprintf(g->guid, sizeof g->guid, "%s", fmuGUID ? fmuGUID : "");
    g->state = S_INSTANTIATED;
    Guard* prev_current = t_current;
    int prev_reported = t_reported;
    t_current = g;
    t_reported = fmi2OK;
    g->inner = g_inner.instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible, loggingOn);
    int reported = t_reported;
    t_current = prev_current;
    t_reported = prev_reported;
    if (!g->inner || reported >= fmi2Error) {
        glog(g, fmi2Error, "fmi2Instantiate: the Python model could not be created (see the messages above)");
        if (g->inner) g_inner.freeInstance(g->inner);
        free(g);
        return NULL;
    }
    if (!live_add(g)) {
        glog(g, fmi2Error, "fmi2Instantiate: out of memory for the instance registry");
        g_inner.freeInstance(g->inner);
        free(g);
        return NULL;
    }
    return g;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
    Guard* g = (Guard*)c;
    if (!g || !live_remove(g)) return; /* freed twice or never created: nothing to touch */
    /* after a fatal status pythonfmu has already released the Python instance: freeing it again
     * would release it twice (heap corruption); leak the small C++ wrapper instead */
    if (g->state != S_FATAL && g->inner) {
        Guard* prev_current = t_current;
        t_current = g;
        g_inner.freeInstance(g->inner);
        t_current = prev_current;
    }
    free(g);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[]) {
    ENTER(c, "fmi2SetDebugLogging", S_ANY_ALIVE);
    int s = g_inner.setDebugLogging ? g_inner.setDebugLogging(g->inner, loggingOn, n, categories) : fmi2OK;
    return LEAVE(s);
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                      fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    ENTER(c, "fmi2SetupExperiment", S_INSTANTIATED);
    if (!isfinite(startTime) || (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime))) {
        glog(g, fmi2Error, "fmi2SetupExperiment: startTime = %g s, stopTime = %g s: need finite times with stopTime >= startTime",
             startTime, stopTime);
        return LEAVE(fmi2Error);
    }
    int s = g_inner.setupExperiment(g->inner, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime);
    if (s <= fmi2Warning) g->time = startTime;
    return LEAVE(s);
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ENTER(c, "fmi2EnterInitializationMode", S_INSTANTIATED);
    int s = LEAVE(g_inner.enterInitializationMode(g->inner));
    if (s <= fmi2Warning) g->state = S_INIT;
    return s;
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ENTER(c, "fmi2ExitInitializationMode", S_INIT);
    int s = LEAVE(g_inner.exitInitializationMode(g->inner));
    if (s <= fmi2Warning) g->state = S_STEP_COMPLETE;
    else if (s < fmi2Fatal) g->state = S_ERROR;
    return s;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c) {
    ENTER(c, "fmi2Terminate", S_STEP_COMPLETE | S_STEP_FAILED | S_ERROR);
    int s = LEAVE(g_inner.terminate(g->inner));
    if (s <= fmi2Warning) g->state = S_TERMINATED;
    return s;
}

EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    ENTER(c, "fmi2Reset", S_ANY_ALIVE);
    g->shared = 0; /* pythonfmu replaces the Python instance: the new one shares its own memory */
    int s = LEAVE(g_inner.reset(g->inner));
    if (s <= fmi2Warning) {
        g->state = S_INSTANTIATED;
        g->time = 0.0;
    }
    return s;
}

#define GETTERS (S_INIT | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)
#define SETTERS (S_INSTANTIATED | S_INIT | S_STEP_COMPLETE)

#define CHECK_ARRAYS(fname, vr, nvr, values)                                                   \
    if ((nvr) > 0 && (!(vr) || !(values))) {                                                   \
        glog(g, fmi2Error, "%s: null array for %zu value references", fname, (size_t)(nvr));   \
        return LEAVE(fmi2Error);                                                               \
    }                                                                                          \
    if ((nvr) == 0) return LEAVE(fmi2OK)

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    ENTER(c, "fmi2GetReal", GETTERS);
    CHECK_ARRAYS("fmi2GetReal", vr, nvr, value);
    if (g->shared && fast_get_real(&g->sh, vr, nvr, value)) return LEAVE(fmi2OK);
    return LEAVE(g_inner.getReal(g->inner, vr, nvr, value));
}
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    ENTER(c, "fmi2GetInteger", GETTERS);
    CHECK_ARRAYS("fmi2GetInteger", vr, nvr, value);
    if (g->shared && fast_get_int(&g->sh, KIND_INTEGER, vr, nvr, value)) return LEAVE(fmi2OK);
    return LEAVE(g_inner.getInteger(g->inner, vr, nvr, value));
}
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    ENTER(c, "fmi2GetBoolean", GETTERS);
    CHECK_ARRAYS("fmi2GetBoolean", vr, nvr, value);
    if (g->shared && fast_get_int(&g->sh, KIND_BOOLEAN, vr, nvr, value)) return LEAVE(fmi2OK);
    return LEAVE(g_inner.getBoolean(g->inner, vr, nvr, value));
}
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    ENTER(c, "fmi2GetString", GETTERS);
    CHECK_ARRAYS("fmi2GetString", vr, nvr, value);
    return LEAVE(g_inner.getString(g->inner, vr, nvr, value));
}
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    ENTER(c, "fmi2SetReal", SETTERS);
    CHECK_ARRAYS("fmi2SetReal", vr, nvr, value);
    if (g->shared && fast_set_real(&g->sh, vr, nvr, value)) return LEAVE(fmi2OK);
    return LEAVE(g_inner.setReal(g->inner, vr, nvr, value));
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    ENTER(c, "fmi2SetInteger", SETTERS);
    CHECK_ARRAYS("fmi2SetInteger", vr, nvr, value);
    if (g->shared && fast_set_int(&g->sh, KIND_INTEGER, vr, nvr, value)) return LEAVE(fmi2OK);
    return LEAVE(g_inner.setInteger(g->inner, vr, nvr, value));
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    ENTER(c, "fmi2SetBoolean", SETTERS);
    CHECK_ARRAYS("fmi2SetBoolean", vr, nvr, value);
    if (g->shared && fast_set_int(&g->sh, KIND_BOOLEAN, vr, nvr, value)) return LEAVE(fmi2OK);
    return LEAVE(g_inner.setBoolean(g->inner, vr, nvr, value));
}
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    ENTER(c, "fmi2SetString", SETTERS);
    CHECK_ARRAYS("fmi2SetString", vr, nvr, value);
    for (size_t i = 0; i < nvr; i++)
        if (!value[i]) {
            glog(g, fmi2Error, "fmi2SetString: null string for value reference %u", vr[i]);
            return LEAVE(fmi2Error);
        }
    return LEAVE(g_inner.setString(g->inner, vr, nvr, value));
}

/* ---- FMU state ------------------------------------------------------------------------------ */
static GState* as_gstate(Guard* g, fmi2FMUstate s, const char* fname) {
    GState* gs = (GState*)s;
    if (!gs || gs->magic != GSTATE_MAGIC) {
        glog(g, fmi2Error, "%s: the FMU state was not made by this FMU's fmi2GetFMUstate or fmi2DeSerializeFMUstate", fname);
        return NULL;
    }
    return gs;
}

/* a state whose fmi2GetFMUstate failed on the shared path holds no Python state */
static int has_inner(Guard* g, const GState* gs, const char* fname) {
    if (gs->inner) return 1;
    glog(g, fmi2Error, "%s: the FMU state is empty (the fmi2GetFMUstate that made it failed)", fname);
    return 0;
}

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
    ENTER(c, "fmi2GetFMUstate", S_ANY_ALIVE);
    if (!FMUstate) {
        glog(g, fmi2Error, "fmi2GetFMUstate: null FMUstate pointer");
        return LEAVE(fmi2Error);
    }
    GState* gs = NULL;
    if (*FMUstate) {  /* FMI 2.0: a state given back is overwritten */
        gs = as_gstate(g, *FMUstate, "fmi2GetFMUstate");
        if (!gs) return LEAVE(fmi2Error);
        if (gs->inner) g_inner.freeFMUstate(g->inner, &gs->inner);
        gs->inner = NULL;
    } else {
        gs = (GState*)calloc(1, sizeof(GState));
        if (!gs) return LEAVE(fmi2Error);
        gs->magic = GSTATE_MAGIC;
    }
    int s;
    if (g->shared) {
        /* straight into the Python slave (one ctypes callback instead of pythonfmu's method
         * call); the object is what pythonfmu's getFMUstate would have returned */
        void* obj = g->sh.get_state();
        s = fmi2OK;
        if (t_reported >= fmi2Error) obj = NULL; /* reported; a borrowed None, not ours */
        gs->inner = obj;
    } else {
        s = g_inner.getFMUstate(g->inner, &gs->inner);
    }
    gs->state = g->state;
    gs->time = g->time;
    *FMUstate = gs;
    return LEAVE(s);
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ENTER(c, "fmi2SetFMUstate", S_ANY_ALIVE);
    GState* gs = as_gstate(g, FMUstate, "fmi2SetFMUstate");
    if (!gs) return LEAVE(fmi2Error);
    int s = g->shared ? g->sh.set_state(gs->inner) : (int)g_inner.setFMUstate(g->inner, gs->inner);
    int out = LEAVE(s);
    if (out <= fmi2Warning) {
        g->state = gs->state;
        g->time = gs->time;
    }
    return out;
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
    ENTER(c, "fmi2FreeFMUstate", S_ANY_ALIVE);
    if (!FMUstate || !*FMUstate) return LEAVE(fmi2OK);
    GState* gs = as_gstate(g, *FMUstate, "fmi2FreeFMUstate");
    if (!gs) return LEAVE(fmi2Error);
    int s = fmi2OK;
    if (gs->inner) s = g_inner.freeFMUstate(g->inner, &gs->inner);
    gs->magic = 0;
    free(gs);
    *FMUstate = NULL;
    return LEAVE(s);
}

/* serialised layout: "UVMSFST1" | u32 version | i32 state | f64 time | char guid[64] |
 * u64 payload length | payload (pythonfmu's bytes of the Python state) | u32 CRC-32 of all before */
#define SER_MAGIC "UVMSFST1"
#define SER_VERSION 1u
#define SER_HEADER (8 + 4 + 4 + 8 + 64 + 8)

static uint32_t crc32_of(const unsigned char* p, size_t n) {
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        for (int k = 0; k < 8; k++) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t* size) {
    ENTER(c, "fmi2SerializedFMUstateSize", S_ANY_ALIVE);
    GState* gs = as_gstate(g, FMUstate, "fmi2SerializedFMUstateSize");
    if (!gs || !size || !has_inner(g, gs, "fmi2SerializedFMUstateSize")) return LEAVE(fmi2Error);
    size_t n = 0;
    int s = g_inner.serializedFMUstateSize(g->inner, gs->inner, &n);
    *size = SER_HEADER + n + 4;
    return LEAVE(s);
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte bytes[], size_t size) {
    ENTER(c, "fmi2SerializeFMUstate", S_ANY_ALIVE);
    GState* gs = as_gstate(g, FMUstate, "fmi2SerializeFMUstate");
    if (!gs || !bytes || !has_inner(g, gs, "fmi2SerializeFMUstate")) return LEAVE(fmi2Error);
    size_t n = 0;
    int s = g_inner.serializedFMUstateSize(g->inner, gs->inner, &n);
    if (s > fmi2Warning) return LEAVE(s);
    if (size < SER_HEADER + n + 4) {
        glog(g, fmi2Error, "fmi2SerializeFMUstate: buffer of %zu bytes, %zu needed", size, (size_t)(SER_HEADER + n + 4));
        return LEAVE(fmi2Error);
    }
    unsigned char* p = (unsigned char*)bytes;
    uint32_t version = SER_VERSION;
    int32_t state = gs->state;
    uint64_t len = n;
    memcpy(p, SER_MAGIC, 8);
    memcpy(p + 8, &version, 4);
    memcpy(p + 12, &state, 4);
    memcpy(p + 16, &gs->time, 8);
    memset(p + 24, 0, 64);
    memcpy(p + 24, g->guid, strnlen(g->guid, 63));
    memcpy(p + 88, &len, 8);
    s = g_inner.serializeFMUstate(g->inner, gs->inner, (fmi2Byte*)(p + SER_HEADER), n);
    uint32_t crc = crc32_of(p, SER_HEADER + n);
    memcpy(p + SER_HEADER + n, &crc, 4);
    return LEAVE(s);
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate* FMUstate) {
    ENTER(c, "fmi2DeSerializeFMUstate", S_ANY_ALIVE);
    const unsigned char* p = (const unsigned char*)bytes;
    if (!p || !FMUstate || size < SER_HEADER + 4 || memcmp(p, SER_MAGIC, 8) != 0) {
        glog(g, fmi2Error, "fmi2DeSerializeFMUstate: %zu bytes that this FMU did not write (no '%s' header)", size, SER_MAGIC);
        return LEAVE(fmi2Error);
    }
    uint32_t version;
    int32_t state;
    double t;
    uint64_t len;
    char guid[65];
    memcpy(&version, p + 8, 4);
    memcpy(&state, p + 12, 4);
    memcpy(&t, p + 16, 8);
    memcpy(guid, p + 24, 64);
    guid[64] = 0;
    memcpy(&len, p + 88, 8);
    if (version != SER_VERSION) {
        glog(g, fmi2Error, "fmi2DeSerializeFMUstate: format version %u, this FMU reads version %u", version, SER_VERSION);
        return LEAVE(fmi2Error);
    }
    if (strncmp(guid, g->guid, 64) != 0) {
        glog(g, fmi2Error, "fmi2DeSerializeFMUstate: state of FMU GUID '%s', this FMU is '%s'", guid, g->guid);
        return LEAVE(fmi2Error);
    }
    if (len != size - SER_HEADER - 4) {
        glog(g, fmi2Error, "fmi2DeSerializeFMUstate: payload length %llu does not match %zu bytes", (unsigned long long)len, size);
        return LEAVE(fmi2Error);
    }
    uint32_t crc;
    memcpy(&crc, p + SER_HEADER + len, 4);
    if (crc != crc32_of(p, SER_HEADER + len)) {
        glog(g, fmi2Error, "fmi2DeSerializeFMUstate: checksum mismatch (corrupted bytes)");
        return LEAVE(fmi2Error);
    }
    if (!(state & S_ANY_ALIVE) || !isfinite(t)) {
        glog(g, fmi2Error, "fmi2DeSerializeFMUstate: invalid state %d or time in the header", state);
        return LEAVE(fmi2Error);
    }
    GState* gs = (GState*)calloc(1, sizeof(GState));
    if (!gs) return LEAVE(fmi2Error);
    gs->magic = GSTATE_MAGIC;
    gs->state = state;
    gs->time = t;
    int s = g_inner.deSerializeFMUstate(g->inner, (const fmi2Byte*)(p + SER_HEADER), (size_t)len, &gs->inner);
    int out = LEAVE(s);
    if (out > fmi2Warning) {
        if (gs->inner && out < fmi2Fatal) g_inner.freeFMUstate(g->inner, &gs->inner);
        free(gs);
        *FMUstate = NULL;
        return out;
    }
    *FMUstate = gs;
    return out;
}

/* ---- stepping ------------------------------------------------------------------------------- */
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    ENTER(c, "fmi2DoStep", S_STEP_COMPLETE);
    if (!(isfinite(h) && h > 0.0)) {
        glog(g, fmi2Error, "fmi2DoStep: communicationStepSize = %.17g s must be positive and finite", h);
        return LEAVE(fmi2Error);
    }
    double tol = 1e-9 * (fabs(g->time) > 1.0 ? fabs(g->time) : 1.0);
    if (!isfinite(t) || fabs(t - g->time) > tol) {
        glog(g, fmi2Error, "fmi2DoStep: currentCommunicationPoint = %.17g s does not match the FMU's time %.17g s", t, g->time);
        return LEAVE(fmi2Error);
    }
    /* the step itself: straight into the Python slave when it shared its values (one ctypes
     * callback instead of pythonfmu's method lookup, argument tuple and log-queue round trip) */
    int inner = g->shared ? g->sh.do_step(t, h) : (int)g_inner.doStep(g->inner, t, h, noSetFMUStatePriorToCurrentPoint);
    /* the outputs after the step must be finite: checked here when the values are shared (the
     * Python side then skips its check), the message made by the Python side */
    if (inner <= fmi2Warning && g->shared && !outputs_finite(&g->sh)) g->sh.report_step(t, h);
    int s = LEAVE(inner);
    if (s <= fmi2Warning) {
        g->time = t + h;
    } else if (s == fmi2Discard) {
        g->state = S_STEP_FAILED;
    } else if (s == fmi2Error) {
        g->state = S_ERROR;
    }
    return s;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) {
    ENTER(c, "fmi2CancelStep", S_STEP_COMPLETE);
    glog(g, fmi2Error, "fmi2CancelStep: steps are synchronous in this FMU; there is nothing to cancel");
    return LEAVE(fmi2Error);
}

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value) {
    ENTER(c, "fmi2GetStatus", GETTERS);
    if (!value) return LEAVE(fmi2Error);
    if (s == fmi2DoStepStatus) {
        *value = g->state == S_STEP_FAILED ? fmi2Discard : g->state == S_ERROR ? fmi2Error : fmi2OK;
        return LEAVE(fmi2OK);
    }
    glog(g, fmi2Discard, "fmi2GetStatus: status kind %d not available", (int)s);
    return LEAVE(fmi2Discard);
}

EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value) {
    ENTER(c, "fmi2GetRealStatus", GETTERS);
    if (!value) return LEAVE(fmi2Error);
    if (s == fmi2LastSuccessfulTime) {
        *value = g->time;
        return LEAVE(fmi2OK);
    }
    glog(g, fmi2Discard, "fmi2GetRealStatus: status kind %d not available", (int)s);
    return LEAVE(fmi2Discard);
}

EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* value) {
    ENTER(c, "fmi2GetIntegerStatus", GETTERS);
    (void)value;
    glog(g, fmi2Discard, "fmi2GetIntegerStatus: status kind %d not available", (int)s);
    return LEAVE(fmi2Discard);
}

EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value) {
    ENTER(c, "fmi2GetBooleanStatus", GETTERS);
    if (!value) return LEAVE(fmi2Error);
    if (s == fmi2Terminated) {
        *value = g->state == S_TERMINATED;
        return LEAVE(fmi2OK);
    }
    glog(g, fmi2Discard, "fmi2GetBooleanStatus: status kind %d not available", (int)s);
    return LEAVE(fmi2Discard);
}

EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* value) {
    ENTER(c, "fmi2GetStringStatus", GETTERS);
    (void)value;
    glog(g, fmi2Discard, "fmi2GetStringStatus: status kind %d not available", (int)s);
    return LEAVE(fmi2Discard);
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                              const fmi2Integer order[], const fmi2Real value[]) {
    ENTER(c, "fmi2SetRealInputDerivatives", SETTERS);
    (void)vr; (void)nvr; (void)order; (void)value;
    glog(g, fmi2Error, "fmi2SetRealInputDerivatives: not supported (canInterpolateInputs = false)");
    return LEAVE(fmi2Error);
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                               const fmi2Integer order[], fmi2Real value[]) {
    ENTER(c, "fmi2GetRealOutputDerivatives", GETTERS);
    (void)vr; (void)nvr; (void)order; (void)value;
    glog(g, fmi2Error, "fmi2GetRealOutputDerivatives: not supported (maxOutputDerivativeOrder = 0)");
    return LEAVE(fmi2Error);
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[], size_t nUnknown,
                                               const fmi2ValueReference vKnown[], size_t nKnown,
                                               const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    ENTER(c, "fmi2GetDirectionalDerivative", GETTERS);
    (void)vUnknown; (void)nUnknown; (void)vKnown; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    glog(g, fmi2Error, "fmi2GetDirectionalDerivative: not supported (providesDirectionalDerivative = false)");
    return LEAVE(fmi2Error);
}
