/*
 * A host that outlives the interpreter its FMU runs on: it makes and steps an instance, then calls
 * fmi2DoStep, fmi2Terminate and fmi2FreeInstance from an exit handler that runs after the FMU's
 * loader has released pythonfmu's interpreter state (registered before the FMU is loaded, so run
 * after the loader's own handler), as a C++ host's static destructors do.
 *
 *   late_calls DIR MODEL GUID
 *
 * Prints the statuses of the three late calls ("doStep 3 terminate 0 freed") on stdout.
 * Exit status: 0 after the late calls, 1 bad arguments, 2 an FMI call failed before the exit.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"
#include "host_logger.h"

static void *fmu;
static fmi2Component instance;

static void late(void) {
    fmi2Status step = ((fmi2DoStepTYPE *)dlsym(fmu, "fmi2DoStep"))(instance, 0.1, 0.1, fmi2True);
    fmi2Status terminate = ((fmi2TerminateTYPE *)dlsym(fmu, "fmi2Terminate"))(instance);
    ((fmi2FreeInstanceTYPE *)dlsym(fmu, "fmi2FreeInstance"))(instance);
    printf("doStep %d terminate %d freed\n", (int)step, (int)terminate);
    fflush(stdout);
}

#define CHECK(call) do { if ((call) > fmi2Warning) { fprintf(stderr, "%s failed\n", #call); return 2; } } while (0)

int main(int argc, char **argv) {
    if (argc != 4) { fprintf(stderr, "usage: late_calls DIR MODEL GUID\n"); return 1; }
    atexit(late);  /* before the FMU's libraries are loaded: run after their exit handlers */
    char path[4096], uri[4200];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    fmu = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!fmu) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    instance = ((fmi2InstantiateTYPE *)dlsym(fmu, "fmi2Instantiate"))("late", fmi2CoSimulation, argv[3], uri,
                                                                      &callbacks, fmi2False, fmi2False);
    if (!instance) { fprintf(stderr, "fmi2Instantiate failed\n"); return 2; }
    CHECK(((fmi2SetupExperimentTYPE *)dlsym(fmu, "fmi2SetupExperiment"))(instance, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(((fmi2EnterInitializationModeTYPE *)dlsym(fmu, "fmi2EnterInitializationMode"))(instance));
    CHECK(((fmi2ExitInitializationModeTYPE *)dlsym(fmu, "fmi2ExitInitializationMode"))(instance));
    CHECK(((fmi2DoStepTYPE *)dlsym(fmu, "fmi2DoStep"))(instance, 0.0, 0.1, fmi2True));
    return 0;
}
