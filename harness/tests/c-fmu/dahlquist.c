/*
 * Dahlquist: a small FMI 2.0 Co-Simulation FMU written in C, used by the
 * harness tests as an FMU that is "not ours".
 *
 *     dx/dt = -k x + u      (x(0) = start value of x)
 *
 * integrated with classic RK4 on equal sub-steps no longer than
 * `internal_step` (n = ceil(h / internal_step - 1e-9)); u is held over the
 * communication step. With u constant the exact solution is
 * x(t) = u/k + (x0 - u/k) exp(-k t), which the tests compare against.
 *
 * Self-contained: the FMI 2.0 types are declared here (same ABI as the
 * standard's headers). All 34 fmi2* functions of the CS API are exported.
 *
 * Variants for the importer's tests (compile-time defines):
 * - STOP_AT=<t>: like the Reference FMUs' Stair, a step that reaches t >= STOP_AT
 *   completes, then returns fmi2Discard with fmi2GetBooleanStatus(fmi2Terminated)
 *   true and fmi2LastSuccessfulTime = the time reached: the FMU asks to stop.
 * - REFUSE_TERMINATE_AFTER_STOP (with STOP_AT): fmi2Terminate then fails.
 * - ONCE_PER_PROCESS: a second live instance is refused (as an FMU with
 *   canBeInstantiatedOnlyOncePerProcess="true" and global state would break).
 * - OMIT_DO_STEP: fmi2DoStep is not exported.
 * Every build also has a String output `phase` (value reference 9: "high"
 * while x > 0.5, else "low"), declared only in the tests' variant of the
 * model description.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EXPORT __attribute__((visibility("default")))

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
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define GUID "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"

enum { VR_X = 1, VR_K = 2, VR_U = 3, VR_STEPS = 4, VR_ENABLED = 5, VR_LABEL = 6, VR_H = 7, VR_DER_X = 8, VR_PHASE = 9 };

typedef enum { S_INSTANTIATED, S_INIT, S_STEP, S_TERMINATED, S_ERROR } State;

typedef struct {
    double time, x, k, u, h_int, x_start;
    int steps, enabled;
    int terminated; /* the FMU asked to end the simulation (STOP_AT) */
    State state;
} Values;

#ifdef ONCE_PER_PROCESS
static int g_live = 0; /* an instance is alive (process-wide state) */
#endif

typedef struct {
    Values v;
    char label[64];
    char name[64];
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on;
} Instance;

static void log_msg(Instance *c, fmi2Status status, const char *category, const char *fmt, ...) {
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (c->logger && (c->logging_on || status >= fmi2Discard))
        c->logger(c->env, c->name, status, category, "%s", buf);
}

static fmi2Status fail(Instance *c, const char *fmt_fn, const char *why) {
    log_msg(c, fmi2Error, "logStatusError", "%s: %s", fmt_fn, why);
    return fmi2Error;
}

static void defaults(Instance *c) {
    memset(&c->v, 0, sizeof c->v);
    c->v.x = 1.0;
    c->v.x_start = 1.0;
    c->v.k = 1.0;
    c->v.u = 0.0;
    c->v.h_int = 1e-3;
    c->v.enabled = 1;
    c->v.state = S_INSTANTIATED;
    strcpy(c->label, "dahlquist");
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                                     fmi2String resources, const fmi2CallbackFunctions *f,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)resources;
    (void)visible;
    if (!f || !f->logger) return NULL;
    if (fmuType != fmi2CoSimulation) {
        f->logger(f->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                  "fmuType %d is not supported", (int)fmuType);
        return NULL;
    }
    if (!guid || strcmp(guid, GUID) != 0) {
        f->logger(f->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                  "wrong GUID \"%s\"", guid ? guid : "(null)");
        return NULL;
    }
#ifdef ONCE_PER_PROCESS
    if (g_live) {
        f->logger(f->componentEnvironment, instanceName, fmi2Error, "logStatusError", "%s",
                  "this FMU can be instantiated only once per process");
        return NULL;
    }
    g_live = 1;
#endif
    Instance *c = (Instance *)calloc(1, sizeof(Instance));
    if (!c) return NULL;
    snprintf(c->name, sizeof c->name, "%s", instanceName ? instanceName : "");
    c->logger = f->logger;
    c->env = f->componentEnvironment;
    c->logging_on = loggingOn;
    defaults(c);
    return c;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
#ifdef ONCE_PER_PROCESS
    if (c) g_live = 0;
#endif
    free(c);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)n;
    (void)cats;
    ((Instance *)c)->logging_on = on;
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                                      fmi2Boolean stopDef, fmi2Real stop) {
    Instance *m = (Instance *)c;
    (void)tolDef;
    (void)tol;
    (void)stopDef;
    (void)stop;
    if (m->v.state != S_INSTANTIATED) return fail(m, "fmi2SetupExperiment", "not allowed in this state");
    m->v.time = start;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (m->v.state != S_INSTANTIATED) return fail(m, "fmi2EnterInitializationMode", "not allowed in this state");
    m->v.state = S_INIT;
    return fmi2OK;
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (m->v.state != S_INIT) return fail(m, "fmi2ExitInitializationMode", "not allowed in this state");
    if (!(m->v.k >= 0.0)) {
        log_msg(m, fmi2Error, "logStatusError", "k = %g must be >= 0", m->v.k);
        m->v.state = S_ERROR;
        return fmi2Error;
    }
    if (!(m->v.h_int >= 1e-6)) {
        log_msg(m, fmi2Error, "logStatusError", "internal_step = %g must be >= 1e-6", m->v.h_int);
        m->v.state = S_ERROR;
        return fmi2Error;
    }
    m->v.x_start = m->v.x;
    m->v.state = S_STEP;
    return fmi2OK;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (m->v.state != S_STEP) return fail(m, "fmi2Terminate", "not allowed in this state");
#ifdef REFUSE_TERMINATE_AFTER_STOP
    if (m->v.terminated) return fail(m, "fmi2Terminate", "refused after the stop request (test variant)");
#endif
    m->v.state = S_TERMINATED;
    return fmi2OK;
}

EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    defaults((Instance *)c);
    return fmi2OK;
}

static double der(const Instance *m, double x) { return m->v.enabled ? -m->v.k * x + m->v.u : 0.0; }

static int get_allowed(Instance *m) { return m->v.state == S_INIT || m->v.state == S_STEP || m->v.state == S_TERMINATED; }

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Instance *m = (Instance *)c;
    if (!get_allowed(m)) return fail(m, "fmi2GetReal", "not allowed before fmi2EnterInitializationMode");
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case VR_X: v[i] = m->v.x; break;
        case VR_K: v[i] = m->v.k; break;
        case VR_U: v[i] = m->v.u; break;
        case VR_H: v[i] = m->v.h_int; break;
        case VR_DER_X: v[i] = der(m, m->v.x); break;
        default:
            log_msg(m, fmi2Error, "logStatusError", "fmi2GetReal: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Instance *m = (Instance *)c;
    for (size_t i = 0; i < n; i++) {
        int fixed_ok = m->v.state == S_INSTANTIATED || m->v.state == S_INIT;
        switch (vr[i]) {
        case VR_X:
            if (!fixed_ok) return fail(m, "fmi2SetReal", "x can only be set before initialization ends");
            m->v.x = v[i];
            break;
        case VR_K:
            if (!fixed_ok) return fail(m, "fmi2SetReal", "k is fixed");
            m->v.k = v[i];
            break;
        case VR_H:
            if (!fixed_ok) return fail(m, "fmi2SetReal", "internal_step is fixed");
            m->v.h_int = v[i];
            break;
        case VR_U: m->v.u = v[i]; break;
        default:
            log_msg(m, fmi2Error, "logStatusError", "fmi2SetReal: value reference %u cannot be set", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Instance *m = (Instance *)c;
    if (!get_allowed(m)) return fail(m, "fmi2GetInteger", "not allowed before fmi2EnterInitializationMode");
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_STEPS) return fail(m, "fmi2GetInteger", "unknown value reference");
        v[i] = m->v.steps;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    (void)vr;
    (void)v;
    if (n == 0) return fmi2OK;
    return fail((Instance *)c, "fmi2SetInteger", "no settable Integer variables");
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    Instance *m = (Instance *)c;
    if (!get_allowed(m)) return fail(m, "fmi2GetBoolean", "not allowed before fmi2EnterInitializationMode");
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_ENABLED) return fail(m, "fmi2GetBoolean", "unknown value reference");
        v[i] = m->v.enabled;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    Instance *m = (Instance *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_ENABLED) return fail(m, "fmi2SetBoolean", "unknown value reference");
        m->v.enabled = v[i] != 0;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Instance *m = (Instance *)c;
    if (!get_allowed(m)) return fail(m, "fmi2GetString", "not allowed before fmi2EnterInitializationMode");
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_LABEL)
            v[i] = m->label;
        else if (vr[i] == VR_PHASE)
            v[i] = m->v.x > 0.5 ? "high" : "low";
        else
            return fail(m, "fmi2GetString", "unknown value reference");
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    Instance *m = (Instance *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_LABEL || !v[i]) return fail(m, "fmi2SetString", "bad value reference or NULL");
        snprintf(m->label, sizeof m->label, "%s", v[i]);
    }
    return fmi2OK;
}

#ifndef OMIT_DO_STEP /* for the missing-symbol test */
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *m = (Instance *)c;
    (void)noSetPrior;
    if (m->v.state != S_STEP) return fail(m, "fmi2DoStep", "not allowed in this state");
    if (m->v.terminated) return fail(m, "fmi2DoStep", "the simulation was terminated by the FMU");
    if (!(h > 0.0)) {
        log_msg(m, fmi2Error, "logStatusError", "fmi2DoStep: communication step %g must be > 0", h);
        return fmi2Error;
    }
    if (fabs(t - m->v.time) > 1e-9 * fmax(1.0, fabs(t))) {
        log_msg(m, fmi2Error, "logStatusError", "fmi2DoStep: t = %.17g but the FMU is at %.17g", t, m->v.time);
        return fmi2Error;
    }
    int n = (int)ceil(h / m->v.h_int - 1e-9);
    if (n < 1) n = 1;
    double dt = h / n, x = m->v.x;
    for (int i = 0; i < n; i++) {
        double k1 = der(m, x);
        double k2 = der(m, x + 0.5 * dt * k1);
        double k3 = der(m, x + 0.5 * dt * k2);
        double k4 = der(m, x + dt * k3);
        x += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    m->v.x = x;
    m->v.steps += n;
    m->v.time = t + h;
#ifdef STOP_AT
    if (m->v.time >= STOP_AT - 1e-9) {
        m->v.terminated = 1;
        log_msg(m, fmi2Discard, "logStatusDiscard", "stop requested at t = %g", m->v.time);
        return fmi2Discard;
    }
#endif
    return fmi2OK;
}

#endif

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { return fail((Instance *)c, "fmi2CancelStep", "no asynchronous steps"); }

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)s;
    (void)c;
    *v = fmi2OK;
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    Instance *m = (Instance *)c;
    if (s != fmi2LastSuccessfulTime) return fail(m, "fmi2GetRealStatus", "bad kind");
    *v = m->v.time;
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)s;
    (void)v;
    return fail((Instance *)c, "fmi2GetIntegerStatus", "no integer status");
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    Instance *m = (Instance *)c;
    if (s != fmi2Terminated) return fail(m, "fmi2GetBooleanStatus", "bad kind");
    *v = m->v.terminated;
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)s;
    *v = "";
    (void)c;
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real v[]) {
    (void)vr; (void)n; (void)order; (void)v;
    return fail((Instance *)c, "fmi2SetRealInputDerivatives", "canInterpolateInputs is false");
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real v[]) {
    (void)vr; (void)n; (void)order; (void)v;
    return fail((Instance *)c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0");
}
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference k[], size_t nk,
                                               const fmi2Real dk[], fmi2Real du[]) {
    (void)u; (void)nu; (void)k; (void)nk; (void)dk; (void)du;
    return fail((Instance *)c, "fmi2GetDirectionalDerivative", "not provided");
}

/* FMU state: a copy of Values (the label is not part of the state). */
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    Instance *m = (Instance *)c;
    if (*s == NULL) {
        *s = malloc(sizeof(Values));
        if (!*s) return fail(m, "fmi2GetFMUstate", "out of memory");
    }
    memcpy(*s, &m->v, sizeof(Values));
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    Instance *m = (Instance *)c;
    if (!s) return fail(m, "fmi2SetFMUstate", "NULL state");
    memcpy(&m->v, s, sizeof(Values));
    return fmi2OK;
}
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c;
    if (s) {
        free(*s);
        *s = NULL;
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)c;
    (void)s;
    *size = sizeof(Values) + 4;
    return fmi2OK;
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size) {
    Instance *m = (Instance *)c;
    if (size != sizeof(Values) + 4) return fail(m, "fmi2SerializeFMUstate", "wrong size");
    memcpy(b, "DQS1", 4);
    memcpy(b + 4, s, sizeof(Values));
    return fmi2OK;
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s) {
    Instance *m = (Instance *)c;
    if (size != sizeof(Values) + 4 || memcmp(b, "DQS1", 4) != 0)
        return fail(m, "fmi2DeSerializeFMUstate", "not a serialized Dahlquist state");
    if (*s == NULL) {
        *s = malloc(sizeof(Values));
        if (!*s) return fail(m, "fmi2DeSerializeFMUstate", "out of memory");
    }
    memcpy(*s, b + 4, sizeof(Values));
    return fmi2OK;
}
