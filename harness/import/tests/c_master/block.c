/*
 * A tiny FMI 2.0 co-simulation FMU for the master and CLI tests (harness/tests/master.rs,
 * harness/tests/cli.rs): a gain or an accumulator whose rows are exactly predictable, with
 * parameters that make it refuse a step size or fail on purpose mid-run.
 *
 * Variables (value references per type):
 *   Real    0 u              input, continuous, start 1
 *   Real    1 y              output, discrete, calculated
 *   Real    2 k              parameter, fixed, start 2
 *   Real    3 y0             parameter, fixed, start 0
 *   Real    4 fail_at        parameter, fixed, start -1 (never): fmi2DoStep(t >= fail_at) fails
 *   Real    5 required_step  parameter, fixed, start 0 (any): fmi2DoStep refuses any other h
 *   Real    6 clock          output, discrete, calculated: the FMU's time
 *   Integer 0 mode           parameter, fixed, Enumeration BlockMode (1 gain, 2 accumulate)
 *   Integer 1 steps          output, discrete, calculated: steps done
 *   Integer 2 fail_status    parameter, fixed, start 3: what a failing step returns
 *                            (2 fmi2Discard with fmi2Terminated, 3 fmi2Error, 4 fmi2Fatal)
 *   Integer 3 n_in           input, discrete, start 0
 *   Boolean 0 positive       output, discrete, calculated: y > 0
 *   String  0 label          parameter, fixed, start "block"
 *
 * Semantics (direct feedthrough evaluated at the step, like a sampled block):
 *   after fmi2ExitInitializationMode: gain y = k u, accumulate y = y0;
 *   fmi2DoStep(t, h): gain y = k u, accumulate y = y + u (u as set before the step).
 *
 * Build variant: -DOMIT_GET_REAL_STATUS leaves fmi2GetRealStatus undefined (missing symbol).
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
#define GUID "{block-1}"

typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackFreeMemory release;
    fmi2ComponentEnvironment env;
    char name[64];
    char label[64];
    int failed; /* after fmi2Error / fmi2Fatal: every call but free is refused */
    double u, y, k, y0, fail_at, required_step, time;
    int mode, steps, fail_status, n_in, terminated;
    double last_successful;
} Comp;

static void logf_(Comp *c, fmi2Status s, const char *cat, const char *fmt, double a, double b) {
    char msg[256];
    snprintf(msg, sizeof msg, fmt, a, b);
    c->logger(c->env, c->name, s, cat, "%s", msg);
}

#define CHECK(c)                                                                 \
    do {                                                                         \
        if ((c) == NULL) return fmi2Error;                                       \
        if ((c)->failed) {                                                       \
            logf_((c), fmi2Error, "logStatusError", "illegal call after a failure", 0, 0); \
            return fmi2Error;                                                    \
        }                                                                        \
    } while (0)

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
        strcmp(guid, GUID) != 0) {
        f->logger(f->componentEnvironment, name ? name : "", fmi2Error, "logStatusError", "%s",
                  "bad instance name, type or GUID");
        return NULL;
    }
    Comp *c = (Comp *)f->allocateMemory(1, sizeof(Comp));
    if (c == NULL) return NULL;
    c->logger = f->logger;
    c->release = f->freeMemory;
    c->env = f->componentEnvironment;
    strncpy(c->name, name, sizeof c->name - 1);
    strcpy(c->label, "block");
    c->u = 1.0;
    c->k = 2.0;
    c->fail_at = -1.0;
    c->mode = 1;
    c->fail_status = 3;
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

static void evaluate_initial(Comp *c) {
    c->y = c->mode == 1 ? c->k * c->u : c->y0;
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component cc) {
    Comp *c = (Comp *)cc;
    CHECK(c);
    if (c->mode != 1 && c->mode != 2) {
        logf_(c, fmi2Error, "logStatusError", "mode %g is not 1 (gain) or 2 (accumulate)", c->mode, 0);
        return fmi2Error;
    }
    evaluate_initial(c);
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
    c->failed = 0;
    c->u = 1.0; c->k = 2.0; c->y0 = 0.0; c->fail_at = -1.0; c->required_step = 0.0;
    c->mode = 1; c->fail_status = 3; c->n_in = 0; c->steps = 0; c->terminated = 0;
    c->time = 0.0;
    strcpy(c->label, "block");
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component cc, const fmi2ValueReference vr[], size_t n,
                              fmi2Real v[]) {
    Comp *c = (Comp *)cc;
    CHECK(c);
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: v[i] = c->u; break;
        case 1: v[i] = c->y; break;
        case 2: v[i] = c->k; break;
        case 3: v[i] = c->y0; break;
        case 4: v[i] = c->fail_at; break;
        case 5: v[i] = c->required_step; break;
        case 6: v[i] = c->time; break;
        default:
            logf_(c, fmi2Error, "logStatusError", "unknown Real value reference %g", vr[i], 0);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component cc, const fmi2ValueReference vr[], size_t n,
                                 fmi2Integer v[]) {
    Comp *c = (Comp *)cc;
    CHECK(c);
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: v[i] = c->mode; break;
        case 1: v[i] = c->steps; break;
        case 2: v[i] = c->fail_status; break;
        case 3: v[i] = c->n_in; break;
        default:
            logf_(c, fmi2Error, "logStatusError", "unknown Integer value reference %g", vr[i], 0);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component cc, const fmi2ValueReference vr[], size_t n,
                                 fmi2Boolean v[]) {
    Comp *c = (Comp *)cc;
    CHECK(c);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0) return fmi2Error;
        v[i] = c->y > 0.0;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetString(fmi2Component cc, const fmi2ValueReference vr[], size_t n,
                                fmi2String v[]) {
    Comp *c = (Comp *)cc;
    CHECK(c);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0) return fmi2Error;
        v[i] = c->label;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component cc, const fmi2ValueReference vr[], size_t n,
                              const fmi2Real v[]) {
    Comp *c = (Comp *)cc;
    CHECK(c);
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: c->u = v[i]; break;
        case 2: c->k = v[i]; break;
        case 3: c->y0 = v[i]; break;
        case 4: c->fail_at = v[i]; break;
        case 5: c->required_step = v[i]; break;
        default:
            logf_(c, fmi2Error, "logStatusError", "Real value reference %g cannot be set", vr[i], 0);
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
        switch (vr[i]) {
        case 0: c->mode = v[i]; break;
        case 2: c->fail_status = v[i]; break;
        case 3: c->n_in = v[i]; break;
        default:
            logf_(c, fmi2Error, "logStatusError", "Integer value reference %g cannot be set", vr[i], 0);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetBoolean(fmi2Component cc, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Boolean v[]) {
    Comp *c = (Comp *)cc;
    (void)vr; (void)v;
    CHECK(c);
    if (n > 0) {
        logf_(c, fmi2Error, "logStatusError", "no Boolean variable can be set", 0, 0);
        return fmi2Error;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetString(fmi2Component cc, const fmi2ValueReference vr[], size_t n,
                                const fmi2String v[]) {
    Comp *c = (Comp *)cc;
    CHECK(c);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0 || v[i] == NULL) return fmi2Error;
        strncpy(c->label, v[i], sizeof c->label - 1);
        c->label[sizeof c->label - 1] = '\0';
    }
    return fmi2OK;
}

#define UNSUPPORTED(c, what)                                                        \
    do {                                                                            \
        if ((c) != NULL)                                                            \
            logf_((Comp *)(c), fmi2Error, "logStatusError", what " is not supported", 0, 0); \
        return fmi2Error;                                                           \
    } while (0)

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s; UNSUPPORTED(c, "fmi2GetFMUstate");
}
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s; UNSUPPORTED(c, "fmi2SetFMUstate");
}
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s; UNSUPPORTED(c, "fmi2FreeFMUstate");
}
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
    if (c->required_step > 0.0 && fabs(h - c->required_step) > 1e-12 * c->required_step) {
        logf_(c, fmi2Error, "logStatusError",
              "communication step size %g s is not this FMU's fixed step %g s", h,
              c->required_step);
        return fmi2Error;
    }
    if (c->fail_at >= 0.0 && t >= c->fail_at - 1e-12) {
        if (c->fail_status == fmi2Discard) {
            c->terminated = 1;
            c->last_successful = t;
            logf_(c, fmi2Discard, "logStatusDiscard", "deliberate stop at t = %g s", t, 0);
            return fmi2Discard;
        }
        logf_(c, (fmi2Status)c->fail_status, "logStatusError", "deliberate failure at t = %g s",
              t, 0);
        c->failed = 1;
        return (fmi2Status)c->fail_status;
    }
    if (c->mode == 1)
        c->y = c->k * c->u;
    else
        c->y = c->y + c->u;
    c->time = t + h;
    c->last_successful = c->time;
    c->steps++;
    return fmi2OK;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { UNSUPPORTED(c, "fmi2CancelStep"); }

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)k; (void)v; UNSUPPORTED(c, "fmi2GetStatus");
}

#ifndef OMIT_GET_REAL_STATUS
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component cc, const fmi2StatusKind k, fmi2Real *v) {
    Comp *c = (Comp *)cc;
    if (c == NULL || v == NULL || k != fmi2LastSuccessfulTime) return fmi2Error;
    *v = c->last_successful;
    return fmi2OK;
}
#endif

EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)k; (void)v; UNSUPPORTED(c, "fmi2GetIntegerStatus");
}

EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component cc, const fmi2StatusKind k, fmi2Boolean *v) {
    Comp *c = (Comp *)cc;
    if (c == NULL || v == NULL || k != fmi2Terminated) return fmi2Error;
    *v = c->terminated;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)k; (void)v; UNSUPPORTED(c, "fmi2GetStringStatus");
}
