/*
 * A careless FMI 3.0 host: freed instances and states used again, made-up pointers.
 *
 *   mistakes3 DIR MODEL TOKEN
 *
 * Prints "name status" per mistake, then "survived".  Exit status 0 once all were made, 2 setup failed.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi3Functions.h"

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env, (void)category;
    fprintf(stderr, "[%d] %s\n", (int)status, message);
}

static void *lib;
#define F(name) ((name##TYPE *)dlsym(lib, #name))

int main(int argc, char **argv) {
    if (argc != 4) return 1;
    char path[4096], resources[4200];
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/%s.so", argv[1], argv[2]);
    if (!(lib = dlopen(path, RTLD_NOW | RTLD_LOCAL))) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    snprintf(resources, sizeof resources, "%s/resources/", argv[1]);
    fmi3Instance none = F(fmi3InstantiateCoSimulation)("none", argv[3], NULL, 0, 0, 0, 0, NULL, 0, NULL, logger, NULL);
    printf("instantiate-without-resources %s\n", none ? "instance" : "null");
    fmi3Instance c = F(fmi3InstantiateCoSimulation)("careless", argv[3], resources, 0, 0, 0, 0, NULL, 0, NULL, logger,
                                                   NULL);
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    if (!c || F(fmi3EnterInitializationMode)(c, 0, 0.0, 0.0, 0, 0.0) || F(fmi3ExitInitializationMode)(c) ||
        F(fmi3DoStep)(c, 0.0, 0.1, fmi3True, &event, &terminate, &early, &last))
        return 2;
    fmi3FMUState state = NULL;
    if (F(fmi3GetFMUState)(c, &state)) return 2;
    fmi3FMUState freed = state;
    printf("free-state %d\n", (int)F(fmi3FreeFMUState)(c, &state));
    printf("set-freed-state %d\n", (int)F(fmi3SetFMUState)(c, freed));
    static unsigned char noise[4096];
    for (size_t i = 0; i < sizeof noise; i++) noise[i] = (unsigned char)(i * 2654435761u >> 13);
    printf("set-random-bytes %d\n", (int)F(fmi3SetFMUState)(c, (fmi3FMUState)noise));
    F(fmi3FreeInstance)(c);
    printf("step-after-free %d\n", (int)F(fmi3DoStep)(c, 0.1, 0.1, fmi3True, &event, &terminate, &early, &last));
    F(fmi3FreeInstance)(c);  /* twice */
    printf("freed-twice\n");
    F(fmi3FreeInstance)((fmi3Instance)noise);
    printf("survived\n");
    return 0;
}
