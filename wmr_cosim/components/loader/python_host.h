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

/* The few glibc functions the loader takes that moved into libc in glibc 2.34 (from libdl and libpthread,
 * which the loader also names, so that an older glibc finds them there), bound to their first version:
 * the loader then loads on any glibc since 2.7, and on an older one than the interpreter's it says in a
 * log line which version is missing rather than failing to load at all. */
#if defined(__x86_64__) && defined(__GLIBC__)
__asm__(".symver dlopen,dlopen@GLIBC_2.2.5");
__asm__(".symver dlsym,dlsym@GLIBC_2.2.5");
__asm__(".symver dlerror,dlerror@GLIBC_2.2.5");
__asm__(".symver dladdr,dladdr@GLIBC_2.2.5");
__asm__(".symver pthread_once,pthread_once@GLIBC_2.2.5");
#endif

#include <dirent.h>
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

/* Whether the ELF file at path is cut short (loader/elf.py's cut_short): its segments and section headers
 * past its end.  dlopen maps such a file and the first touch of a page past the end is a SIGBUS of the
 * host, not an error; so it is checked first, reading the file.  A name without '/' (found by the dynamic
 * linker) is not checked.  1 with why, or 0. */
static int cut_short(const char *path, char *why, size_t size) {
    if (!strchr(path, '/')) return 0;
    FILE *f = fopen(path, "rb");
    if (!f) return 0;  /* dlopen says why */
    unsigned char header[64];
    long length = -1;
    unsigned long long end = 0;
    if (fread(header, 1, sizeof header, f) == sizeof header && !memcmp(header, "\x7f" "ELF", 4) && header[4] == 2) {
        unsigned long long phoff, shoff;
        unsigned short phentsize, phnum, shentsize, shnum;
        memcpy(&phoff, header + 0x20, 8), memcpy(&shoff, header + 0x28, 8);
        memcpy(&phentsize, header + 0x36, 2), memcpy(&phnum, header + 0x38, 2);
        memcpy(&shentsize, header + 0x3A, 2), memcpy(&shnum, header + 0x3C, 2);
        end = shoff + (unsigned long long)shnum * shentsize;
        for (unsigned i = 0; i < phnum && !fseek(f, (long)(phoff + (unsigned long long)i * phentsize), SEEK_SET); i++) {
            unsigned char entry[56];
            if (fread(entry, 1, sizeof entry, f) != sizeof entry) { end = ~0ull; break; }
            unsigned type;
            unsigned long long offset, filesz;
            memcpy(&type, entry, 4), memcpy(&offset, entry + 8, 8), memcpy(&filesz, entry + 32, 8);
            if (type == 1 && offset + filesz > end) end = offset + filesz;  /* PT_LOAD */
        }
    } else {
        end = ~0ull;
    }
    if (!fseek(f, 0, SEEK_END)) length = ftell(f);
    fclose(f);
    if (length >= 0 && end > (unsigned long long)length) {
        if (end == ~0ull) snprintf(why, size, "%ld bytes: not a whole ELF file", length);
        else snprintf(why, size, "cut short: %ld bytes where it needs %llu", length, end);
        return 1;
    }
    return 0;
}

/* Load a libpython for the whole process; 1 on success. */
static int try_libpython(const char *name, char *tried, size_t size) {
    if (!name || !*name) return 0;
    char whole[128];
    if (cut_short(name, whole, sizeof whole)) {
        append_tried(tried, size, name, whole);
        return 0;
    }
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

/* The folder of the library this code is in (the FMU's binaries/<platform>), into dir; 0 if unknown. */
static int own_folder(char *dir, size_t size) {
    Dl_info self;
    if (!dladdr((void *)&own_folder, &self) || !self.dli_fname) return 0;
    const char *slash = strrchr(self.dli_fname, '/');
    if (slash) snprintf(dir, size, "%.*s", (int)(slash - self.dli_fname), self.dli_fname);
    else snprintf(dir, size, ".");
    return 1;
}

static void set_flag(const char *name) {
    int *flag = (int *)dlsym(RTLD_DEFAULT, name);
    if (flag) *flag = 1;
}

/* The interpreter the FMU's code runs on, when the loader starts it, is isolated from the host's
 * environment as far as the machine's Python allows: no site (the FMU's code is standard library
 * only), no user site, no bytecode written (into the FMU's folder or the host's working
 * directory).  A bundled one ignores PYTHON* variables too (its home and path are its own). */
static void isolate(int bundled) {
    set_flag("Py_NoUserSiteDirectory");
    set_flag("Py_DontWriteBytecodeFlag");
    if (!getenv("WMR_COSIM_PYTHON_SITE")) set_flag("Py_NoSiteFlag");
    if (bundled) {
        set_flag("Py_IgnoreEnvironmentFlag");
        set_flag("Py_UTF8Mode");  /* whatever the host's locale: the bundle carries the UTF-8 codec only */
    }
}

/* Load every shared library in folder/lib (what the bundle's extension modules link) that the process
 * does not hold yet, each before the libraries that need it: an extension module loaded later finds
 * them by their soname.  Returns 1, or 0 with why in tried. */
static int preload_libraries(const char *folder, char *tried, size_t size) {
    char dir[4200], path[4400];
    snprintf(dir, sizeof dir, "%s/lib", folder);
    DIR *d = opendir(dir);
    if (!d) return 1;
    char names[32][256];
    int n = 0, pending[32];
    for (struct dirent *e; (e = readdir(d)) && n < 32;)
        if (e->d_name[0] != '.') snprintf(names[n], sizeof names[n], "%s", e->d_name), pending[n] = 1, n++;
    closedir(d);
    for (int progress = 1, left = n; progress && left;) {  /* in rounds: a library after those it needs */
        progress = 0;
        for (int i = 0; i < n; i++) {
            if (!pending[i]) continue;
            if (dlopen(names[i], RTLD_NOW | RTLD_NOLOAD)) { pending[i] = 0, left--, progress = 1; continue; }
            snprintf(path, sizeof path, "%s/%s", dir, names[i]);
            char why[128];
            if (cut_short(path, why, sizeof why)) {
                append_tried(tried, size, path, why);
                return 0;
            }
            if (dlopen(path, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE)) pending[i] = 0, left--, progress = 1;
        }
    }
    for (int i = 0; i < n; i++)
        if (pending[i]) {
            snprintf(path, sizeof path, "%s/%s", dir, names[i]);
            dlopen(path, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
            const char *why = dlerror();
            append_tried(tried, size, path, why ? why : "not loadable");
            return 0;
        }
    return 1;
}

/* Start the FMU's own interpreter, WMR_BUNDLE in the loader's folder (bundle.py): its libraries, its
 * libpython, its home and module path, isolated.  1, or 0 with why in tried. */
static int start_bundled(const char *folder, char *tried, size_t size) {
    char library[4400], path[8800];
    if (!preload_libraries(folder, tried, size)) return 0;
    snprintf(library, sizeof library, "%s/%s", folder, WMR_LIBPYTHON_SONAME);
    if (!try_libpython(library, tried, size)) return 0;
    void (*initialize_ex)(int) = (void (*)(int))dlsym(RTLD_DEFAULT, "Py_InitializeEx");
    void *(*save_thread)(void) = (void *(*)(void))dlsym(RTLD_DEFAULT, "PyEval_SaveThread");
    void *(*decode_locale)(const char *, size_t *) =
        (void *(*)(const char *, size_t *))dlsym(RTLD_DEFAULT, "Py_DecodeLocale");
    void (*set_home)(const void *) = (void (*)(const void *))dlsym(RTLD_DEFAULT, "Py_SetPythonHome");
    void (*set_path)(const void *) = (void (*)(const void *))dlsym(RTLD_DEFAULT, "Py_SetPath");
    if (!initialize_ex || !save_thread || !decode_locale || !set_home || !set_path) {
        append_tried(tried, size, library, "it lacks the functions that start an interpreter");
        return 0;
    }
    size_t used = 0;  /* WMR_BUNDLE_PATH: entries relative to the folder, ':'-separated */
    for (const char *entry = WMR_BUNDLE_PATH; *entry;) {
        const char *end = strchr(entry, ':');
        size_t length = end ? (size_t)(end - entry) : strlen(entry);
        used += snprintf(path + used, sizeof path - used, "%s%s/%.*s", used ? ":" : "", folder, (int)length, entry);
        entry += length + (end != NULL);
    }
    isolate(1);
    set_home(decode_locale(folder, NULL));  /* both kept for the life of the process */
    set_path(decode_locale(path, NULL));
    initialize_ex(0);
    save_thread();  /* pythonfmu takes the GIL with PyGILState_Ensure in every call */
    return 1;
}

/* Start the interpreter that was loaded: its own home, no signal handlers, no site, GIL released. */
static int start_interpreter(void) {
    int (*is_initialized)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    void (*initialize_ex)(int) = (void (*)(int))dlsym(RTLD_DEFAULT, "Py_InitializeEx");
    void *(*save_thread)(void) = (void *(*)(void))dlsym(RTLD_DEFAULT, "PyEval_SaveThread");
    void *(*decode_locale)(const char *, size_t *) =
        (void *(*)(const char *, size_t *))dlsym(RTLD_DEFAULT, "Py_DecodeLocale");
    void (*set_home)(const void *) = (void (*)(const void *))dlsym(RTLD_DEFAULT, "Py_SetPythonHome");
    void *no_site = dlsym(RTLD_DEFAULT, "Py_NoSiteFlag");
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
        (void)no_site;
        isolate(0);
        initialize_ex(0);
        save_thread();  /* pythonfmu takes the GIL with PyGILState_Ensure in every call */
    }
    return 1;
}

/* Bring an interpreter into a process that has none: the libpython WMR_COSIM_LIBPYTHON names (an error
 * if it does not load: it was asked for), else the FMU's own (WMR_BUNDLE, bundle.py), else the
 * machine's: the one recorded at build, one of its name on the dynamic linker's path, a newer 3.x.
 * 1, or 0 with load_error naming what is missing (a host on an older glibc: the version it lacks). */
static int bring_interpreter(const char *bundle) {
    char tried[1536] = "";
    const char *named = getenv("WMR_COSIM_LIBPYTHON");
    if (named && *named) {
        if (!try_libpython(named, tried, sizeof tried)) {
            snprintf(load_error, sizeof load_error, "WMR_COSIM_LIBPYTHON names a libpython that does not load: %s",
                     tried);
            return 0;
        }
    } else {
        if (WMR_BUNDLE[0] && start_bundled(bundle, tried, sizeof tried)) return 1;
        static const char *newer[] = {"libpython3.12.so.1.0", "libpython3.13.so.1.0", "libpython3.14.so.1.0", NULL};
        int found = try_libpython(WMR_LIBPYTHON, tried, sizeof tried);
        if (!found) found = try_libpython(WMR_LIBPYTHON_SONAME, tried, sizeof tried);
        for (const char **n = newer; !found && *n; n++)
            if (strcmp(*n, WMR_LIBPYTHON_SONAME) > 0) found = try_libpython(*n, tried, sizeof tried);
        if (!found) {
            snprintf(load_error, sizeof load_error,
                     "no Python interpreter for this FMU (its model is Python code): tried %s; %s", tried,
                     WMR_BUNDLE[0] ? "the interpreter it carries does not start here, nor is one installed"
                                   : "install a Python 3 with its shared library (Debian: libpython3.11) or set "
                                     "WMR_COSIM_LIBPYTHON to the path of a libpython3.x.so");
            return 0;
        }
    }
    if (!start_interpreter()) {
        snprintf(load_error, sizeof load_error, "the loaded libpython has no Py_InitializeEx");
        return 0;
    }
    return 1;
}

/* Bring a Python interpreter into the process (unless it has one) and open the real library,
 * WMR_REAL_LIBRARY beside this one, whose full name goes into path; its handle, or NULL with
 * load_error saying why. */
static void *open_real_library(char *path, size_t size) {
    char folder[4096], bundle[4200];
    if (!own_folder(folder, sizeof folder)) {
        snprintf(load_error, sizeof load_error, "cannot find the folder of the FMU's library");
        return NULL;
    }
    snprintf(bundle, sizeof bundle, "%s/%s", folder, WMR_BUNDLE);
    if (interpreter_in_process() && WMR_BUNDLE[0]) {
        char tried[1536] = "";  /* another FMU's interpreter: what this one's extension modules link */
        Dl_info running;
        char manifest[4200];
        const char *slash;
        if (dladdr(dlsym(RTLD_DEFAULT, "Py_IsInitialized"), &running) && running.dli_fname &&
            (slash = strrchr(running.dli_fname, '/'))) {
            snprintf(manifest, sizeof manifest, "%.*s/" WMR_BUNDLE_MANIFEST, (int)(slash - running.dli_fname),
                     running.dli_fname);
            if (is_file(manifest)) preload_libraries(bundle, tried, sizeof tried);  /* a bundled one */
        }
    } else if (!interpreter_in_process() && !bring_interpreter(bundle)) {
        return NULL;
    }
    snprintf(path, size, "%s/%s", folder, WMR_REAL_LIBRARY);
    char why[128];
    if (cut_short(path, why, sizeof why)) {
        snprintf(load_error, sizeof load_error, "cannot load %s: %s", path, why);
        return NULL;
    }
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
