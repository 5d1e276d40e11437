/*
 * The FMI 2.0 logger callback is variadic and printf-style
 * (fmi2CallbackLogger); stable Rust cannot define a variadic function, so
 * this shim formats the message with vsnprintf and forwards the finished
 * text to a plain (non-variadic) Rust callback.
 *
 * componentEnvironment must point to a struct whose first two fields are
 * `sink` and `ctx` (harness/src/logger.rs, LogEnv, #[repr(C)]): the shim calls
 * sink(ctx, instanceName, status, category, message). No globals, so any
 * number of instances and threads can log at the same time.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void (*rsddpg_log_sink)(void *ctx, const char *instance_name, int status,
                                const char *category, const char *message);

typedef struct {
    rsddpg_log_sink sink;
    void *ctx;
} rsddpg_log_env;

void rsddpg_harness_logger(void *component_environment, const char *instance_name,
                           int status, const char *category, const char *message, ...) {
    rsddpg_log_env *env = (rsddpg_log_env *)component_environment;
    if (env == NULL || env->sink == NULL) {
        return;
    }
    if (message == NULL) {
        env->sink(env->ctx, instance_name, status, category, "");
        return;
    }

    char stack_buf[512];
    va_list args;
    va_list args_copy;
    va_start(args, message);
    va_copy(args_copy, args);
    int n = vsnprintf(stack_buf, sizeof stack_buf, message, args);
    va_end(args);

    if (n < 0) {
        /* An encoding error: pass the raw format string on rather than nothing. */
        va_end(args_copy);
        env->sink(env->ctx, instance_name, status, category, message);
        return;
    }
    if ((size_t)n < sizeof stack_buf) {
        va_end(args_copy);
        env->sink(env->ctx, instance_name, status, category, stack_buf);
        return;
    }

    char *heap_buf = (char *)malloc((size_t)n + 1);
    if (heap_buf == NULL) {
        va_end(args_copy);
        /* Out of memory: the truncated text is better than nothing. */
        env->sink(env->ctx, instance_name, status, category, stack_buf);
        return;
    }
    vsnprintf(heap_buf, (size_t)n + 1, message, args_copy);
    va_end(args_copy);
    env->sink(env->ctx, instance_name, status, category, heap_buf);
    free(heap_buf);
}

/* fmi2CallbackAllocateMemory / fmi2CallbackFreeMemory: calloc and free. */
void *rsddpg_harness_calloc(size_t nobj, size_t size) { return calloc(nobj, size); }
void rsddpg_harness_free(void *obj) { free(obj); }

/* A test hook: calls the logger through the variadic path, as an FMU would. */
void rsddpg_harness_logger_selftest(void *component_environment) {
    rsddpg_harness_logger(component_environment, "selftest", 3, "logStatusError",
                          "value %s = %g out of range [%d, %d]", "k", -1.5, 0, 10);
}
