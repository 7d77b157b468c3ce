/*
 * The instance of either loader (fmi2_loader.c, fmi3_loader.c) and the bookkeeping both keep of it:
 * its phase, what a status from pythonfmu means for it, refusals with a log line, the check of the
 * value references of a get or set.  FMI 2.0 and FMI 3.0 number their statuses alike (OK 0,
 * Warning 1, Discard 2, Error 3, Fatal 4).
 *
 * Before including it the loader defines WMR_STATUS (fmi2Status or fmi3Status), WMR_VALUE_REFERENCE,
 * WMR_HOST_FIELDS (its host's callbacks, as struct fields), WMR_REAL_NAME and WMR_INTEGER_NAME (how
 * its version names the types), has included the generated table, and afterwards defines
 *   static void say(const instance *w, WMR_STATUS status, const char *category, const char *fmt, ...);
 */
#ifndef WMR_INSTANCES_H
#define WMR_INSTANCES_H

#include <pthread.h>
#include <stdlib.h>

enum { WMR_OK, WMR_WARNING, WMR_DISCARD, WMR_ERROR, WMR_FATAL };

enum phase { INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED, LOST };
static const char *PHASE_NAMES[] = {"instantiated", "initialization mode", "step mode",
                                    "terminated", "lost after a fatal error"};

typedef struct {
    void *inner;   /* pythonfmu's instance */
    char alias[48];  /* a symlink to the resources, where their path holds "%20" (calls.h) */
    WMR_HOST_FIELDS
    int logging;   /* the host's debug logging */
    enum phase phase;
} instance;

static void say(const instance *w, WMR_STATUS status, const char *category, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* ---- the registry: the instances and FMU states this loader handed out ----------------------- */
/* A call with a pointer that is not (any more) one of them is refused without touching it: a host
 * that frees an instance twice, steps a freed one, or sets a freed or made-up state gets an error,
 * not a crash. */

typedef struct {
    const void *pointer;
    const instance *owner;  /* NULL: the entry is an instance; else a state this instance handed out */
} handed_out;

static pthread_mutex_t registry_lock = PTHREAD_MUTEX_INITIALIZER;
static handed_out *registry;
static size_t registry_size, registry_capacity;

/* Remember pointer (an instance, or a state of owner); 0 if there is no memory for it. */
static int hand_out(const void *pointer, const instance *owner) {
    int done = 1;
    pthread_mutex_lock(&registry_lock);
    if (registry_size == registry_capacity) {
        size_t capacity = registry_capacity ? 2 * registry_capacity : 16;
        handed_out *grown = realloc(registry, capacity * sizeof *grown);
        if (grown) registry = grown, registry_capacity = capacity;
        else done = 0;
    }
    if (done) registry[registry_size++] = (handed_out){pointer, owner};
    pthread_mutex_unlock(&registry_lock);
    return done;
}

/* Whether pointer is an instance (state = 0) or a state (state = 1) handed out and not taken back. */
static int is_handed_out(const void *pointer, int state) {
    int found = 0;
    pthread_mutex_lock(&registry_lock);
    for (size_t i = registry_size; i-- > 0 && !found;)
        found = registry[i].pointer == pointer && (registry[i].owner != NULL) == state;
    pthread_mutex_unlock(&registry_lock);
    return found;
}

/* Forget pointer (and, for an instance, the states it handed out); whether it was handed out. */
static int take_back(const void *pointer, int state) {
    int found = 0;
    pthread_mutex_lock(&registry_lock);
    for (size_t i = registry_size; i-- > 0;) {
        int match = registry[i].pointer == pointer && (registry[i].owner != NULL) == state;
        int its_state = !state && registry[i].owner == pointer;
        if (match || its_state) {
            found |= match;
            registry[i] = registry[--registry_size];
        }
    }
    pthread_mutex_unlock(&registry_lock);
    return found;
}



#define REFUSE(w, ...) (say((w), (WMR_STATUS)WMR_ERROR, "logStatusError", __VA_ARGS__), (WMR_STATUS)WMR_ERROR)

/* A status from pythonfmu: remember a fatal one (the instance is gone). */
static WMR_STATUS passed(instance *w, WMR_STATUS status) {
    if (status == (WMR_STATUS)WMR_FATAL) w->phase = LOST;
    return status;
}

/* A call forwarded to pythonfmu that, when it succeeds, moves the instance to ``next``. */
static WMR_STATUS moved(instance *w, WMR_STATUS status, enum phase next) {
    status = passed(w, status);
    if (status <= (WMR_STATUS)WMR_WARNING) w->phase = next;
    return status;
}

/* What the slave says of the last call (read through WMR_REFUSAL_VR): bit 0 refused (it has
 * logged why), bit 1 initialized. */
enum { REFUSED = 1, INITIALIZED = 2 };

static WMR_STATUS usable(instance *w, const char *call) {
    if (!w || !is_handed_out(w, 0)) return (WMR_STATUS)WMR_ERROR;  /* no instance: no logger to tell */
    if (python_gone())  /* terminate and free answer before they get here (outlived()) */
        return REFUSE(w, "%s: the Python interpreter this FMU's model runs on has been finalized (the host "
                      "process is exiting): nothing can be computed any more", call);
    if (w->phase == LOST) {
        say(w, (WMR_STATUS)WMR_FATAL, "logStatusFatal", "%s: the instance was lost after a fatal error", call);
        return (WMR_STATUS)WMR_FATAL;
    }
    return (WMR_STATUS)WMR_OK;
}

/* fmi2Terminate/fmi3Terminate and the FreeInstance calls of a host that outlived the interpreter
 * (python_gone()): done, with nothing of pythonfmu's touched (Python owns it and has released it). */
static int outlived(instance *w) {
    if (!python_gone()) return 0;
    if (w && w->phase != LOST) w->phase = TERMINATED;  /* w: an instance handed out (calls.h checks) */
    return 1;
}

#define IN(p) (1 << (p))
static WMR_STATUS in_phase(instance *w, const char *call, int allowed) {
    WMR_STATUS s = usable(w, call);
    if (s != (WMR_STATUS)WMR_OK) return s;
    if (!(allowed & IN(w->phase))) return REFUSE(w, "%s is not allowed in %s", call, PHASE_NAMES[w->phase]);
    return (WMR_STATUS)WMR_OK;
}
#define ANY_PHASE (IN(INSTANTIATED) | IN(INITIALIZATION) | IN(STEPPING) | IN(TERMINATED))
#define SETTABLE (IN(INSTANTIATED) | IN(INITIALIZATION) | IN(STEPPING))

static const char *causality_words(char causality) {
    switch (causality) {
    case C_OUTPUT: return "an output";
    case C_CALCULATED: return "a calculated parameter";
    case C_INDEPENDENT: return "the independent variable";
    default: return "a local variable";
    }
}

/* Refuse a get or set of value references that are not variables of ``type`` this call may use. */
static WMR_STATUS check_references(instance *w, const char *call, const WMR_VALUE_REFERENCE vr[], size_t nvr,
                                   char type, int setting) {
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_VARIABLES) return REFUSE(w, "%s: no variable has valueReference %u", call, vr[i]);
        const wmr_variable *v = &WMR_VARIABLES[vr[i]];
        if (v->type != type)
            return REFUSE(w, "%s: variable %s (valueReference %u) is %s", call, v->name, vr[i],
                          v->type == TYPE_REAL ? WMR_REAL_NAME : WMR_INTEGER_NAME);
        if (!setting) continue;
        if (v->causality != C_INPUT && v->causality != C_PARAMETER)
            return REFUSE(w, "%s: %s is %s: it cannot be set", call, v->name, causality_words(v->causality));
        if (v->causality == C_PARAMETER && w->phase != INSTANTIATED && w->phase != INITIALIZATION)
            return REFUSE(w, "%s: parameter %s is fixed: it cannot change after initialization", call, v->name);
    }
    return (WMR_STATUS)WMR_OK;
}

#endif
