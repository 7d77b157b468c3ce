/*
 * The binary of every wmr-cosim FMI 3.0 FMU: an FMI 3.0 co-simulation library that brings the
 * Python interpreter the FMU's code runs on, and stands between the host and pythonfmu3's library.
 * What fmi2_loader.c does for FMI 2.0, for FMI 3.0 (python_host.h is what both share):
 *
 *  - refuses fmi3InstantiateCoSimulation, with a log line naming both, when the host passes an
 *    instantiationToken other than WMR_GUID, the one of the FMU's modelDescription.xml (FMI 3.0,
 *    2.3.1: the token "is used to check that the modelDescription.xml file is compatible with the
 *    implementation of the FMU"; pythonfmu3's library ignores it); NULL and "" are refused as well;
 *    model exchange and scheduled execution are refused: the FMU is co-simulation only;
 *  - uses the host's interpreter when the process has one, and otherwise loads a shared libpython
 *    (python_host.h), never finalized;
 *  - refuses what FMI forbids, with fmi3Error and a log line, before pythonfmu3 sees it (there, any
 *    Python exception is fmi3Fatal and destroys the instance): unknown value references, wrong
 *    types, arrays (nValues other than the number of variables: every variable is a scalar),
 *    setting an output, a calculated parameter, the independent variable time, or a parameter
 *    after initialization, calls out of order, non-finite or inverted start and stop times;
 *    parameters refused at fmi3ExitInitializationMode leave the instance in initialization mode
 *    (the slave answers the reserved Int32 WMR_REFUSAL_VR), and so does a state refused by
 *    fmi3SetFMUState;
 *  - hands the start time of fmi3EnterInitializationMode, and its stop time when defined, which
 *    pythonfmu3 drops, to the slave through the reserved Float64s WMR_START_TIME_VR, WMR_STOP_TIME_VR;
 *  - sets fmi3DoStep's eventHandlingNeeded and earlyReturn (false: no events, no early return),
 *    which pythonfmu3 leaves as the host passed them;
 *  - frees the old state when fmi3GetFMUState is given one to overwrite, and sets the host's
 *    pointer to NULL in fmi3FreeFMUState (FMI 3.0, 2.2.6.4; pythonfmu3 does neither);
 *  - always passes warnings and errors to the host's logger, the rest only with logging on; FMI 3.0
 *    messages are plain text, passed on as they are;
 *  - after fmi3Fatal, frees nothing in fmi3FreeInstance;
 *  - is never unloaded (-z nodelete), nor is pythonfmu3's library or libpython;
 *  - releases pythonfmu3's interpreter state from an exit handler of its own, before pythonfmu3's
 *    library would release it twice (python_host.h);
 *  - once the interpreter is gone, calls nothing of pythonfmu3's (fmi2_loader.c says how).
 *
 * Compiled once by wmr_cosim.components.loader, and linked with each FMU's generated table (table.h).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#include "table.h"

/* ---- the real library ------------------------------------------------------------------ */

#define REAL_FUNCTIONS(X) \
    X(fmi3InstantiateCoSimulationTYPE, fmi3InstantiateCoSimulation) X(fmi3FreeInstanceTYPE, fmi3FreeInstance) \
    X(fmi3SetDebugLoggingTYPE, fmi3SetDebugLogging) \
    X(fmi3EnterInitializationModeTYPE, fmi3EnterInitializationMode) \
    X(fmi3ExitInitializationModeTYPE, fmi3ExitInitializationMode) \
    X(fmi3TerminateTYPE, fmi3Terminate) X(fmi3ResetTYPE, fmi3Reset) \
    X(fmi3GetFloat64TYPE, fmi3GetFloat64) X(fmi3GetInt32TYPE, fmi3GetInt32) \
    X(fmi3SetFloat64TYPE, fmi3SetFloat64) X(fmi3SetInt32TYPE, fmi3SetInt32) \
    X(fmi3GetFMUStateTYPE, fmi3GetFMUState) X(fmi3SetFMUStateTYPE, fmi3SetFMUState) \
    X(fmi3FreeFMUStateTYPE, fmi3FreeFMUState) \
    X(fmi3SerializedFMUStateSizeTYPE, fmi3SerializedFMUStateSize) \
    X(fmi3SerializeFMUStateTYPE, fmi3SerializeFMUState) \
    X(fmi3DeserializeFMUStateTYPE, fmi3DeserializeFMUState) \
    X(fmi3DoStepTYPE, fmi3DoStep)

#include "python_host.h"  /* real, with the REAL_FUNCTIONS; load(): the interpreter and the real library */

/* ---- instances ------------------------------------------------------------------------- */

#define WMR_STATUS fmi3Status
#define WMR_VALUE_REFERENCE fmi3ValueReference
#define WMR_REAL_NAME "Float64"
#define WMR_INTEGER_NAME "Int32"
#define WMR_HOST_FIELDS                                                                     \
    fmi3InstanceEnvironment host_environment;                                               \
    fmi3LogMessageCallback host_logger;  /* may be NULL: no messages */
#include "instances.h"

static void say(const instance *w, fmi3Status status, const char *category, const char *fmt, ...) {
    if (!w || !w->host_logger) return;
    char text[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    w->host_logger(w->host_environment, status, category, text);
}

/* pythonfmu3's messages, with this instance as their environment, to the host. */
static void relay(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    const instance *w = (const instance *)env;
    if (!w || !w->host_logger || (status < fmi3Warning && !w->logging)) return;
    w->host_logger(w->host_environment, status, category && *category ? category : "logAll",
                   message ? message : "");
}

/* What the slave says of the last call (instances.h: REFUSED, INITIALIZED). */
static int slave_status(instance *w) {
    const fmi3ValueReference vr = WMR_REFUSAL_VR;
    fmi3Int32 code = 0;
    fmi3Status status = real.fmi3GetInt32(w->inner, &vr, 1, &code, 1);
    if (status == fmi3Fatal) w->phase = LOST;
    return status != fmi3OK ? REFUSED : code;
}

#include "calls.h"  /* the registry's use, instantiation's checks, the moves between phases */

/* ---- FMI 3.0 ------------------------------------------------------------------------- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    instance host_only = {.host_environment = instanceEnvironment, .host_logger = logMessage};
    (void)intermediateUpdate;
    if (refused_token(&host_only, "fmi3InstantiateCoSimulation", "instantiationToken", "",
                      "FMI 3.0 requires the one", instantiationToken))
        return NULL;
    if (nRequiredIntermediateVariables > 0 && requiredIntermediateVariables) {
        say(&host_only, fmi3Error, "logStatusError",
            "%s: fmi3InstantiateCoSimulation: intermediate variables are not provided (providesIntermediateUpdate "
            "is false)", WMR_MODEL_NAME);
        return NULL;
    }
    if (cannot_make(&host_only, "fmi3InstantiateCoSimulation", resourcePath)) return NULL;
    char alias[48], resources[64];
    if (!given_resources(&host_only, "fmi3InstantiateCoSimulation", resourcePath, alias, sizeof alias)) return NULL;
    snprintf(resources, sizeof resources, "%s/", alias);
    instance *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    *w = host_only;
    snprintf(w->alias, sizeof w->alias, "%s", alias);
    w->logging = loggingOn == fmi3True;
    w->inner = real.fmi3InstantiateCoSimulation(instanceName ? instanceName : "", instantiationToken,
                                                alias[0] ? resources : resourcePath,
                                                visible, fmi3True, eventModeUsed, earlyReturnAllowed, NULL, 0, w,
                                                relay, NULL);
    if (!made(w, real.fmi3FreeInstance)) {
        free(w);
        return NULL;
    }
    return w;
}

#define NOT_THIS_INTERFACE(call, kind)                                                          \
    say(&(instance){.host_environment = instanceEnvironment, .host_logger = logMessage}, fmi3Error, \
        "logStatusError", "%s is a co-simulation FMU: " #call " (%s) is refused", WMR_MODEL_NAME, kind)

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    NOT_THIS_INTERFACE(fmi3InstantiateModelExchange, "model exchange");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    NOT_THIS_INTERFACE(fmi3InstantiateScheduledExecution, "scheduled execution");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c) {
    instance *w = (instance *)c;
    if (freeing(w, real.fmi3FreeInstance)) free(w);
}

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    instance *w = (instance *)c;
    fmi3Status s = usable(w, "fmi3SetDebugLogging");
    (void)nCategories, (void)categories;
    if (s == fmi3OK) w->logging = loggingOn == fmi3True;
    return s;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    instance *w = (instance *)c;
    fmi3Status s = in_phase(w, "fmi3EnterInitializationMode", IN(INSTANTIATED));
    if (s != fmi3OK) return s;
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime)))
        return REFUSE(w, "fmi3EnterInitializationMode: start time %g and stop time %g do not make an interval",
                      startTime, stopTimeDefined ? stopTime : INFINITY);
    const fmi3ValueReference start_vr = WMR_START_TIME_VR, stop_vr = WMR_STOP_TIME_VR;
    s = passed(w, real.fmi3SetFloat64(w->inner, &start_vr, 1, &startTime, 1));
    if (s <= fmi3Warning && stopTimeDefined) s = passed(w, real.fmi3SetFloat64(w->inner, &stop_vr, 1, &stopTime, 1));
    if (s > fmi3Warning) return s;
    return moved(w, real.fmi3EnterInitializationMode(w->inner, toleranceDefined, tolerance, startTime,
                                                     stopTimeDefined, stopTime), INITIALIZATION);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    return exit_initialization((instance *)c, "fmi3ExitInitializationMode", real.fmi3ExitInitializationMode);
}

fmi3Status fmi3Terminate(fmi3Instance c) {
    return terminating((instance *)c, "fmi3Terminate", real.fmi3Terminate);
}

fmi3Status fmi3Reset(fmi3Instance c) {
    return resetting((instance *)c, "fmi3Reset", real.fmi3Reset);
}

/* Get and set Float64 and Int32: checked here, then pythonfmu3's (the hot path: a few compares). */
#define CHECKED_ACCESS(call, vtype, constness, type, setting, phases)                              \
    fmi3Status call(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, constness vtype value[], \
                    size_t nValues) {                                                              \
        instance *w = (instance *)c;                                                               \
        fmi3Status s = in_phase(w, #call, phases);                                                 \
        if (s == fmi3OK && nValues != nvr)                                                         \
            s = REFUSE(w, "%s: %zu values for %zu value references: every variable of %s is a scalar", \
                       #call, nValues, nvr, WMR_MODEL_NAME);                                       \
        if (s == fmi3OK) s = check_references(w, #call, vr, nvr, type, setting);                   \
        return s != fmi3OK ? s : passed(w, real.call(w->inner, vr, nvr, value, nValues));          \
    }
CHECKED_ACCESS(fmi3GetFloat64, fmi3Float64, , TYPE_REAL, 0, ANY_PHASE)
CHECKED_ACCESS(fmi3GetInt32, fmi3Int32, , TYPE_INTEGER, 0, ANY_PHASE)
CHECKED_ACCESS(fmi3SetFloat64, fmi3Float64, const, TYPE_REAL, 1, SETTABLE)
CHECKED_ACCESS(fmi3SetInt32, fmi3Int32, const, TYPE_INTEGER, 1, SETTABLE)

/* The FMUs have variables of no other type: only empty lists are accepted. */
#define NO_VARIABLES_OF(call, T, vtype, constness)                                                 \
    fmi3Status call(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, constness vtype value[], \
                    size_t nValues) {                                                              \
        instance *w = (instance *)c;                                                               \
        fmi3Status s = usable(w, #call);                                                           \
        (void)value, (void)nValues;                                                                \
        if (s != fmi3OK || nvr == 0) return s;                                                     \
        return REFUSE(w, "%s: no " T " variable has valueReference %u", #call, vr[0]);             \
    }
#define NO_VARIABLES_OF_TYPE(T)                                                                    \
    NO_VARIABLES_OF(fmi3Get##T, #T, fmi3##T, )                                                     \
    NO_VARIABLES_OF(fmi3Set##T, #T, fmi3##T, const)
NO_VARIABLES_OF_TYPE(Float32)
NO_VARIABLES_OF_TYPE(Int8)
NO_VARIABLES_OF_TYPE(UInt8)
NO_VARIABLES_OF_TYPE(Int16)
NO_VARIABLES_OF_TYPE(UInt16)
NO_VARIABLES_OF_TYPE(UInt32)
NO_VARIABLES_OF_TYPE(Int64)
NO_VARIABLES_OF_TYPE(UInt64)
NO_VARIABLES_OF_TYPE(Boolean)
NO_VARIABLES_OF_TYPE(String)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    instance *w = (instance *)c;
    fmi3Status s = usable(w, "fmi3GetBinary");
    (void)valueSizes, (void)values, (void)nValues;
    if (s != fmi3OK || nvr == 0) return s;
    return REFUSE(w, "fmi3GetBinary: no Binary variable has valueReference %u", vr[0]);
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    instance *w = (instance *)c;
    fmi3Status s = usable(w, "fmi3SetBinary");
    (void)valueSizes, (void)values, (void)nValues;
    if (s != fmi3OK || nvr == 0) return s;
    return REFUSE(w, "fmi3SetBinary: no Binary variable has valueReference %u", vr[0]);
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    instance *w = (instance *)c;
    fmi3Status s = usable(w, "fmi3GetClock");
    (void)values;
    if (s != fmi3OK || nvr == 0) return s;
    return REFUSE(w, "fmi3GetClock: no Clock variable has valueReference %u", vr[0]);
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
    instance *w = (instance *)c;
    fmi3Status s = usable(w, "fmi3SetClock");
    (void)values;
    if (s != fmi3OK || nvr == 0) return s;
    return REFUSE(w, "fmi3SetClock: no Clock variable has valueReference %u", vr[0]);
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state) {
    return state_taken((instance *)c, "fmi3GetFMUState", state, real.fmi3GetFMUState, real.fmi3FreeFMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state) {
    instance *w = (instance *)c;
    fmi3Status s = state_checked(w, "fmi3SetFMUState", state);
    return s != fmi3OK ? s : state_set(w, real.fmi3SetFMUState(w->inner, state));
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state) {
    return state_freed((instance *)c, "fmi3FreeFMUState", state, real.fmi3FreeFMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size) {
    instance *w = (instance *)c;
    fmi3Status s = state_checked(w, "fmi3SerializedFMUStateSize", state);
    if (s == fmi3OK && !size) return REFUSE(w, "fmi3SerializedFMUStateSize: no place for the size given");
    return s != fmi3OK ? s : passed(w, real.fmi3SerializedFMUStateSize(w->inner, state, size));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte bytes[], size_t size) {
    instance *w = (instance *)c;
    fmi3Status s = state_checked(w, "fmi3SerializeFMUState", state);
    if (s == fmi3OK && !bytes) return REFUSE(w, "fmi3SerializeFMUState: no buffer given");
    return s != fmi3OK ? s : passed(w, real.fmi3SerializeFMUState(w->inner, state, bytes, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte bytes[], size_t size, fmi3FMUState *state) {
    instance *w = (instance *)c;
    fmi3Status s = usable(w, "fmi3DeserializeFMUState");
    if (s == fmi3OK && (!bytes || !state)) return REFUSE(w, "fmi3DeserializeFMUState: no bytes or no place given");
    if (s != fmi3OK) return s;
    *state = NULL;
    return state_made(w, real.fmi3DeserializeFMUState(w->inner, bytes, size, state), state, real.fmi3FreeFMUState);
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    instance *w = (instance *)c;
    fmi3Status s = usable(w, "fmi3DoStep");
    if (s == fmi3OK && (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime))
        return REFUSE(w, "fmi3DoStep: the host passed NULL for an output argument");
    if (s != fmi3OK) return s;
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = currentCommunicationPoint;
    s = step_checked(w, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    return s != fmi3OK ? s : stepped(w, real.fmi3DoStep(w->inner, currentCommunicationPoint, communicationStepSize,
                                                         noSetFMUStatePriorToCurrentPoint, eventHandlingNeeded,
                                                         terminateSimulation, earlyReturn, lastSuccessfulTime));
}

/* ---- what these FMUs do not provide: refused with a log line -------------------------- */

#define NOT_PROVIDED(call, why, ...)                                                               \
    fmi3Status call(fmi3Instance c, __VA_ARGS__) {                                                 \
        instance *w = (instance *)c;                                                               \
        fmi3Status s = usable(w, #call);                                                           \
        return s != fmi3OK ? s : REFUSE(w, #call " is not provided (" why ")");                    \
    }
#define NOT_PROVIDED0(call, why)                                                                   \
    fmi3Status call(fmi3Instance c) {                                                              \
        instance *w = (instance *)c;                                                               \
        fmi3Status s = usable(w, #call);                                                           \
        return s != fmi3OK ? s : REFUSE(w, #call " is not provided (" why ")");                    \
    }

NOT_PROVIDED0(fmi3EnterEventMode, "hasEventMode is false")
NOT_PROVIDED0(fmi3EnterStepMode, "hasEventMode is false: the FMU is in step mode after initialization")
NOT_PROVIDED0(fmi3EnterConfigurationMode, "the FMU has no structural parameters")
NOT_PROVIDED0(fmi3ExitConfigurationMode, "the FMU has no structural parameters")
NOT_PROVIDED0(fmi3EvaluateDiscreteStates, "a co-simulation FMU without event mode")
NOT_PROVIDED0(fmi3EnterContinuousTimeMode, "a co-simulation FMU")
NOT_PROVIDED(fmi3GetNumberOfVariableDependencies, "providesPerElementDependencies is false",
             fmi3ValueReference valueReference, size_t *nDependencies)
NOT_PROVIDED(fmi3GetVariableDependencies, "providesPerElementDependencies is false", fmi3ValueReference dependent,
             size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
             size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[], size_t nDependencies)
NOT_PROVIDED(fmi3GetDirectionalDerivative, "providesDirectionalDerivatives is false",
             const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
             const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
NOT_PROVIDED(fmi3GetAdjointDerivative, "providesAdjointDerivatives is false", const fmi3ValueReference unknowns[],
             size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
             size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
NOT_PROVIDED(fmi3GetOutputDerivatives, "maxOutputDerivativeOrder is 0", const fmi3ValueReference vr[], size_t nvr,
             const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)
NOT_PROVIDED(fmi3GetIntervalDecimal, "the FMU has no clocks", const fmi3ValueReference vr[], size_t nvr,
             fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
NOT_PROVIDED(fmi3GetIntervalFraction, "the FMU has no clocks", const fmi3ValueReference vr[], size_t nvr,
             fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
NOT_PROVIDED(fmi3GetShiftDecimal, "the FMU has no clocks", const fmi3ValueReference vr[], size_t nvr,
             fmi3Float64 shifts[])
NOT_PROVIDED(fmi3GetShiftFraction, "the FMU has no clocks", const fmi3ValueReference vr[], size_t nvr,
             fmi3UInt64 counters[], fmi3UInt64 resolutions[])
NOT_PROVIDED(fmi3SetIntervalDecimal, "the FMU has no clocks", const fmi3ValueReference vr[], size_t nvr,
             const fmi3Float64 intervals[])
NOT_PROVIDED(fmi3SetIntervalFraction, "the FMU has no clocks", const fmi3ValueReference vr[], size_t nvr,
             const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
NOT_PROVIDED(fmi3SetShiftDecimal, "the FMU has no clocks", const fmi3ValueReference vr[], size_t nvr,
             const fmi3Float64 shifts[])
NOT_PROVIDED(fmi3SetShiftFraction, "the FMU has no clocks", const fmi3ValueReference vr[], size_t nvr,
             const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
NOT_PROVIDED(fmi3UpdateDiscreteStates, "a co-simulation FMU without event mode", fmi3Boolean *discreteStatesNeedUpdate,
             fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
             fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
             fmi3Float64 *nextEventTime)
NOT_PROVIDED(fmi3CompletedIntegratorStep, "a co-simulation FMU", fmi3Boolean noSetFMUStatePriorToCurrentPoint,
             fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
NOT_PROVIDED(fmi3SetTime, "a co-simulation FMU", fmi3Float64 time)
NOT_PROVIDED(fmi3SetContinuousStates, "a co-simulation FMU", const fmi3Float64 continuousStates[],
             size_t nContinuousStates)
NOT_PROVIDED(fmi3GetContinuousStateDerivatives, "a co-simulation FMU", fmi3Float64 derivatives[],
             size_t nContinuousStates)
NOT_PROVIDED(fmi3GetEventIndicators, "a co-simulation FMU", fmi3Float64 eventIndicators[], size_t nEventIndicators)
NOT_PROVIDED(fmi3GetContinuousStates, "a co-simulation FMU", fmi3Float64 continuousStates[], size_t nContinuousStates)
NOT_PROVIDED(fmi3GetNominalsOfContinuousStates, "a co-simulation FMU", fmi3Float64 nominals[],
             size_t nContinuousStates)
NOT_PROVIDED(fmi3GetNumberOfEventIndicators, "a co-simulation FMU", size_t *nEventIndicators)
NOT_PROVIDED(fmi3GetNumberOfContinuousStates, "a co-simulation FMU", size_t *nContinuousStates)
NOT_PROVIDED(fmi3ActivateModelPartition, "a co-simulation FMU", fmi3ValueReference clockReference,
             fmi3Float64 activationTime)

/* ---- for wmr-cosim's own master, not part of FMI --------------------------------------- */

/* fmi3SetFloat64, fmi3GetFloat64 and fmi3DoStep with the argument lists of fmi2SetReal, fmi2GetReal
 * and fmi2DoStep (every variable a scalar; the step's output flags discarded, as a master that
 * drives no events and takes no early return may): the master's compiled stepping loop
 * (orchestrator/compiled_loop.c) calls an element through these three shapes.  A host that does
 * not know them never sees them. */
#define WMR_EXPORT __attribute__((visibility("default")))

WMR_EXPORT fmi3Status wmr_set_float64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                      const fmi3Float64 values[]) {
    return fmi3SetFloat64(c, vr, nvr, values, nvr);
}

WMR_EXPORT fmi3Status wmr_get_float64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                      fmi3Float64 values[]) {
    return fmi3GetFloat64(c, vr, nvr, values, nvr);
}

WMR_EXPORT fmi3Status wmr_do_step(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, int noSetFMUStatePriorToCurrentPoint) {
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    return fmi3DoStep(c, t, h, noSetFMUStatePriorToCurrentPoint != 0, &event, &terminate, &early, &last);
}
