/*
 * What the FMI 2.0 and FMI 3.0 loaders share (included by fmi2_loader.c and fmi3_loader.c):
 * bringing a Python interpreter into a process that has none, and opening pythonfmu's library
 * beside the loader and resolving its functions.  See fmi2_loader.c's header for the order in which
 * a libpython is looked for and how it is started.  Needs WMR_LIBPYTHON, WMR_LIBPYTHON_SONAME and
 * WMR_REAL_LIBRARY from the generated table, and the loader's REAL_FUNCTIONS(X) (X(type, name) for
 * each function of the real library, which ``real`` holds once load() has run).
 */
#ifndef WMR_PYTHON_HOST_H
#define WMR_PYTHON_HOST_H

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static struct {
#define FIELD(type, name) type *name;
    REAL_FUNCTIONS(FIELD)
#undef FIELD
} real;

static pthread_once_t load_once = PTHREAD_ONCE_INIT;
static char load_error[8192];  /* empty when the real library and an interpreter are ready */

static int interpreter_in_process(void) { return dlsym(RTLD_DEFAULT, "Py_IsInitialized") != NULL; }

static void append_tried(char *tried, size_t size, const char *what, const char *why) {
    size_t used = strlen(tried);
    snprintf(tried + used, size - used, "%s%s (%s)", used ? "; " : "", what, why);
}

/* Load a libpython for the whole process; 1 on success. */
static int try_libpython(const char *name, char *tried, size_t size) {
    if (!name || !*name) return 0;
    if (dlopen(name, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE)) return 1;
    const char *why = dlerror();
    append_tried(tried, size, name, why ? why : "not loadable");
    return 0;
}

static int is_file(const char *path) {
    FILE *f = fopen(path, "r");
    if (f) fclose(f);
    return f != NULL;
}

/* The installation a libpython belongs to: the nearest folder above it with lib/pythonX.Y/os.py
 * (<prefix>/lib/libpython3.11.so.1.0 and Debian's /usr/lib/<triplet>/ alike). An embedded
 * interpreter left to itself looks for "python3" on PATH instead, which may be another Python. */
static int python_home(const char *library, char *home, size_t size) {
    char version[32], dir[4096], probe[4200];
    const char *base = strrchr(library, '/');
    base = base ? base + 1 : library;
    if (sscanf(base, "lib%31[python0-9.]", version) != 1) return 0;
    size_t n = strlen(version);
    while (n && version[n - 1] == '.') version[--n] = 0;  /* "python3.11.so" -> "python3.11" */
    char *so = strstr(version, ".so");
    if (so) *so = 0;
    snprintf(dir, sizeof dir, "%s", library);
    for (int up = 0; up < 4; up++) {
        char *slash = strrchr(dir, '/');
        if (!slash) return 0;
        *slash = 0;
        snprintf(probe, sizeof probe, "%s/lib/%s/os.py", dir, version);
        if (is_file(probe)) {
            snprintf(home, size, "%s", dir);
            return 1;
        }
    }
    return 0;
}

/* Start the interpreter that was loaded: its own home, no signal handlers, no site, GIL released. */
static int start_interpreter(void) {
    int (*is_initialized)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    void (*initialize_ex)(int) = (void (*)(int))dlsym(RTLD_DEFAULT, "Py_InitializeEx");
    void *(*save_thread)(void) = (void *(*)(void))dlsym(RTLD_DEFAULT, "PyEval_SaveThread");
    void *(*decode_locale)(const char *, size_t *) =
        (void *(*)(const char *, size_t *))dlsym(RTLD_DEFAULT, "Py_DecodeLocale");
    void (*set_home)(const void *) = (void (*)(const void *))dlsym(RTLD_DEFAULT, "Py_SetPythonHome");
    int *no_site = (int *)dlsym(RTLD_DEFAULT, "Py_NoSiteFlag");
    if (!is_initialized || !initialize_ex || !save_thread) return 0;
    if (!is_initialized()) {
        Dl_info lib;
        char home[4096];
        if (!getenv("PYTHONHOME") && set_home && decode_locale && dladdr((void *)initialize_ex, &lib) &&
            lib.dli_fname) {
            char real_path[4096];
            if (realpath(lib.dli_fname, real_path) && python_home(real_path, home, sizeof home)) {
                void *wide = decode_locale(home, NULL);  /* kept for the life of the process */
                if (wide) set_home(wide);
            }
        }
        if (no_site && !getenv("WMR_COSIM_PYTHON_SITE")) *no_site = 1;
        initialize_ex(0);
        save_thread();  /* pythonfmu takes the GIL with PyGILState_Ensure in every call */
    }
    return 1;
}

/* Bring a Python interpreter into the process (unless it has one) and open the real library,
 * WMR_REAL_LIBRARY beside this one, whose full name goes into path; its handle, or NULL with
 * load_error saying why. */
static void *open_real_library(char *path, size_t size) {
    if (!interpreter_in_process()) {
        char tried[1536] = "";
        static const char *newer[] = {"libpython3.12.so.1.0", "libpython3.13.so.1.0",
                                      "libpython3.14.so.1.0", NULL};
        const char *named = getenv("WMR_COSIM_LIBPYTHON");
        int found = try_libpython(named, tried, sizeof tried);
        if (!found) found = try_libpython(WMR_LIBPYTHON, tried, sizeof tried);
        if (!found) found = try_libpython(WMR_LIBPYTHON_SONAME, tried, sizeof tried);
        for (const char **n = newer; !found && *n; n++)
            if (strcmp(*n, WMR_LIBPYTHON_SONAME) > 0) found = try_libpython(*n, tried, sizeof tried);
        if (!found) {
            snprintf(load_error, sizeof load_error,
                     "no Python interpreter for this FMU (its model is Python code): tried %s; "
                     "install a Python 3 with its shared library (Debian: libpython3.11) or set "
                     "WMR_COSIM_LIBPYTHON to the path of a libpython3.x.so",
                     tried);
            return NULL;
        }
        if (!start_interpreter()) {
            snprintf(load_error, sizeof load_error, "the loaded libpython has no Py_InitializeEx");
            return NULL;
        }
    }
    Dl_info self;
    if (!dladdr((void *)&open_real_library, &self) || !self.dli_fname) {
        snprintf(load_error, sizeof load_error, "cannot find the folder of the FMU's library");
        return NULL;
    }
    const char *slash = strrchr(self.dli_fname, '/');
    int dir = slash ? (int)(slash - self.dli_fname) : 1;
    snprintf(path, size, "%.*s/%s", dir, slash ? self.dli_fname : ".", WMR_REAL_LIBRARY);
    void *handle = dlopen(path, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (!handle) snprintf(load_error, sizeof load_error, "cannot load %s: %s", path, dlerror());
    return handle;
}

/* pythonfmu's library (pythonfmu 0.7's and pythonfmu3's alike) keeps its interpreter state in a
 * static std::shared_ptr.  At exit C++ destroys that pointer (an exit handler the library registers
 * when it is loaded), and then the library's destructor function, finalizePythonInterpreter (run by
 * _dl_fini), assigns nullptr to the destroyed pointer: a second release, which reads and decrements
 * the freed control block, in the middle of a block malloc has taken back.  The heap of every process
 * that made an instance was corrupted so at exit, and a later exit handler aborted now and then
 * ("corrupted double-linked list").  Calling finalizePythonInterpreter from an exit handler registered
 * after the library is loaded (exit handlers run last registered first) releases the state once,
 * before either of the two: both then find an empty pointer. */
static void (*release_real_state)(void);
static int (*py_is_initialized)(void);  /* the interpreter's Py_IsInitialized, once load() has run */
static volatile int python_released;    /* pythonfmu's interpreter state released at exit */

static void release_python_state(void) {
    python_released = 1;
    if (release_real_state) release_real_state();
}

/* Whether the interpreter the FMU's code runs on is gone: finalized by its host (a Python script
 * that ends while a C++ library of the host still holds instances: OMSimulator's static destructors
 * call fmi2Terminate after Python's finalization), or pythonfmu's state released at exit.  No call
 * may reach pythonfmu then: it takes the GIL of an interpreter that no longer exists (a crash in
 * PyThreadState_New).  Py_IsInitialized may be called at any time, before or after finalization. */
static int python_gone(void) {
    return python_released || (py_is_initialized && !py_is_initialized());
}

/* Why no instance can be made once load() has run: load_error, or the interpreter gone; NULL when one can. */
static const char *cannot_instantiate(void) {
    if (load_error[0]) return load_error;
    if (python_gone())
        return "the Python interpreter this FMU's model runs on has been finalized (the host process is exiting)";
    return NULL;
}

/* pthread_once's function: the interpreter, the real library and its functions, or load_error. */
static void load(void) {
    char path[4096];
    void *handle = open_real_library(path, sizeof path);
    if (!handle) return;
    py_is_initialized = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    release_real_state = (void (*)(void))dlsym(handle, "finalizePythonInterpreter");
    if (release_real_state) atexit(release_python_state);
#define RESOLVE(type, name)                                                                  \
    real.name = (type *)dlsym(handle, #name);                                                \
    if (!real.name) {                                                                        \
        snprintf(load_error, sizeof load_error, "%s lacks %s", path, #name);                 \
        return;                                                                              \
    }
    REAL_FUNCTIONS(RESOLVE)
#undef RESOLVE
}

#endif
