/*
 * How long a host without Python waits for each FMU: from loading its binary to its first finished step.
 *
 *   first_step_host DIR MODEL GUID [DIR MODEL GUID ...]
 *
 * For each unpacked FMU in turn, in one process: dlopen binaries/linux64/MODEL.so, fmi2Instantiate,
 * initialize, one fmi2DoStep of 0.1 s; prints the seconds each took ("MODEL 0.123456").
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "fmi2Functions.h"
#include "host_logger.h" /* tests/c_host */

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

int main(int argc, char **argv) {
    if (argc < 4 || (argc - 1) % 3) { fprintf(stderr, "usage: first_step_host DIR MODEL GUID ...\n"); return 1; }
    for (int k = 1; k + 2 < argc; k += 3) {
        char path[4096], uri[4200];
        double start = now();
        snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[k], argv[k + 1]);
        void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
        if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
        snprintf(uri, sizeof uri, "file://%s/resources", argv[k]);
        fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
        fmi2Component c = ((fmi2InstantiateTYPE *)dlsym(lib, "fmi2Instantiate"))(argv[k + 1], fmi2CoSimulation,
                                                                                argv[k + 2], uri, &cb, 0, 0);
        if (!c) return 2;
        if (((fmi2SetupExperimentTYPE *)dlsym(lib, "fmi2SetupExperiment"))(c, 0, 0.0, 0.0, 0, 0.0) ||
            ((fmi2EnterInitializationModeTYPE *)dlsym(lib, "fmi2EnterInitializationMode"))(c) ||
            ((fmi2ExitInitializationModeTYPE *)dlsym(lib, "fmi2ExitInitializationMode"))(c) ||
            ((fmi2DoStepTYPE *)dlsym(lib, "fmi2DoStep"))(c, 0.0, 0.1, fmi2True) > fmi2Warning)
            return 2;
        printf("%s %.6f\n", argv[k + 1], now() - start);
    }
    return 0;
}
