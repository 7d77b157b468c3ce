/*
 * A plain FMI 2.0 co-simulation host in C, with no Python anywhere in the process: it loads an
 * unpacked FMU's binaries/linux64/<model>.so with dlopen, sets values, steps, and prints a CSV.
 *
 *   fmi2_host DIR MODEL GUID STEP STEPS [-r VR=VALUE]... [-i VR=INTEGER]... [-t VR=A,B]... [-a STOP] -o VR,VR,...
 *
 * -r and -i set a Real or Integer before initialization; -t sets the Real input VR to A + B t
 * before each step; -o lists the Reals printed after each step. -a STOP accumulates the time as
 * many hosts do (t += STEP while t < STOP, the last step what is left to STOP) instead of taking
 * STEPS steps at t = k STEP. Exit status: 0 done, 1 bad arguments, 2 an FMI call failed (its name
 * and status on stderr, after the FMU's messages).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category ? category : "");
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

#define MAX 64
static void *lib;
static void *fn(const char *name) {
    void *f = dlsym(lib, name);
    if (!f) { fprintf(stderr, "missing %s\n", name); exit(1); }
    return f;
}
#define CHECK(call) do { fmi2Status s_ = (call); if (s_ > fmi2Warning) { \
    fprintf(stderr, "%s failed with status %d\n", #call, (int)s_); exit(2); } } while (0)

int main(int argc, char **argv) {
    if (argc < 6) { fprintf(stderr, "usage: see the source\n"); return 1; }
    const char *dir = argv[1], *model = argv[2], *guid = argv[3];
    double h = atof(argv[4]);
    long steps = atol(argv[5]);
    fmi2ValueReference rvr[MAX], ivr[MAX], tvr[MAX], ovr[MAX];
    fmi2Real rval[MAX], ta[MAX], tb[MAX], out[MAX];
    fmi2Integer ival[MAX];
    size_t nr = 0, ni = 0, nt = 0, no = 0;
    double stop = -1.0;  /* -a: accumulate the time up to stop */
    for (int k = 6; k + 1 < argc; k += 2) {
        char *arg = argv[k + 1];
        if (!strcmp(argv[k], "-r") && nr < MAX) sscanf(arg, "%u=%lf", &rvr[nr], &rval[nr]), nr++;
        else if (!strcmp(argv[k], "-i") && ni < MAX) sscanf(arg, "%u=%d", &ivr[ni], &ival[ni]), ni++;
        else if (!strcmp(argv[k], "-t") && nt < MAX) sscanf(arg, "%u=%lf,%lf", &tvr[nt], &ta[nt], &tb[nt]), nt++;
        else if (!strcmp(argv[k], "-a")) stop = atof(arg);
        else if (!strcmp(argv[k], "-o"))
            for (char *t = strtok(arg, ","); t && no < MAX; t = strtok(NULL, ",")) ovr[no++] = (unsigned)atoi(t);
        else { fprintf(stderr, "bad argument %s\n", argv[k]); return 1; }
    }
    char path[4096], uri[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, model);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 1; }

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = ((fmi2InstantiateTYPE *)fn("fmi2Instantiate"))("host", fmi2CoSimulation, guid,
                                                                    uri, &cb, fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 2; }
    fmi2SetRealTYPE *setReal = (fmi2SetRealTYPE *)fn("fmi2SetReal");
    fmi2GetRealTYPE *getReal = (fmi2GetRealTYPE *)fn("fmi2GetReal");
    fmi2DoStepTYPE *doStep = (fmi2DoStepTYPE *)fn("fmi2DoStep");
    CHECK(((fmi2SetupExperimentTYPE *)fn("fmi2SetupExperiment"))(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(((fmi2EnterInitializationModeTYPE *)fn("fmi2EnterInitializationMode"))(c));
    if (nr) CHECK(setReal(c, rvr, nr, rval));
    if (ni) CHECK(((fmi2SetIntegerTYPE *)fn("fmi2SetInteger"))(c, ivr, ni, ival));
    CHECK(((fmi2ExitInitializationModeTYPE *)fn("fmi2ExitInitializationMode"))(c));
    double t = 0.0;
    for (long k = 0; stop >= 0.0 ? t < stop : k < steps; k++) {
        double step = h;
        if (stop >= 0.0 && stop - t < h) step = stop - t;  /* what is left to stop */
        else if (stop < 0.0) t = k * h;
        for (size_t j = 0; j < nt; j++) {
            fmi2Real v = ta[j] + tb[j] * t;
            CHECK(setReal(c, &tvr[j], 1, &v));
        }
        CHECK(doStep(c, t, step, fmi2True));
        CHECK(getReal(c, ovr, no, out));
        t += step;
        printf("%.17g", t);
        for (size_t j = 0; j < no; j++) printf(",%.17g", out[j]);
        putchar('\n');
    }
    CHECK(((fmi2TerminateTYPE *)fn("fmi2Terminate"))(c));
    ((fmi2FreeInstanceTYPE *)fn("fmi2FreeInstance"))(c);
    return 0;
}
