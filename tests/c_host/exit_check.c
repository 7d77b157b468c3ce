/*
 * What is left of pythonfmu's interpreter state when a host exits, after an instance was made
 * and freed: a plain C host, no Python in the process but the one the FMU's loader brings.
 *
 *   exit_check DIR MODEL GUID OFFSET
 *
 * pythonfmu's library keeps its state in a static std::shared_ptr (OFFSET: its address in the
 * library, from the symbol table).  At exit C++ destroys that pointer, and afterwards the
 * library's destructor function (finalizePythonInterpreter, run by _dl_fini) assigns nullptr to
 * it once more: if the pointer still held the state when it was destroyed, that second release
 * reads and decrements freed memory.  The check below is registered first, so it runs after every
 * exit handler the FMU's libraries register and before _dl_fini: it prints "released" and lets
 * the exit go on when both words of the pointer are zero, else "still held" and ends with status 3.
 * Exit status: 0 released, 1 bad arguments, 2 an FMI call failed, 3 still held.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"
#include "host_logger.h"

static void *const *state;  /* the two words of the std::shared_ptr: the object, its control block */

static void check(void) {
    int released = state[0] == NULL && state[1] == NULL;
    printf("%s\n", released ? "released" : "still held");
    fflush(stdout);
    if (!released) _exit(3);
}

int main(int argc, char **argv) {
    if (argc != 5) { fprintf(stderr, "usage: exit_check DIR MODEL GUID OFFSET\n"); return 1; }
    const char *dir = argv[1], *model = argv[2], *guid = argv[3];
    atexit(check);  /* before the FMU's libraries are loaded: run after their exit handlers */
    char path[4096], uri[4200];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, model);
    void *fmu = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!fmu) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)dlsym(fmu, "fmi2Instantiate");
    fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)dlsym(fmu, "fmi2FreeInstance");
    if (!instantiate || !free_instance) { fprintf(stderr, "no fmi2Instantiate or fmi2FreeInstance\n"); return 2; }
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("exit_check", fmi2CoSimulation, guid, uri, &callbacks, fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 2; }
    free_instance(c);
    /* pythonfmu's library, which the loader opened beside it */
    snprintf(path, sizeof path, "%s/binaries/linux64/%s_pythonfmu.so", dir, model);
    void *real = dlopen(path, RTLD_NOW | RTLD_NOLOAD);
    Dl_info info;
    if (!real || !dladdr(dlsym(real, "fmi2Instantiate"), &info)) { fprintf(stderr, "%s not loaded\n", path); return 2; }
    state = (void *const *)((const char *)info.dli_fbase + strtoul(argv[4], NULL, 0));
    return 0;
}
