/*
 * The binary of every wmr-cosim FMU: an FMI 2.0 co-simulation library that brings the Python
 * interpreter the FMU's code runs on, and stands between the host and pythonfmu's library.
 *
 * pythonfmu's library (shipped beside this one as WMR_REAL_LIBRARY) calls the Python C API but
 * is not linked against libpython: it works only in a process that already holds an interpreter.
 * This library, loaded by the host as binaries/<platform>/<modelIdentifier>.so:
 *
 *  - refuses fmi2Instantiate, with a log line naming both, when the host passes a GUID other than
 *    WMR_GUID, the guid of the FMU's modelDescription.xml (pythonfmu's library ignores it). FMI 2.0
 *    (section 2.1.5): fmuGUID "must be identical to the one stored inside the fmi2Instantiate
 *    function. Otherwise the C code and the XML file of the FMU are not consistent to each
 *    other. This argument cannot be null." So NULL and "" are refused as well;
 *  - uses the host's interpreter when the process has one (a Python host never gets a second
 *    one), and otherwise loads a shared libpython: the file named by the environment variable
 *    WMR_COSIM_LIBPYTHON, else the interpreter the FMU carries (WMR_BUNDLE, bundle.py), else the
 *    machine's: the file recorded at build (WMR_LIBPYTHON), the library of that name found by the
 *    dynamic linker (WMR_LIBPYTHON_SONAME), newer 3.x ones; it initializes it isolated, without
 *    signal handlers and without `site` (the FMU's code is standard library only), and never
 *    finalizes it;
 *  - refuses what FMI forbids, with fmi2Error and a log line, before pythonfmu sees it (there,
 *    any Python exception is fmi2Fatal and destroys the instance): unknown value references,
 *    wrong types, setting an output, a calculated parameter, or a parameter after
 *    initialization, calls out of order; a step the FMU's code refuses (fmi2Discard from
 *    pythonfmu) becomes fmi2Error; parameters refused at fmi2ExitInitializationMode leave the
 *    instance in initialization mode (the slave answers the reserved Integer WMR_REFUSAL_VR);
 *  - always passes warnings and errors to the host's logger, the rest only with logging on;
 *  - after fmi2Fatal, frees nothing in fmi2FreeInstance (pythonfmu has already released the
 *    instance's Python objects and would release them again);
 *  - is never unloaded (-z nodelete), nor is pythonfmu's library or libpython: unloading them
 *    corrupts the heap of the process;
 *  - releases pythonfmu's interpreter state from an exit handler of its own, before pythonfmu's
 *    library would release it twice (python_host.h);
 *  - once the interpreter is gone (finalized by a host that makes FMI calls after it, or its state
 *    released at exit), calls nothing of pythonfmu's: fmi2Terminate and fmi2FreeInstance return
 *    and release only what is the loader's, every other call is fmi2Error with a log line;
 *  - knows which instances and FMU states it handed out (instances.h): a freed or made-up one is
 *    refused without being touched (fmi2FreeInstance twice, a step after it, a freed state set);
 *    no resource location is refused at fmi2Instantiate (pythonfmu aborted on it).
 *
 * This file is the FMI 2.0 face: what a call does around pythonfmu's is calls.h's, shared with
 * fmi3_loader.c; the interpreter is python_host.h's.
 *
 * Compiled once by wmr_cosim.components.loader, and linked with each FMU's generated table (table.h).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

#include "table.h"

/* ---- the real library ------------------------------------------------------------------ */

#define REAL_FUNCTIONS(X) \
    X(fmi2InstantiateTYPE, fmi2Instantiate) X(fmi2FreeInstanceTYPE, fmi2FreeInstance) \
    X(fmi2SetupExperimentTYPE, fmi2SetupExperiment) \
    X(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode) \
    X(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode) \
    X(fmi2TerminateTYPE, fmi2Terminate) X(fmi2ResetTYPE, fmi2Reset) \
    X(fmi2GetRealTYPE, fmi2GetReal) X(fmi2GetIntegerTYPE, fmi2GetInteger) \
    X(fmi2SetRealTYPE, fmi2SetReal) X(fmi2SetIntegerTYPE, fmi2SetInteger) \
    X(fmi2GetFMUstateTYPE, fmi2GetFMUstate) X(fmi2SetFMUstateTYPE, fmi2SetFMUstate) \
    X(fmi2FreeFMUstateTYPE, fmi2FreeFMUstate) \
    X(fmi2SerializedFMUstateSizeTYPE, fmi2SerializedFMUstateSize) \
    X(fmi2SerializeFMUstateTYPE, fmi2SerializeFMUstate) \
    X(fmi2DeSerializeFMUstateTYPE, fmi2DeSerializeFMUstate) \
    X(fmi2DoStepTYPE, fmi2DoStep) X(fmi2GetRealStatusTYPE, fmi2GetRealStatus) \
    X(fmi2GetBooleanStatusTYPE, fmi2GetBooleanStatus)

#include "python_host.h"  /* real, with the REAL_FUNCTIONS; load(): the interpreter and the real library */

/* ---- instances ------------------------------------------------------------------------- */

#define WMR_STATUS fmi2Status
#define WMR_VALUE_REFERENCE fmi2ValueReference
#define WMR_REAL_NAME "Real"
#define WMR_INTEGER_NAME "Integer"
#define WMR_HOST_FIELDS                                                                     \
    fmi2CallbackFunctions host;   /* the host's callbacks */                                \
    fmi2CallbackFunctions ours;   /* what pythonfmu gets: our logger, the host's memory */  \
    char *name;
#include "instances.h"

/* The host's logger gets the finished text as its format, each '%' doubled: right for a host
 * that formats the message and for one that prints it as it is (most hosts written over an FFI). */
static void tell_host(const instance *w, fmi2Status status, const char *category, const char *text) {
    char escaped[2048];
    size_t j = 0;
    for (const char *c = text; *c && j + 2 < sizeof escaped; c++) {
        if (*c == '%') escaped[j++] = '%';
        escaped[j++] = *c;
    }
    escaped[j] = 0;
    w->host.logger(w->host.componentEnvironment, w->name, status, category, escaped);
}

static void say(const instance *w, fmi2Status status, const char *category, const char *fmt, ...) {
    if (!w->host.logger) return;
    char text[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    tell_host(w, status, category, text);
}

/* pythonfmu's messages are text, not formats: pass them on as such. */
static void relay(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                  fmi2String category, fmi2String message, ...) {
    const instance *w = (const instance *)env;
    (void)name;
    if (!w || !w->host.logger || (status < fmi2Warning && !w->logging)) return;
    tell_host(w, status, category && *category ? category : "logAll", message ? message : "");
}

/* What the slave says of the last call (instances.h: REFUSED, INITIALIZED). */
static int slave_status(instance *w) {
    const fmi2ValueReference vr = WMR_REFUSAL_VR;
    fmi2Integer code = 0;
    fmi2Status status = real.fmi2GetInteger(w->inner, &vr, 1, &code);
    if (status == fmi2Fatal) w->phase = LOST;
    return status != fmi2OK ? REFUSED : code;
}

#include "calls.h"  /* the registry's use, instantiation's checks, the moves between phases */

/* The folder a resource location names, into path: FMI 2.0 passes a file URI (RFC 3986: file:///p,
 * file://localhost/p or file:/p, percent-encoded, as fmpy's Path.as_uri() makes it), which pythonfmu
 * takes for a path once "file://" is cut off: a folder with a space, a non-ASCII letter, '%', '#' or
 * '?' in its name was not found (and the host crashed).  1, or 0 if it is no file URI of an absolute path. */
static int resource_folder(const char *location, char *path, size_t size) {
    const char *p = location;
    if (strncmp(p, "file:", 5) != 0) return 0;
    p += 5;
    if (strncmp(p, "//", 2) == 0) {
        p += 2;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
        else if (*p != '/') return 0;  /* another host's file */
    }
    if (*p != '/') return 0;
    size_t n = 0;
    for (; *p && n + 1 < size; p++) {
        int high, low;
        if (*p == '%' && sscanf(p + 1, "%1x%1x", &high, &low) == 2 && (high || low)) {
            path[n++] = (char)(high * 16 + low);
            p += 2;
        } else if (*p == '%') {
            return 0;  /* "%" not followed by two hex digits, or %00 */
        } else {
            path[n++] = *p;
        }
    }
    path[n] = 0;
    if (*p) return 0;
    if (!is_folder(path)) {  /* many hosts pass the path as it is, not encoded: "%41" there is "%41" */
        const char *raw = strchr(location + 5, '/');
        while (raw && raw[1] == '/') raw++;  /* file:/// or file:// */
        if (strncmp(location, "file://localhost/", 17) == 0) raw = location + 16;
        if (raw && is_folder(raw)) snprintf(path, size, "%s", raw);
    }
    return 1;
}

/* ---- FMI 2.0 ------------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    const char *name = instanceName ? instanceName : "";
    if (!functions || !functions->logger) return NULL;  /* FMI 2.0 requires a logger */
    instance host_only = {.host = *functions, .name = (char *)name};
    if (refused_token(&host_only, "fmi2Instantiate", "GUID", "GUID ", "FMI 2.0 requires the guid", fmuGUID) ||
        cannot_make(&host_only, "fmi2Instantiate", fmuResourceLocation))
        return NULL;
    if (fmuType != fmi2CoSimulation) {
        say(&host_only, fmi2Error, "logStatusError",
            "%s is a co-simulation FMU: it cannot be instantiated for model exchange", WMR_MODEL_NAME);
        return NULL;
    }
    char folder[4096], resources[4200];
    if (!resource_folder(fmuResourceLocation, folder, sizeof folder)) {
        say(&host_only, fmi2Error, "logStatusError",
            "%s: fmi2Instantiate: the resource location %.300s is not a file URI of an absolute path "
            "(file:///...)", WMR_MODEL_NAME, fmuResourceLocation);
        return NULL;
    }
    char alias[48] = "";
    if (!given_resources(&host_only, "fmi2Instantiate", folder, alias, sizeof alias)) return NULL;
    snprintf(resources, sizeof resources, "file://%s", alias[0] ? alias : folder);  /* pythonfmu cuts file:// off */
    instance *w = calloc(1, sizeof *w);
    if (!w || !(w->name = strdup(name))) {
        free(w);
        return NULL;
    }
    w->host = *functions;
    w->ours = *functions;
    w->ours.logger = relay;
    w->ours.componentEnvironment = w;
    w->logging = loggingOn == fmi2True;
    snprintf(w->alias, sizeof w->alias, "%s", alias);
    w->inner = real.fmi2Instantiate(name, fmuType, fmuGUID, resources, &w->ours, visible, fmi2True);
    if (!made(w, real.fmi2FreeInstance)) {
        free(w->name);
        free(w);
        return NULL;
    }
    return w;
}

void fmi2FreeInstance(fmi2Component c) {
    instance *w = (instance *)c;
    if (!freeing(w, real.fmi2FreeInstance)) return;
    free(w->name);
    free(w);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    instance *w = (instance *)c;
    fmi2Status s = usable(w, "fmi2SetDebugLogging");
    (void)nCategories, (void)categories;
    if (s == fmi2OK) w->logging = loggingOn == fmi2True;
    return s;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    instance *w = (instance *)c;
    fmi2Status s = in_phase(w, "fmi2SetupExperiment", IN(INSTANTIATED));
    if (s != fmi2OK) return s;
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime)))
        return REFUSE(w, "fmi2SetupExperiment: start time %g and stop time %g do not make an interval",
                      startTime, stopTimeDefined ? stopTime : INFINITY);
    return passed(w, real.fmi2SetupExperiment(w->inner, toleranceDefined, tolerance, startTime,
                                              stopTimeDefined, stopTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    instance *w = (instance *)c;
    fmi2Status s = in_phase(w, "fmi2EnterInitializationMode", IN(INSTANTIATED));
    if (s != fmi2OK) return s;
    return moved(w, real.fmi2EnterInitializationMode(w->inner), INITIALIZATION);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return exit_initialization((instance *)c, "fmi2ExitInitializationMode", real.fmi2ExitInitializationMode);
}

fmi2Status fmi2Terminate(fmi2Component c) {
    return terminating((instance *)c, "fmi2Terminate", real.fmi2Terminate);
}

fmi2Status fmi2Reset(fmi2Component c) {
    return resetting((instance *)c, "fmi2Reset", real.fmi2Reset);
}

/* Get and set Real and Integer: checked here, then pythonfmu's (the hot path: a few compares). */
#define CHECKED_ACCESS(call, vtype, constness, type, setting, phases)                          \
    fmi2Status call(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,                \
                    constness vtype value[]) {                                                 \
        instance *w = (instance *)c;                                                           \
        fmi2Status s = in_phase(w, #call, phases);                                             \
        if (s == fmi2OK) s = check_references(w, #call, vr, nvr, type, setting);               \
        return s != fmi2OK ? s : passed(w, real.call(w->inner, vr, nvr, value));               \
    }
CHECKED_ACCESS(fmi2GetReal, fmi2Real, , TYPE_REAL, 0, ANY_PHASE)
CHECKED_ACCESS(fmi2GetInteger, fmi2Integer, , TYPE_INTEGER, 0, ANY_PHASE)
CHECKED_ACCESS(fmi2SetReal, fmi2Real, const, TYPE_REAL, 1, SETTABLE)
CHECKED_ACCESS(fmi2SetInteger, fmi2Integer, const, TYPE_INTEGER, 1, SETTABLE)

/* The FMUs have no Boolean or String variables: only empty lists are accepted. */
#define NO_VARIABLES_OF(call, T, vtype, constness)                                             \
    fmi2Status call(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,                \
                    constness vtype value[]) {                                                 \
        instance *w = (instance *)c;                                                           \
        fmi2Status s = usable(w, #call);                                                       \
        (void)value;                                                                           \
        if (s != fmi2OK || nvr == 0) return s;                                                 \
        return REFUSE(w, "%s: no " T " variable has valueReference %u", #call, vr[0]);         \
    }
NO_VARIABLES_OF(fmi2GetBoolean, "Boolean", fmi2Boolean, )
NO_VARIABLES_OF(fmi2SetBoolean, "Boolean", fmi2Boolean, const)
NO_VARIABLES_OF(fmi2GetString, "String", fmi2String, )
NO_VARIABLES_OF(fmi2SetString, "String", fmi2String, const)

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    return state_taken((instance *)c, "fmi2GetFMUstate", state, real.fmi2GetFMUstate, real.fmi2FreeFMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    instance *w = (instance *)c;
    fmi2Status s = state_checked(w, "fmi2SetFMUstate", state);
    return s != fmi2OK ? s : state_set(w, real.fmi2SetFMUstate(w->inner, state));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    return state_freed((instance *)c, "fmi2FreeFMUstate", state, real.fmi2FreeFMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    instance *w = (instance *)c;
    fmi2Status s = state_checked(w, "fmi2SerializedFMUstateSize", state);
    if (s == fmi2OK && !size) return REFUSE(w, "fmi2SerializedFMUstateSize: no place for the size given");
    return s != fmi2OK ? s : passed(w, real.fmi2SerializedFMUstateSize(w->inner, state, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    instance *w = (instance *)c;
    fmi2Status s = state_checked(w, "fmi2SerializeFMUstate", state);
    if (s == fmi2OK && !bytes) return REFUSE(w, "fmi2SerializeFMUstate: no buffer given");
    return s != fmi2OK ? s : passed(w, real.fmi2SerializeFMUstate(w->inner, state, bytes, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    instance *w = (instance *)c;
    fmi2Status s = usable(w, "fmi2DeSerializeFMUstate");
    if (s == fmi2OK && (!bytes || !state)) return REFUSE(w, "fmi2DeSerializeFMUstate: no bytes or no place given");
    if (s != fmi2OK) return s;
    *state = NULL;
    return state_made(w, real.fmi2DeSerializeFMUstate(w->inner, bytes, size, state), state, real.fmi2FreeFMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    instance *w = (instance *)c;
    fmi2Status s = usable(w, "fmi2GetDirectionalDerivative");
    return s != fmi2OK ? s : REFUSE(w, "fmi2GetDirectionalDerivative is not provided");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    instance *w = (instance *)c;
    fmi2Status s = usable(w, "fmi2SetRealInputDerivatives");
    return s != fmi2OK ? s : REFUSE(w, "fmi2SetRealInputDerivatives is not provided (canInterpolateInputs is false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    instance *w = (instance *)c;
    fmi2Status s = usable(w, "fmi2GetRealOutputDerivatives");
    return s != fmi2OK ? s : REFUSE(w, "fmi2GetRealOutputDerivatives is not provided (maxOutputDerivativeOrder is 0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    instance *w = (instance *)c;
    fmi2Status s = step_checked(w, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
    return s != fmi2OK ? s : stepped(w, real.fmi2DoStep(w->inner, currentCommunicationPoint, communicationStepSize,
                                                         noSetFMUStatePriorToCurrentPoint));
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    instance *w = (instance *)c;
    fmi2Status s = usable(w, "fmi2CancelStep");
    return s != fmi2OK ? s : REFUSE(w, "fmi2CancelStep: steps are never asynchronous here");
}

/* Only asynchronous steps (never taken here) have a status to ask; the rest is pythonfmu's. */
#define NO_STATUS_OF(call, vtype)                                                              \
    fmi2Status call(fmi2Component c, const fmi2StatusKind s, vtype *value) {                   \
        instance *w = (instance *)c;                                                           \
        fmi2Status r = usable(w, #call);                                                       \
        (void)s, (void)value;                                                                  \
        return r != fmi2OK ? r : fmi2Discard;                                                  \
    }
NO_STATUS_OF(fmi2GetStatus, fmi2Status)
NO_STATUS_OF(fmi2GetIntegerStatus, fmi2Integer)
NO_STATUS_OF(fmi2GetStringStatus, fmi2String)

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    instance *w = (instance *)c;
    fmi2Status r = usable(w, "fmi2GetRealStatus");
    return r != fmi2OK ? r : passed(w, real.fmi2GetRealStatus(w->inner, s, value));
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    instance *w = (instance *)c;
    fmi2Status r = usable(w, "fmi2GetBooleanStatus");
    return r != fmi2OK ? r : passed(w, real.fmi2GetBooleanStatus(w->inner, s, value));
}
