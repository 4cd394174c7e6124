/*
 * A variadic fmi2CallbackLogger for Rust importers (FMI 2.0, section 2.1.5).
 *
 * The FMU calls the logger with a printf format and variadic arguments; only C can walk a
 * va_list, so this shim formats the message with vsnprintf and hands the finished text to a
 * sink. The sink is the first field of whatever `componentEnvironment` points at (see
 * `fmi2_sys::LogEnvHead`), so every instance reaches its own log and there is no global state.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void (*fmi2sys_sink_fn)(void *env, const char *instance, int status,
                                const char *category, const char *format, const char *text);
typedef struct {
    fmi2sys_sink_fn sink;
} fmi2sys_env_head;

/* Messages up to this size are formatted on the stack; longer ones get a second, exact pass. */
#define FMI2SYS_LOG_STACK 1024

void fmi2sys_logger(void *env, const char *instance, int status, const char *category,
                    const char *format, ...) {
    char stack_buf[FMI2SYS_LOG_STACK];
    va_list args;
    va_list again;
    int needed;
    fmi2sys_sink_fn sink;

    if (env == NULL) {
        return; /* the FMU lost componentEnvironment: nowhere to record */
    }
    sink = ((fmi2sys_env_head *)env)->sink;
    if (format == NULL) {
        sink(env, instance, status, category, NULL, "(NULL message)");
        return;
    }

    va_start(args, format);
    va_copy(again, args); /* a va_list may be walked only once */
    needed = vsnprintf(stack_buf, sizeof stack_buf, format, args);
    va_end(args);

    if (needed < 0) {
        /* An invalid format: keep the raw format text so the message is not lost. */
        sink(env, instance, status, category, format, format);
    } else if ((size_t)needed < sizeof stack_buf) {
        sink(env, instance, status, category, format, stack_buf);
    } else {
        size_t size = (size_t)needed + 1;
        char *heap_buf = (char *)malloc(size);
        if (heap_buf == NULL) {
            /* Out of memory: the truncated stack text is better than nothing. */
            sink(env, instance, status, category, format, stack_buf);
        } else {
            vsnprintf(heap_buf, size, format, again);
            sink(env, instance, status, category, format, heap_buf);
            free(heap_buf);
        }
    }
    va_end(again);
}
