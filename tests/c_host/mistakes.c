/*
 * A careless FMI 2.0 host: each mistake in turn on one FMU, the status of each printed.
 *
 *   mistakes DIR MODEL GUID
 *
 * Prints one line per mistake, "name status" (0 OK ... 4 fatal; "null" for an fmi2Instantiate that gave
 * no instance), then "survived".  Exit status 0 once all were made, 1 bad arguments, 2 setup failed.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "host_logger.h"

static void *lib;
#define F(name) ((name##TYPE *)dlsym(lib, #name))

int main(int argc, char **argv) {
    if (argc != 4) { fprintf(stderr, "usage: mistakes DIR MODEL GUID\n"); return 1; }
    char path[4096], uri[4200];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    if (!(lib = dlopen(path, RTLD_NOW | RTLD_LOCAL))) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};

    fmi2Component none = F(fmi2Instantiate)("no-resources", fmi2CoSimulation, argv[3], NULL, &cb, 0, 0);
    printf("instantiate-without-resources %s\n", none ? "instance" : "null");

    fmi2Component c = F(fmi2Instantiate)("careless", fmi2CoSimulation, argv[3], uri, &cb, 0, 0);
    if (!c || F(fmi2SetupExperiment)(c, 0, 0.0, 0.0, 0, 0.0) || F(fmi2EnterInitializationMode)(c) ||
        F(fmi2ExitInitializationMode)(c) || F(fmi2DoStep)(c, 0.0, 0.1, fmi2True))
        return 2;
    fmi2FMUstate state = NULL;
    if (F(fmi2GetFMUstate)(c, &state)) return 2;
    fmi2FMUstate freed = state;
    printf("free-state %d\n", (int)F(fmi2FreeFMUstate)(c, &state));
    printf("set-freed-state %d\n", (int)F(fmi2SetFMUstate)(c, freed));
    printf("free-freed-state %d\n", (int)F(fmi2FreeFMUstate)(c, &freed));
    static unsigned char noise[4096];
    for (size_t i = 0; i < sizeof noise; i++) noise[i] = (unsigned char)(i * 2654435761u >> 13);
    printf("set-random-bytes %d\n", (int)F(fmi2SetFMUstate)(c, (fmi2FMUstate)noise));
    size_t size = 0;
    printf("size-of-random-bytes %d\n", (int)F(fmi2SerializedFMUstateSize)(c, (fmi2FMUstate)noise, &size));
    printf("step-after-mistakes %d\n", (int)F(fmi2DoStep)(c, 0.1, 0.1, fmi2True));
    F(fmi2FreeInstance)(c);
    printf("step-after-free %d\n", (int)F(fmi2DoStep)(c, 0.2, 0.1, fmi2True));
    printf("terminate-after-free %d\n", (int)F(fmi2Terminate)(c));
    F(fmi2FreeInstance)(c);  /* twice */
    printf("freed-twice\n");
    printf("step-on-random-bytes %d\n", (int)F(fmi2DoStep)((fmi2Component)noise, 0.0, 0.1, fmi2True));
    F(fmi2FreeInstance)((fmi2Component)noise);
    printf("survived\n");
    return 0;
}
