/*
 * The fmi2CallbackLogger of the harness (FMI 2.0, section 2.1.5).
 *
 * The FMU calls the logger with a printf format and variadic arguments; only C can walk a
 * va_list, so this shim formats the message with vsnprintf and hands the finished text to the
 * Rust sink `harness_log_sink`, which stores it in the instance's log reached through
 * `componentEnvironment` (no global state here either).
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void *fmi2ComponentEnvironment;
typedef const char *fmi2String;
typedef int fmi2Status; /* a C enum: int-sized */

/* Implemented in Rust (harness/src/fmu/log.rs). NULL strings are accepted there. */
extern void harness_log_sink(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                             fmi2String category, fmi2String text);

/* Messages up to this size are formatted on the stack; longer ones get a second, exact pass. */
#define HARNESS_LOG_STACK 1024

void harness_logger(fmi2ComponentEnvironment env, fmi2String instanceName, fmi2Status status,
                    fmi2String category, fmi2String message, ...) {
    char stack_buf[HARNESS_LOG_STACK];
    va_list args;
    va_list again;
    int needed;

    if (message == NULL) {
        harness_log_sink(env, instanceName, status, category, "(NULL message)");
        return;
    }

    va_start(args, message);
    va_copy(again, args); /* a va_list may be walked only once */
    needed = vsnprintf(stack_buf, sizeof stack_buf, message, args);
    va_end(args);

    if (needed < 0) {
        /* An invalid format: keep the raw format text so the message is not lost. */
        harness_log_sink(env, instanceName, status, category, message);
    } else if ((size_t)needed < sizeof stack_buf) {
        harness_log_sink(env, instanceName, status, category, stack_buf);
    } else {
        size_t size = (size_t)needed + 1;
        char *heap_buf = (char *)malloc(size);
        if (heap_buf == NULL) {
            /* Out of memory: the truncated stack text is better than nothing. */
            harness_log_sink(env, instanceName, status, category, stack_buf);
        } else {
            vsnprintf(heap_buf, size, message, again);
            harness_log_sink(env, instanceName, status, category, heap_buf);
            free(heap_buf);
        }
    }
    va_end(again);
}
