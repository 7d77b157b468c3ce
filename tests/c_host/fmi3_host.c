/*
 * A plain FMI 3.0 co-simulation host in C, with no Python anywhere in the process: it loads an
 * unpacked FMU's binaries/x86_64-linux/<model>.so with dlopen, sets values, steps, and prints a CSV.
 *
 *   fmi3_host DIR MODEL TOKEN STEP STEPS [-T START] [-r VR=VALUE]... [-i VR=INTEGER]... [-t VR=A,B]...
 *             [-S K] -o VR,VR,...
 *
 * -T gives the start time (default 0); -r and -i set a Float64 or Int32 before initialization; -t
 * sets the Float64 input VR to A + B (t - START) before each step; -o lists the Float64s printed
 * after initialization (the first row, at START) and after each step. -S K: after step K the FMU state is taken and serialized; after the last step it is
 * deserialized and set, and the steps from K on are run and printed again. Exit status: 0 done,
 * 1 bad arguments, 2 an FMI call failed (its name and status on stderr, after the FMU's messages).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    fprintf(stderr, "[%s %d %s] %s\n", (const char *)env, (int)status, category ? category : "", message);
}

#define MAX 64
static void *lib;
static void *fn(const char *name) {
    void *f = dlsym(lib, name);
    if (!f) { fprintf(stderr, "missing %s\n", name); exit(1); }
    return f;
}
#define CHECK(call) do { fmi3Status s_ = (call); if (s_ > fmi3Warning) { \
    fprintf(stderr, "%s failed with status %d\n", #call, (int)s_); exit(2); } } while (0)

static fmi3ValueReference tvr[MAX], ovr[MAX];
static fmi3Float64 ta[MAX], tb[MAX], out[MAX];
static size_t nt, no;

static void run(fmi3Instance c, double start, double h, long from, long to) {
    fmi3SetFloat64TYPE *setFloat64 = (fmi3SetFloat64TYPE *)fn("fmi3SetFloat64");
    fmi3GetFloat64TYPE *getFloat64 = (fmi3GetFloat64TYPE *)fn("fmi3GetFloat64");
    fmi3DoStepTYPE *doStep = (fmi3DoStepTYPE *)fn("fmi3DoStep");
    for (long k = from; k < to; k++) {
        double t = start + k * h;
        for (size_t j = 0; j < nt; j++) {
            fmi3Float64 v = ta[j] + tb[j] * (t - start);
            CHECK(setFloat64(c, &tvr[j], 1, &v, 1));
        }
        fmi3Boolean event = fmi3True, terminate = fmi3True, early = fmi3True;  /* the FMU must set them */
        fmi3Float64 last = -1.0;
        CHECK(doStep(c, t, h, fmi3True, &event, &terminate, &early, &last));
        if (event || terminate || early || last != t + h) {
            fprintf(stderr, "fmi3DoStep returned event %d terminate %d early %d last %g\n", event, terminate, early,
                    last);
            exit(2);
        }
        CHECK(getFloat64(c, ovr, no, out, no));
        printf("%.17g", t + h);
        for (size_t j = 0; j < no; j++) printf(",%.17g", out[j]);
        putchar('\n');
    }
}

int main(int argc, char **argv) {
    if (argc < 6) { fprintf(stderr, "usage: see the source\n"); return 1; }
    const char *dir = argv[1], *model = argv[2], *token = argv[3];
    double h = atof(argv[4]), start = 0.0;
    long steps = atol(argv[5]), save_at = -1;
    fmi3ValueReference rvr[MAX], ivr[MAX];
    fmi3Float64 rval[MAX];
    fmi3Int32 ival[MAX];
    size_t nr = 0, ni = 0;
    for (int k = 6; k + 1 < argc; k += 2) {
        char *arg = argv[k + 1];
        if (!strcmp(argv[k], "-r") && nr < MAX) sscanf(arg, "%u=%lf", &rvr[nr], &rval[nr]), nr++;
        else if (!strcmp(argv[k], "-i") && ni < MAX) sscanf(arg, "%u=%d", &ivr[ni], &ival[ni]), ni++;
        else if (!strcmp(argv[k], "-t") && nt < MAX) sscanf(arg, "%u=%lf,%lf", &tvr[nt], &ta[nt], &tb[nt]), nt++;
        else if (!strcmp(argv[k], "-T")) start = atof(arg);
        else if (!strcmp(argv[k], "-S")) save_at = atol(arg);
        else if (!strcmp(argv[k], "-o"))
            for (char *t = strtok(arg, ","); t && no < MAX; t = strtok(NULL, ",")) ovr[no++] = (unsigned)atoi(t);
        else { fprintf(stderr, "bad argument %s\n", argv[k]); return 1; }
    }
    char path[4096], resources[4096];
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/%s.so", dir, model);
    snprintf(resources, sizeof resources, "%s/resources/", dir);  /* FMI 3.0: a path, not a URI */
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 1; }

    fmi3Instance c = ((fmi3InstantiateCoSimulationTYPE *)fn("fmi3InstantiateCoSimulation"))(
        "host", token, resources, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, "host", logger, NULL);
    if (!c) { fprintf(stderr, "fmi3InstantiateCoSimulation failed\n"); return 2; }
    CHECK(((fmi3EnterInitializationModeTYPE *)fn("fmi3EnterInitializationMode"))(c, fmi3False, 0.0, start, fmi3False,
                                                                                0.0));
    if (nr) CHECK(((fmi3SetFloat64TYPE *)fn("fmi3SetFloat64"))(c, rvr, nr, rval, nr));
    if (ni) CHECK(((fmi3SetInt32TYPE *)fn("fmi3SetInt32"))(c, ivr, ni, ival, ni));
    CHECK(((fmi3ExitInitializationModeTYPE *)fn("fmi3ExitInitializationMode"))(c));
    CHECK(((fmi3GetFloat64TYPE *)fn("fmi3GetFloat64"))(c, ovr, no, out, no));
    printf("%.17g", start);
    for (size_t j = 0; j < no; j++) printf(",%.17g", out[j]);
    putchar('\n');
    if (save_at < 0 || save_at > steps) {
        run(c, start, h, 0, steps);
    } else {
        run(c, start, h, 0, save_at);
        fmi3FMUState state = NULL, restored = NULL;
        size_t size = 0;
        CHECK(((fmi3GetFMUStateTYPE *)fn("fmi3GetFMUState"))(c, &state));
        CHECK(((fmi3SerializedFMUStateSizeTYPE *)fn("fmi3SerializedFMUStateSize"))(c, state, &size));
        fmi3Byte *bytes = malloc(size);
        CHECK(((fmi3SerializeFMUStateTYPE *)fn("fmi3SerializeFMUState"))(c, state, bytes, size));
        CHECK(((fmi3FreeFMUStateTYPE *)fn("fmi3FreeFMUState"))(c, &state));
        if (state) { fprintf(stderr, "fmi3FreeFMUState left the pointer set\n"); return 2; }
        run(c, start, h, save_at, steps);
        CHECK(((fmi3DeserializeFMUStateTYPE *)fn("fmi3DeserializeFMUState"))(c, bytes, size, &restored));
        CHECK(((fmi3SetFMUStateTYPE *)fn("fmi3SetFMUState"))(c, restored));
        CHECK(((fmi3FreeFMUStateTYPE *)fn("fmi3FreeFMUState"))(c, &restored));
        free(bytes);
        puts("restored");
        run(c, start, h, save_at, steps);
    }
    CHECK(((fmi3TerminateTYPE *)fn("fmi3Terminate"))(c));
    ((fmi3FreeInstanceTYPE *)fn("fmi3FreeInstance"))(c);
    return 0;
}
