/*
 * Hostile variants of the Block test FMU (harness/import/tests/c_master/block.c) for the
 * --isolate, streaming-CSV and log-cap tests (harness/tests/isolate.rs): compiled together with
 * block.c, whose fmi2Instantiate and fmi2DoStep are renamed by the command line
 *   -Dfmi2Instantiate=block_fmi2Instantiate -Dfmi2DoStep=block_fmi2DoStep
 * so that the exported ones below wrap them. One of, by -D:
 *   CRASH_AT_LOAD         a library constructor raises SIGSEGV (the host dies in dlopen)
 *   CRASH_IN_INSTANTIATE  fmi2Instantiate dereferences NULL
 *   CRASH_AT_STEP=N       the N-th fmi2DoStep (1-based) dereferences NULL
 *   HANG_AT_STEP=N        the N-th fmi2DoStep never returns
 *   LOG_BYTES=B           every fmi2DoStep logs one message of B bytes
 * State is global (one instance per process in these tests): a test FMU, not an example.
 */
#undef fmi2Instantiate
#undef fmi2DoStep

#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef struct {
    const fmi2CallbackLogger logger;
    void *(*const allocateMemory)(size_t, size_t);
    void (*const freeMemory)(void *);
    void (*const stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))

fmi2Component block_fmi2Instantiate(fmi2String, fmi2Type, fmi2String, fmi2String,
                                    const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
fmi2Status block_fmi2DoStep(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);

static fmi2CallbackLogger logger;
static fmi2ComponentEnvironment env;
static long steps;

/* A real invalid access (not raise(SIGSEGV), which the Rust runtime's handler returns from, and
 * not a constant NULL, whose store the compiler may delete as undefined behaviour). */
static volatile uintptr_t nowhere = 0;
static void crash(void) { *(volatile int *)nowhere = 1; }

#ifdef CRASH_AT_LOAD
__attribute__((constructor)) static void crash_at_load(void) { crash(); }
#endif

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                     fmi2String resources, const fmi2CallbackFunctions *f,
                                     fmi2Boolean visible, fmi2Boolean logging) {
#ifdef CRASH_IN_INSTANTIATE
    crash();
#endif
    if (f != NULL) {
        logger = f->logger;
        env = f->componentEnvironment;
    }
    steps = 0;
    return block_fmi2Instantiate(name, type, guid, resources, f, visible, logging);
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    steps++;
#ifdef CRASH_AT_STEP
    if (steps == CRASH_AT_STEP) crash();
#endif
#ifdef HANG_AT_STEP
    if (steps == HANG_AT_STEP)
        for (;;) sleep(1);
#endif
#ifdef LOG_BYTES
    {
        static char *msg;
        if (msg == NULL) {
            msg = malloc(LOG_BYTES + 1);
            if (msg == NULL) return fmi2Error;
            memset(msg, 'x', LOG_BYTES);
            msg[LOG_BYTES] = '\0';
        }
        if (logger) logger(env, "Block", fmi2OK, "logAll", "%s", msg);
    }
#endif
    return block_fmi2DoStep(c, t, h, no_prior);
}
