/*
 * What every FMI call of either loader does around pythonfmu's, written once: fmi2_loader.c and
 * fmi3_loader.c are the FMI 2.0 and FMI 3.0 faces over it, each a list of thin functions with its
 * version's names and argument lists.  Included after instances.h, once the face has defined say(),
 * slave_status() (what the slave says of the last call) and the status names of instances.h.
 *
 *  - the FMU states: only those this FMU handed out (instances.h's registry) are taken;
 *  - instantiation: the token check (FMI 2.0's GUID, FMI 3.0's instantiationToken), the
 *    interpreter, a resource location;
 *  - the moves between phases and what each call refuses before pythonfmu sees it.
 */
#ifndef WMR_CALLS_H
#define WMR_CALLS_H

#include <dirent.h>
#include <unistd.h>

/* ---- instantiation --------------------------------------------------------------------------- */

/* 1 if ``token`` (what the host read as the GUID, FMI 3.0's instantiationToken) is not this FMU's: refused
 * with a log line giving both (checked before any Python is loaded). FMI: "This argument cannot be null".
 * ``what`` names the token, ``own`` how this FMU's is named ("GUID " or ""), ``required`` what the version
 * says it must be. */
static int refused_token(const instance *host_only, const char *call, const char *what, const char *own,
                         const char *required, const char *token) {
    if (token && strcmp(token, WMR_GUID) == 0) return 0;
    if (!token || !*token)
        say(host_only, (WMR_STATUS)WMR_ERROR, "logStatusError",
            "%s: %s: the host passed no %s (%s); %s of the FMU's modelDescription.xml, %s",
            WMR_MODEL_NAME, call, what, token ? "an empty string" : "NULL", required, WMR_GUID);
    else
        say(host_only, (WMR_STATUS)WMR_ERROR, "logStatusError",
            "%s: %s: %s %.200s does not match this FMU's %s%s: the model description the host read is not the one "
            "this binary was built with", WMR_MODEL_NAME, call, what, token, own, WMR_GUID);
    return 1;
}

/* 1 if no instance can be made: no interpreter or no pythonfmu library (load_error), the interpreter gone,
 * or no resource location (the FMU's code is in its resources folder); refused with a log line. */
static int cannot_make(const instance *host_only, const char *call, const char *resources) {
    pthread_once(&load_once, load);
    const char *why = cannot_instantiate();
    if (why) {
        say(host_only, (WMR_STATUS)WMR_FATAL, "logStatusFatal", "%s: %s", WMR_MODEL_NAME, why);
        return 1;
    }
    if (!resources || !*resources) {
        say(host_only, (WMR_STATUS)WMR_ERROR, "logStatusError",
            "%s: %s: the host passed no resource location (%s): the FMU's code is in its resources folder",
            WMR_MODEL_NAME, call, resources ? "an empty string" : "NULL");
        return 1;
    }
    return 0;
}

static int is_folder(const char *path) {  /* opendir, not stat: stat is a symbol of glibc 2.33 (python_host.h) */
    DIR *d = opendir(path);
    if (d) closedir(d);
    return d != NULL;
}

/* The resources folder a host gave, checked (an existing folder) and, where its path holds "%20", given a
 * symlink in a new folder of /tmp into alias: pythonfmu and pythonfmu3 make every "%20" of the location a
 * space (what a URI's encoding of one is), so such a folder was not found.  1, or 0 refused with a log line. */
static int given_resources(const instance *host_only, const char *call, const char *folder, char *alias,
                           size_t size) {
    if (!is_folder(folder)) {
        say(host_only, (WMR_STATUS)WMR_ERROR, "logStatusError", "%s: %s: the resources folder %.300s does not exist",
            WMR_MODEL_NAME, call, folder);
        return 0;
    }
    alias[0] = 0;
    if (!strstr(folder, "%20")) return 1;
    char made[] = "/tmp/wmr-cosim-XXXXXX";
    if (mkdtemp(made)) {
        snprintf(alias, size, "%s/resources", made);
        if (symlink(folder, alias) == 0) return 1;
        rmdir(made);
    }
    alias[0] = 0;
    say(host_only, (WMR_STATUS)WMR_ERROR, "logStatusError", "%s: %s: the resources' path holds \"%%20\", which "
        "pythonfmu reads as a space, and no symlink to it could be made in /tmp", WMR_MODEL_NAME, call);
    return 0;
}

/* The symlink an instance's resources were given through, and its folder, removed. */
static void drop_alias(instance *w) {
    if (!w->alias[0]) return;
    unlink(w->alias);
    char *slash = strrchr(w->alias, '/');
    if (slash) *slash = 0, rmdir(w->alias);
    w->alias[0] = 0;
}

/* The instance w, made: registered, or freed again (NULL) if that fails. */
static instance *made(instance *w, void (*free_inner)(void *)) {
    if (w && w->inner && hand_out(w, NULL)) return w;
    if (w && w->inner) free_inner(w->inner);
    if (w) drop_alias(w);
    return NULL;
}

/* A free of the instance c: once, and nothing of pythonfmu's after a fatal error (it released the
 * instance's Python objects then) or once the interpreter is gone.  1 if c was an instance to free. */
static int freeing(instance *w, void (*free_inner)(void *)) {
    if (!w || !take_back(w, 0)) return 0;  /* never handed out, or freed already: nothing to touch */
    if (!outlived(w) && w->phase != LOST) free_inner(w->inner);
    drop_alias(w);
    return 1;
}

/* ---- the calls ------------------------------------------------------------------------------- */

static WMR_STATUS state_freed(instance *w, const char *call, void **state, WMR_STATUS (*free_state)(void *, void **));

static WMR_STATUS exit_initialization(instance *w, const char *call, WMR_STATUS (*exit_mode)(void *)) {
    WMR_STATUS s = in_phase(w, call, IN(INITIALIZATION));
    if (s != (WMR_STATUS)WMR_OK) return s;
    s = passed(w, exit_mode(w->inner));
    if (s > (WMR_STATUS)WMR_WARNING) return s;
    if (slave_status(w) & REFUSED) return w->phase == LOST ? (WMR_STATUS)WMR_FATAL : (WMR_STATUS)WMR_ERROR;
    w->phase = STEPPING;  /* else still initializing: the parameters may be put right */
    return s;
}

static WMR_STATUS terminating(instance *w, const char *call, WMR_STATUS (*terminate)(void *)) {
    if (is_handed_out(w, 0) && outlived(w)) return (WMR_STATUS)WMR_OK;
    WMR_STATUS s = in_phase(w, call, IN(STEPPING));
    return s != (WMR_STATUS)WMR_OK ? s : moved(w, terminate(w->inner), TERMINATED);
}

static WMR_STATUS resetting(instance *w, const char *call, WMR_STATUS (*reset)(void *)) {
    WMR_STATUS s = usable(w, call);
    return s != (WMR_STATUS)WMR_OK ? s : moved(w, reset(w->inner), INSTANTIATED);
}

/* What a step must be before the slave sees it: in step mode, finite and > 0. */
static WMR_STATUS step_checked(instance *w, const char *call, double t, double h) {
    WMR_STATUS s = in_phase(w, call, IN(STEPPING));
    if (s != (WMR_STATUS)WMR_OK) return s;
    if (!(h > 0) || !isfinite(h) || !isfinite(t))
        return REFUSE(w, "%s: communication step %g s at t = %g s: the step must be finite and > 0", call, h, t);
    return s;
}

/* A step's status: the slave refused the step (pythonfmu's fmi2Discard) and said why: an error. */
static WMR_STATUS stepped(instance *w, WMR_STATUS s) {
    s = passed(w, s);
    return s == (WMR_STATUS)WMR_DISCARD ? (WMR_STATUS)WMR_ERROR : s;
}

/* Before a call that takes an FMU state: the instance usable and the state one it handed out. */
static WMR_STATUS state_checked(instance *w, const char *call, const void *state) {
    WMR_STATUS s = usable(w, call);
    if (s != (WMR_STATUS)WMR_OK) return s;
    if (!state) return REFUSE(w, "%s: no state given", call);
    if (!is_handed_out(state, 1))
        return REFUSE(w, "%s: state refused, the instance is unchanged: it is not a state this FMU handed out "
                      "(another FMU's, one freed already, or none at all)", call);
    return s;
}

/* After a state was taken (get, deserialize): remember it; a state there is no memory to remember is freed. */
static WMR_STATUS state_made(instance *w, WMR_STATUS s, void *const *state, WMR_STATUS (*free_state)(void *, void **)) {
    s = passed(w, s);
    if (s > (WMR_STATUS)WMR_WARNING || !*state) return s;
    if (!hand_out(*state, w)) {
        free_state(w->inner, (void **)state);
        return REFUSE(w, "no memory to keep an FMU state");
    }
    return s;
}

/* A get of the FMU state into *state: a state this FMU handed out there is freed and a new one made (FMI
 * allows the FMU to reuse it; pythonfmu would leave it behind); anything else there is left alone. */
static WMR_STATUS state_taken(instance *w, const char *call, void **state, WMR_STATUS (*get)(void *, void **),
                              WMR_STATUS (*free_state)(void *, void **)) {
    WMR_STATUS s = usable(w, call);
    if (s == (WMR_STATUS)WMR_OK && !state) return REFUSE(w, "%s: no place for the state given", call);
    if (s != (WMR_STATUS)WMR_OK) return s;
    if (*state && is_handed_out(*state, 1)) {
        s = state_freed(w, call, state, free_state);
        if (s > (WMR_STATUS)WMR_WARNING) return s;
    }
    *state = NULL;
    return state_made(w, get(w->inner, state), state, free_state);
}

/* After a state was set: the phase the state was taken in. */
static WMR_STATUS state_set(instance *w, WMR_STATUS s) {
    s = passed(w, s);
    if (s > (WMR_STATUS)WMR_WARNING) return s;
    int code = slave_status(w);
    if (code & REFUSED) return w->phase == LOST ? (WMR_STATUS)WMR_FATAL : (WMR_STATUS)WMR_ERROR;
    w->phase = (code & INITIALIZED) ? STEPPING : INITIALIZATION;
    return s;
}

/* A free of a state: none given is nothing to do; one not handed out is refused. */
static WMR_STATUS state_freed(instance *w, const char *call, void **state, WMR_STATUS (*free_state)(void *, void **)) {
    WMR_STATUS s = usable(w, call);
    if (s != (WMR_STATUS)WMR_OK || !state || !*state) return s;
    if (!take_back(*state, 1))
        return REFUSE(w, "%s: the state is not one this FMU handed out, or it was freed already", call);
    s = passed(w, free_state(w->inner, state));
    if (s <= (WMR_STATUS)WMR_WARNING) *state = NULL;
    return s;
}

#endif
