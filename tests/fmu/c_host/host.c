/* A minimal FMI 2.0 co-simulation host: no Python, plain dlopen.

   host SO RESOURCE_URI GUID N_STEPS H VR_IN INPUT_KIND VR_OUT N_INST [PARAM...] [--inst] [PARAM...]
     VR_IN, VR_OUT: one value reference or several, comma-separated (at most 8)
     INPUT_KIND: 'harmonic' (at the step midpoint: 6.3 sin(2 pi 20 t) into the first input,
       2.1 sin(2 pi 3 t) into a second) or 'none'
     PARAM: r:VR:VALUE | i:VR:VALUE | s:VR:VALUE, for the instance they follow ('--inst' starts the next)
   Prints one line per step: t, then VR_OUT of each instance. Exit 1 on any non-OK status. */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String cat,
                   fmi2String msg, ...) {
    va_list ap;
    (void)env;
    fprintf(stderr, "[%s|%d|%s] ", name, (int)status, cat);
    va_start(ap, msg);
    vfprintf(stderr, msg, ap);
    va_end(ap);
    fprintf(stderr, "\n");
}

#define LOAD(name) \
    name##TYPE *name = (name##TYPE *)dlsym(lib, #name); \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 1; }
#define CHECK(call) \
    if ((call) != fmi2OK) { fprintf(stderr, "%s failed\n", #call); return 1; }

/* "3,17,40" -> {3, 17, 40}; returns the count. */
static int vr_list(const char *text, fmi2ValueReference *out) {
    int n = 0;
    char *end;
    while (n < 8) {
        out[n++] = (fmi2ValueReference)strtoul(text, &end, 10);
        if (*end != ',') break;
        text = end + 1;
    }
    return n;
}

int main(int argc, char **argv) {
    if (argc < 10) { fprintf(stderr, "usage: see host.c\n"); return 2; }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 1; }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2SetInteger) LOAD(fmi2SetString)
    LOAD(fmi2GetReal) LOAD(fmi2DoStep) LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)
    const char *uri = argv[2], *guid = argv[3];
    int n_steps = atoi(argv[4]);
    double h = atof(argv[5]);
    fmi2ValueReference vr_in[8], vr_out[8];
    int n_in = vr_list(argv[6], vr_in);
    int harmonic = strcmp(argv[7], "harmonic") == 0;
    int n_out = vr_list(argv[8], vr_out);
    int n_inst = atoi(argv[9]);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component comp[8];
    int arg = 10;
    for (int k = 0; k < n_inst; k++) {
        char name[32];
        snprintf(name, sizeof name, "inst%d", k);
        comp[k] = fmi2Instantiate(name, fmi2CoSimulation, guid, uri, &cb, fmi2False, fmi2True);
        if (!comp[k]) { fprintf(stderr, "fmi2Instantiate returned NULL\n"); return 1; }
        CHECK(fmi2SetupExperiment(comp[k], fmi2False, 0.0, 0.0, fmi2False, 0.0));
        CHECK(fmi2EnterInitializationMode(comp[k]));
        for (; arg < argc && strcmp(argv[arg], "--inst") != 0; arg++) {
            char kind = argv[arg][0];
            char *rest = argv[arg] + 2;
            char *colon = strchr(rest, ':');
            *colon = '\0';
            fmi2ValueReference vr = (fmi2ValueReference)atoi(rest);
            const char *val = colon + 1;
            if (kind == 'r') { fmi2Real v = atof(val); CHECK(fmi2SetReal(comp[k], &vr, 1, &v)); }
            else if (kind == 'i') { fmi2Integer v = atoi(val); CHECK(fmi2SetInteger(comp[k], &vr, 1, &v)); }
            else { fmi2String v = val; CHECK(fmi2SetString(comp[k], &vr, 1, &v)); }
        }
        arg++; /* skip --inst */
        CHECK(fmi2ExitInitializationMode(comp[k]));
    }
    for (int s = 0; s < n_steps; s++) {
        double t = s * h;
        printf("%.17g", t + h);
        for (int k = 0; k < n_inst; k++) {
            if (harmonic) {
                fmi2Real a[2] = {6.3 * sin(2.0 * M_PI * 20.0 * (s + 0.5) * h),
                                 2.1 * sin(2.0 * M_PI * 3.0 * (s + 0.5) * h)};
                CHECK(fmi2SetReal(comp[k], vr_in, n_in < 2 ? n_in : 2, a));
            }
            CHECK(fmi2DoStep(comp[k], t, h, fmi2True));
            fmi2Real y[8];
            CHECK(fmi2GetReal(comp[k], vr_out, n_out, y));
            for (int j = 0; j < n_out; j++) printf(",%.17g", y[j]);
        }
        printf("\n");
    }
    for (int k = 0; k < n_inst; k++) {
        fmi2Terminate(comp[k]);
        fmi2FreeInstance(comp[k]);
    }
    fflush(stdout);
    /* No dlclose: a pythonfmu 0.7 binary must not be unloaded while the interpreter lives. */
    _exit(0);
}
