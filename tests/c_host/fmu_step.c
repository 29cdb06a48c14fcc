/* A minimal FMI 2.0 co-simulation host in C (docs/other_tools.md "A C host"; run by
 * tests/test_other_tools.py): loads one unzipped FMU, sets parameters, steps, prints outputs.
 *
 *   fmu_step DIR MODEL_ID GUID STEP N [r:VR=VALUE | i:VR=VALUE | o:VR] ...
 *
 * r: fmi2SetReal and i: fmi2SetInteger (an Integer or an Enumeration) before
 * fmi2ExitInitializationMode; o: an fmi2GetReal output printed after initialisation and after
 * every step, one line per communication point: "t v1 v2 ..." (%.17g). Exit status 1 and the
 * FMU's message on stderr when a call does not return fmi2OK.
 *
 * Build: cc -std=c99 -I<fmpy>/c-code fmu_step.c -ldl -o fmu_step
 * Run with the environment of `uvms env` (LD_PRELOAD of the shared libpython first). */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list ap;
    (void)env;
    fprintf(stderr, "[%s] status %d %s: ", instance, (int)status, category);
    va_start(ap, message);
    vfprintf(stderr, message, ap);
    va_end(ap);
    fputc('\n', stderr);
}

#define LOAD(name) \
    name##TYPE *name = (name##TYPE *)dlsym(lib, #name); \
    if (!name) { fprintf(stderr, "missing symbol %s\n", #name); return 1; }
#define CHECK(call) \
    if ((call) != fmi2OK) { fprintf(stderr, "%s failed\n", #call); return 1; }

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: %s DIR MODEL_ID GUID STEP N [r:VR=V | i:VR=V | o:VR] ...\n", argv[0]);
        return 2;
    }
    const char *dir = argv[1], *id = argv[2], *guid = argv[3];
    double h = atof(argv[4]);
    int n = atoi(argv[5]);
    char path[4096], resources[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 1; }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2SetInteger) LOAD(fmi2GetReal)
    LOAD(fmi2DoStep) LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("c_host", fmi2CoSimulation, guid, resources, &cb, fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 1; }
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0))
    CHECK(fmi2EnterInitializationMode(c))
    fmi2ValueReference out[64];
    int n_out = 0;
    for (int k = 6; k < argc; k++) {
        char kind = argv[k][0];
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[k] + 2, NULL, 10);
        const char *eq = strchr(argv[k], '=');
        if (kind == 'r' && eq) {
            fmi2Real v = atof(eq + 1);
            CHECK(fmi2SetReal(c, &vr, 1, &v))
        } else if (kind == 'i' && eq) {
            fmi2Integer v = atoi(eq + 1);
            CHECK(fmi2SetInteger(c, &vr, 1, &v))
        } else if (kind == 'o' && n_out < 64) {
            out[n_out++] = vr;
        } else {
            fprintf(stderr, "bad argument %s\n", argv[k]);
            return 2;
        }
    }
    CHECK(fmi2ExitInitializationMode(c))
    fmi2Real val[64];
    for (int s = 0; s <= n; s++) {
        if (s > 0)
            CHECK(fmi2DoStep(c, (s - 1) * h, h, fmi2True))
        CHECK(fmi2GetReal(c, out, (size_t)n_out, val))
        printf("%.17g", s * h);
        for (int j = 0; j < n_out; j++)
            printf(" %.17g", val[j]);
        printf("\n");
    }
    CHECK(fmi2Terminate(c))
    fmi2FreeInstance(c);
    return 0;
}
