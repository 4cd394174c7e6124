/*
 * A minimal but correct FMI 2.0 co-simulation FMU for the loader tests (harness/tests/loader.rs):
 * Dahlquist's test equation with an input, x' = -k x + u, integrated by explicit Euler over each
 * communication step.
 *
 * Variables (value references per type):
 *   Real    0 x                 output, continuous, exact, start 1
 *   Real    1 k                 parameter, fixed, start 1
 *   Real    2 u                 input, continuous, start 0
 *   Integer 0 steps             output, discrete, exact, start 0
 *   Boolean 0 positive          output, discrete, exact, start true  (x > 0)
 *   String  0 resourceLocation  calculatedParameter, fixed: the URI given to fmi2Instantiate
 *   String  1 label             parameter, fixed, start "dahlquist"
 *
 * Build variants (the tests pass -D flags):
 *   GUID="..."                 the GUID fmi2Instantiate checks (default "{dahlquist-1}")
 *   FAIL_AT=0.5                fmi2DoStep logs why and returns fmi2Error at t >= FAIL_AT
 *   OMIT_DO_STEP               fmi2DoStep is not defined (the missing-symbol test)
 *   FMI_VERSION_STRING="3.0"   what fmi2GetVersion returns (default "2.0")
 *
 * Every message goes through the variadic logger with a format and arguments, so the harness's
 * formatting shim is exercised ("%s %d" in fmi2DoStep, a long message in fmi2Terminate).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
#define fmi2True 1
#define fmi2False 0

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum {
    fmi2DoStepStatus,
    fmi2PendingStatus,
    fmi2LastSuccessfulTime,
    fmi2Terminated
} fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))

#ifndef GUID
#define GUID "{dahlquist-1}"
#endif
#ifndef FMI_VERSION_STRING
#define FMI_VERSION_STRING "2.0"
#endif

#define X_START 1.0
#define K_START 1.0
#define U_START 0.0
#define LABEL_START "dahlquist"
#define LONG_LEN 3000

typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocate;
    fmi2CallbackFreeMemory release;
    fmi2ComponentEnvironment env;
    char *name;
    char *uri;
    char *label;
    int logging_on;
    int initialized;
    double x, k, u, time, stop;
    int stop_defined;
    int steps;
    int terminated;
} Comp;

/* The part of Comp an FMU state saves. */
#define STATE_VERSION 1
typedef struct {
    double x, k, u, time;
    int steps;
    int terminated;
} State;

#define LOG(c, status, category, ...) \
    (c)->logger((c)->env, (c)->name, (status), (category), __VA_ARGS__)

static char *copy_string(Comp *c, const char *s) {
    size_t n = strlen(s) + 1;
    char *p = (char *)c->allocate(n, 1);
    if (p != NULL) memcpy(p, s, n);
    return p;
}

static void set_start_values(Comp *c) {
    c->x = X_START;
    c->k = K_START;
    c->u = U_START;
    c->time = 0.0;
    c->stop = 0.0;
    c->stop_defined = 0;
    c->steps = 0;
    c->terminated = 0;
    c->initialized = 0;
}

static fmi2Status unsupported(fmi2Component comp, const char *what) {
    Comp *c = (Comp *)comp;
    if (c == NULL) return fmi2Error;
    LOG(c, fmi2Error, "logStatusError", "%s is not supported by this FMU", what);
    return fmi2Error;
}

static int bad_arrays(Comp *c, const char *call, const void *vr, size_t nvr, const void *value) {
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        LOG(c, fmi2Error, "logStatusError", "%s: NULL array with nvr = %d", call, (int)nvr);
        return 1;
    }
    return 0;
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return FMI_VERSION_STRING; }

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t n,
                                      const fmi2String categories[]) {
    Comp *c = (Comp *)comp;
    (void)n;
    (void)categories;
    if (c == NULL) return fmi2Error;
    c->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                                     fmi2String resourceLocation,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean loggingOn) {
    Comp *c;
    (void)visible;
    if (functions == NULL || functions->logger == NULL || functions->allocateMemory == NULL ||
        functions->freeMemory == NULL)
        return NULL;
    if (instanceName == NULL || instanceName[0] == '\0') {
        functions->logger(functions->componentEnvironment, "?", fmi2Error, "logStatusError",
                          "%s", "empty instance name");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError", "fmuType %d is not co-simulation", (int)fmuType);
        return NULL;
    }
    if (guid == NULL || strcmp(guid, GUID) != 0) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError", "wrong GUID %s, expected %s",
                          guid ? guid : "(NULL)", GUID);
        return NULL;
    }
    c = (Comp *)functions->allocateMemory(1, sizeof(Comp));
    if (c == NULL) return NULL;
    c->logger = functions->logger;
    c->allocate = functions->allocateMemory;
    c->release = functions->freeMemory;
    c->env = functions->componentEnvironment;
    c->name = copy_string(c, instanceName);
    c->uri = copy_string(c, resourceLocation ? resourceLocation : "");
    c->label = copy_string(c, LABEL_START);
    c->logging_on = loggingOn != fmi2False;
    set_start_values(c);
    if (c->logging_on) LOG(c, fmi2OK, "logEvents", "%s %d", "instantiated, GUID length", (int)strlen(guid));
    return c;
}

EXPORT void fmi2FreeInstance(fmi2Component comp) {
    Comp *c = (Comp *)comp;
    if (c == NULL) return;
    c->release(c->name);
    c->release(c->uri);
    c->release(c->label);
    c->release(c);
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined,
                                      fmi2Real tolerance, fmi2Real startTime,
                                      fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Comp *c = (Comp *)comp;
    (void)toleranceDefined;
    (void)tolerance;
    if (c == NULL) return fmi2Error;
    if (stopTimeDefined && stopTime < startTime) {
        LOG(c, fmi2Error, "logStatusError", "stop time %g before start time %g", stopTime,
            startTime);
        return fmi2Error;
    }
    c->time = startTime;
    c->stop_defined = stopTimeDefined != fmi2False;
    c->stop = stopTime;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    return comp == NULL ? fmi2Error : fmi2OK;
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    Comp *c = (Comp *)comp;
    if (c == NULL) return fmi2Error;
    c->initialized = 1;
    return fmi2OK;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component comp) {
    Comp *c = (Comp *)comp;
    char big[LONG_LEN + 1];
    if (c == NULL) return fmi2Error;
    /* A message longer than any fixed buffer, with a NULL category. */
    memset(big, 'x', LONG_LEN);
    big[LONG_LEN] = '\0';
    LOG(c, fmi2OK, NULL, "%s|%d", big, LONG_LEN);
    return fmi2OK;
}

EXPORT fmi2Status fmi2Reset(fmi2Component comp) {
    Comp *c = (Comp *)comp;
    if (c == NULL) return fmi2Error;
    set_start_values(c);
    c->release(c->label);
    c->label = copy_string(c, LABEL_START);
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                              fmi2Real value[]) {
    Comp *c = (Comp *)comp;
    size_t i;
    if (c == NULL) return fmi2Error;
    if (bad_arrays(c, "fmi2GetReal", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case 0: value[i] = c->x; break;
        case 1: value[i] = c->k; break;
        case 2: value[i] = c->u; break;
        default:
            LOG(c, fmi2Error, "logStatusError", "fmi2GetReal: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                              const fmi2Real value[]) {
    Comp *c = (Comp *)comp;
    size_t i;
    if (c == NULL) return fmi2Error;
    if (bad_arrays(c, "fmi2SetReal", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case 1:
            if (c->initialized) {
                LOG(c, fmi2Error, "logStatusError", "%s", "variable k is fixed after initialization");
                return fmi2Error;
            }
            c->k = value[i];
            break;
        case 2: c->u = value[i]; break;
        case 0:
            LOG(c, fmi2Error, "logStatusError", "%s", "variable x is an output and cannot be set");
            return fmi2Error;
        default:
            LOG(c, fmi2Error, "logStatusError", "fmi2SetReal: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                 fmi2Integer value[]) {
    Comp *c = (Comp *)comp;
    size_t i;
    if (c == NULL) return fmi2Error;
    if (bad_arrays(c, "fmi2GetInteger", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] != 0) {
            LOG(c, fmi2Error, "logStatusError", "fmi2GetInteger: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
        value[i] = c->steps;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                 const fmi2Integer value[]) {
    (void)vr;
    (void)nvr;
    (void)value;
    return unsupported(comp, "fmi2SetInteger (steps is an output)");
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                 fmi2Boolean value[]) {
    Comp *c = (Comp *)comp;
    size_t i;
    if (c == NULL) return fmi2Error;
    if (bad_arrays(c, "fmi2GetBoolean", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] != 0) {
            LOG(c, fmi2Error, "logStatusError", "fmi2GetBoolean: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
        value[i] = c->x > 0.0 ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                 const fmi2Boolean value[]) {
    (void)vr;
    (void)nvr;
    (void)value;
    return unsupported(comp, "fmi2SetBoolean (positive is an output)");
}

EXPORT fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                fmi2String value[]) {
    Comp *c = (Comp *)comp;
    size_t i;
    if (c == NULL) return fmi2Error;
    if (bad_arrays(c, "fmi2GetString", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case 0: value[i] = c->uri; break;
        case 1: value[i] = c->label; break;
        default:
            LOG(c, fmi2Error, "logStatusError", "fmi2GetString: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                const fmi2String value[]) {
    Comp *c = (Comp *)comp;
    size_t i;
    if (c == NULL) return fmi2Error;
    if (bad_arrays(c, "fmi2SetString", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] != 1 || value[i] == NULL) {
            LOG(c, fmi2Error, "logStatusError", "fmi2SetString: cannot set value reference %u",
                vr[i]);
            return fmi2Error;
        }
        c->release(c->label);
        c->label = copy_string(c, value[i]);
    }
    return fmi2OK;
}

static void save(const Comp *c, State *s) {
    s->x = c->x;
    s->k = c->k;
    s->u = c->u;
    s->time = c->time;
    s->steps = c->steps;
    s->terminated = c->terminated;
}

static void restore(Comp *c, const State *s) {
    c->x = s->x;
    c->k = s->k;
    c->u = s->u;
    c->time = s->time;
    c->steps = s->steps;
    c->terminated = s->terminated;
}

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    Comp *c = (Comp *)comp;
    if (c == NULL || state == NULL) return fmi2Error;
    if (*state == NULL) *state = c->allocate(1, sizeof(State));
    if (*state == NULL) return fmi2Error;
    save(c, (State *)*state);
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    Comp *c = (Comp *)comp;
    if (c == NULL || state == NULL) return fmi2Error;
    restore(c, (const State *)state);
    return fmi2OK;
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    Comp *c = (Comp *)comp;
    if (c == NULL || state == NULL) return fmi2Error;
    c->release(*state);
    *state = NULL;
    return fmi2OK;
}

/* Serialized: one version byte, then the State fields. */
#define SERIALIZED_SIZE (1 + sizeof(State))

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state,
                                             size_t *size) {
    if (comp == NULL || state == NULL || size == NULL) return fmi2Error;
    *size = SERIALIZED_SIZE;
    return fmi2OK;
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[],
                                        size_t size) {
    Comp *c = (Comp *)comp;
    if (c == NULL || state == NULL || bytes == NULL) return fmi2Error;
    if (size != SERIALIZED_SIZE) {
        LOG(c, fmi2Error, "logStatusError", "serialize: buffer of %d bytes, need %d", (int)size,
            (int)SERIALIZED_SIZE);
        return fmi2Error;
    }
    bytes[0] = STATE_VERSION;
    memcpy(bytes + 1, state, sizeof(State));
    return fmi2OK;
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size,
                                          fmi2FMUstate *state) {
    Comp *c = (Comp *)comp;
    if (c == NULL || bytes == NULL || state == NULL) return fmi2Error;
    if (size != SERIALIZED_SIZE || bytes[0] != STATE_VERSION) {
        LOG(c, fmi2Error, "logStatusError", "deserialize: %d bytes of version %d, expected %d of version %d",
            (int)size, size > 0 ? (int)bytes[0] : -1, (int)SERIALIZED_SIZE, STATE_VERSION);
        return fmi2Error;
    }
    if (*state == NULL) *state = c->allocate(1, sizeof(State));
    if (*state == NULL) return fmi2Error;
    memcpy(*state, bytes + 1, sizeof(State));
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp,
                                               const fmi2ValueReference unknown[], size_t nu,
                                               const fmi2ValueReference known[], size_t nk,
                                               const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)unknown;
    (void)nu;
    (void)known;
    (void)nk;
    (void)dvKnown;
    (void)dvUnknown;
    return unsupported(comp, "fmi2GetDirectionalDerivative");
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                              size_t nvr, const fmi2Integer order[],
                                              const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(comp, "fmi2SetRealInputDerivatives");
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                               size_t nvr, const fmi2Integer order[],
                                               fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(comp, "fmi2GetRealOutputDerivatives");
}

#ifndef OMIT_DO_STEP
EXPORT fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h,
                             fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Comp *c = (Comp *)comp;
    double end;
    int discard = 0;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (c == NULL) return fmi2Error;
#ifdef FAIL_AT
    if (t >= FAIL_AT) {
        LOG(c, fmi2Error, "logStatusError", "deliberate failure at t = %g", t);
        return fmi2Error;
    }
#endif
    if (!(h > 0.0)) {
        LOG(c, fmi2Error, "logStatusError", "communication step size %g is not positive", h);
        return fmi2Error;
    }
    if (fabs(t - c->time) > 1e-9 * fmax(1.0, fabs(t))) {
        LOG(c, fmi2Error, "logStatusError", "communication point %g is not the FMU time %g", t,
            c->time);
        return fmi2Error;
    }
    end = t + h;
    if (c->stop_defined && end > c->stop) {
        end = c->stop; /* never step past the stop time: stop there and report a discard */
        discard = 1;
    }
    c->x += (end - t) * (-c->k * c->x + c->u);
    c->time = end;
    c->steps++;
    if (c->logging_on) LOG(c, fmi2OK, "logStatusOK", "%s %d", "steps done:", c->steps);
    if (discard) {
        c->terminated = 1;
        LOG(c, fmi2Discard, "logStatusDiscard", "stopped at the stop time %g", end);
        return fmi2Discard;
    }
    return fmi2OK;
}
#endif

EXPORT fmi2Status fmi2CancelStep(fmi2Component comp) {
    Comp *c = (Comp *)comp;
    /* A NULL message and NULL strings: the harness's logger must survive them. */
    if (c != NULL) c->logger(c->env, NULL, fmi2Warning, NULL, NULL);
    return unsupported(comp, "fmi2CancelStep");
}

EXPORT fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    return unsupported(comp, "fmi2GetStatus");
}

EXPORT fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    Comp *c = (Comp *)comp;
    if (c == NULL || value == NULL) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return unsupported(comp, "fmi2GetRealStatus of this kind");
    *value = c->time;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s,
                                       fmi2Integer *value) {
    (void)s;
    (void)value;
    return unsupported(comp, "fmi2GetIntegerStatus");
}

EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s,
                                       fmi2Boolean *value) {
    Comp *c = (Comp *)comp;
    if (c == NULL || value == NULL) return fmi2Error;
    if (s != fmi2Terminated) return unsupported(comp, "fmi2GetBooleanStatus of this kind");
    *value = c->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s,
                                      fmi2String *value) {
    (void)s;
    (void)value;
    return unsupported(comp, "fmi2GetStringStatus");
}
