/*
 * A crafted plant for the study's error tests (harness/tests/study.rs): it has the variables of
 * the Quadcopter FMU that the study couples and sets, holds its initial state as its outputs
 * (a vehicle that never moves), and fails on purpose: its `fail_step`-th fmi2DoStep returns
 * fmi2Error (0: never).
 *
 * Variables (value references per type):
 *   Real    0..11  x y z vx vy vz phi theta psi p q r     outputs, discrete, calculated
 *   Real    12..23 x0 .. r0                                parameters, fixed, start 0 (z0 5)
 *   Real    24..27 T tau_phi tau_theta tau_psi             inputs, continuous
 *   Integer 0      wind_model                              parameter, Enumeration (ignored)
 *   Integer 1      fail_step                               parameter, fixed, start 0
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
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
#define GUID "{crafted-plant-1}"
#define N_STATE 12

typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackFreeMemory release;
    fmi2ComponentEnvironment env;
    char name[64];
    int failed;
    double state[N_STATE], initial[N_STATE], input[4], time;
    int wind_model, fail_step, steps;
} Comp;

static void log_msg(Comp *c, fmi2Status s, const char *cat, const char *msg) {
    c->logger(c->env, c->name, s, cat, "%s", msg);
}

#define CHECK(c)                                                               \
    do {                                                                       \
        if ((c) == NULL) return fmi2Error;                                     \
        if ((c)->failed) {                                                     \
            log_msg((c), fmi2Error, "logStatusError", "illegal call after a failure"); \
            return fmi2Error;                                                  \
        }                                                                      \
    } while (0)

static void defaults(Comp *c) {
    memset(c->initial, 0, sizeof c->initial);
    c->initial[2] = 5.0;
    memset(c->input, 0, sizeof c->input);
    c->wind_model = 1;
    c->fail_step = 0;
    c->steps = 0;
    c->failed = 0;
    c->time = 0.0;
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }
EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                                      const fmi2String cats[]) {
    (void)on; (void)n; (void)cats;
    return c ? fmi2OK : fmi2Error;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                     fmi2String resources, const fmi2CallbackFunctions *f,
                                     fmi2Boolean visible, fmi2Boolean logging) {
    (void)resources; (void)visible; (void)logging;
    if (f == NULL || f->logger == NULL || f->allocateMemory == NULL || f->freeMemory == NULL)
        return NULL;
    if (name == NULL || name[0] == '\0' || type != fmi2CoSimulation || guid == NULL ||
        strcmp(guid, GUID) != 0)
        return NULL;
    Comp *c = (Comp *)f->allocateMemory(1, sizeof(Comp));
    if (c == NULL) return NULL;
    c->logger = f->logger;
    c->release = f->freeMemory;
    c->env = f->componentEnvironment;
    strncpy(c->name, name, sizeof c->name - 1);
    defaults(c);
    return c;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
    if (c) ((Comp *)c)->release(c);
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component cc, fmi2Boolean tol_def, fmi2Real tol,
                                      fmi2Real start, fmi2Boolean stop_def, fmi2Real stop) {
    Comp *c = (Comp *)cc;
    (void)tol_def; (void)tol; (void)stop_def; (void)stop;
    CHECK(c);
    c->time = start;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component cc) {
    Comp *c = (Comp *)cc;
    CHECK(c);
    return fmi2OK;
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component cc) {
    Comp *c = (Comp *)cc;
    CHECK(c);
    memcpy(c->state, c->initial, sizeof c->state);
    return fmi2OK;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component cc) {
    Comp *c = (Comp *)cc;
    CHECK(c);
    return fmi2OK;
}

EXPORT fmi2Status fmi2Reset(fmi2Component cc) {
    Comp *c = (Comp *)cc;
    if (c == NULL) return fmi2Error;
    defaults(c);
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component cc, const fmi2ValueReference vr[], size_t n,
                              fmi2Real v[]) {
    Comp *c = (Comp *)cc;
    CHECK(c);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] < 12) v[i] = c->state[vr[i]];
        else if (vr[i] < 24) v[i] = c->initial[vr[i] - 12];
        else if (vr[i] < 28) v[i] = c->input[vr[i] - 24];
        else return fmi2Error;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component cc, const fmi2ValueReference vr[], size_t n,
                                 fmi2Integer v[]) {
    Comp *c = (Comp *)cc;
    CHECK(c);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = c->wind_model;
        else if (vr[i] == 1) v[i] = c->fail_step;
        else return fmi2Error;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 fmi2Boolean v[]) {
    (void)vr; (void)v;
    return (c && n == 0) ? fmi2OK : fmi2Error;
}

EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                fmi2String v[]) {
    (void)vr; (void)v;
    return (c && n == 0) ? fmi2OK : fmi2Error;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component cc, const fmi2ValueReference vr[], size_t n,
                              const fmi2Real v[]) {
    Comp *c = (Comp *)cc;
    CHECK(c);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= 12 && vr[i] < 24) c->initial[vr[i] - 12] = v[i];
        else if (vr[i] >= 24 && vr[i] < 28) c->input[vr[i] - 24] = v[i];
        else {
            log_msg(c, fmi2Error, "logStatusError", "that Real variable cannot be set");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component cc, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Integer v[]) {
    Comp *c = (Comp *)cc;
    CHECK(c);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) c->wind_model = v[i];
        else if (vr[i] == 1) c->fail_step = v[i];
        else return fmi2Error;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Boolean v[]) {
    (void)vr; (void)v;
    return (c && n == 0) ? fmi2OK : fmi2Error;
}

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                const fmi2String v[]) {
    (void)vr; (void)v;
    return (c && n == 0) ? fmi2OK : fmi2Error;
}

#define UNSUPPORTED(c, what)                                                    \
    do {                                                                        \
        if ((c) != NULL) log_msg((Comp *)(c), fmi2Error, "logStatusError", what " is not supported"); \
        return fmi2Error;                                                       \
    } while (0)

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; UNSUPPORTED(c, "fmi2GetFMUstate"); }
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; UNSUPPORTED(c, "fmi2SetFMUstate"); }
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; UNSUPPORTED(c, "fmi2FreeFMUstate"); }
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s; (void)n; UNSUPPORTED(c, "fmi2SerializedFMUstateSize");
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s; (void)b; (void)n; UNSUPPORTED(c, "fmi2SerializeFMUstate");
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                          fmi2FMUstate *s) {
    (void)b; (void)n; (void)s; UNSUPPORTED(c, "fmi2DeSerializeFMUstate");
}
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                               size_t nu, const fmi2ValueReference z[], size_t nz,
                                               const fmi2Real dz[], fmi2Real du[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dz; (void)du;
    UNSUPPORTED(c, "fmi2GetDirectionalDerivative");
}
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                              size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v; UNSUPPORTED(c, "fmi2SetRealInputDerivatives");
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                               size_t n, const fmi2Integer o[], fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v; UNSUPPORTED(c, "fmi2GetRealOutputDerivatives");
}

EXPORT fmi2Status fmi2DoStep(fmi2Component cc, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Comp *c = (Comp *)cc;
    (void)no_prior;
    CHECK(c);
    c->steps++;
    if (c->fail_step > 0 && c->steps == c->fail_step) {
        char msg[128];
        snprintf(msg, sizeof msg, "deliberate failure of step %d at t = %g s", c->steps, t);
        log_msg(c, fmi2Error, "logStatusError", msg);
        c->failed = 1;
        return fmi2Error;
    }
    c->time = t + h;
    return fmi2OK;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { UNSUPPORTED(c, "fmi2CancelStep"); }
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)k; (void)v; UNSUPPORTED(c, "fmi2GetStatus");
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    (void)k; (void)v; UNSUPPORTED(c, "fmi2GetRealStatus");
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)k; (void)v; UNSUPPORTED(c, "fmi2GetIntegerStatus");
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)k; (void)v; UNSUPPORTED(c, "fmi2GetBooleanStatus");
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)k; (void)v; UNSUPPORTED(c, "fmi2GetStringStatus");
}
