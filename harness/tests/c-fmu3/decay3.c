/*
 * Decay3: a small FMI 3.0 Co-Simulation FMU written in C for the harness
 * tests: an FMU that is "not ours", speaking the 3.0 ABI, with the 3.0
 * features a task or a trace can meet.
 *
 *     der(x[i]) = -k x[i] + u      i = 1..n (n = 3, a structural parameter)
 *
 * solved exactly over each communication step (u held):
 * x(t+h) = u/k + (x(t) - u/k) exp(-k h).
 *
 * Typed variables (value references in modelDescription.xml):
 *   y32 (Float32)  = gain (Float32 parameter) * x[1]
 *   i8_out (Int8)  = 2 * i8_in, saturated
 *   steps (UInt64) = number of fmi3DoStep calls
 *   big (Int64 parameter, start 5e9: outside i32)
 *   positive (Boolean) = x[1] > 0.5
 *   echo (String) = label (String parameter)
 *   blob_out (Binary) = blob_in (Binary input)
 *   trace_M (Float64) = M[1,1] + M[2,2] (M: a 2x2 Float64 parameter)
 * t_stop: the first step that reaches t >= t_stop completes and sets
 * terminateSimulation (lastSuccessfulTime = the time reached).
 *
 * Variants for the isolation tests (compile-time defines):
 * - CRASH_AT_STEP=<n>: the n-th fmi3DoStep of the process (over all
 *   instances) dereferences NULL: an FMU that segfaults.
 * - GLOBAL_STATE: every instance shares one model state (as FMUs that keep
 *   process-global state do): instances on two threads corrupt each other.
 * - MAX_INSTANCES=<n>: the (n+1)-th instantiation in the process fails (as
 *   an FMU that leaks on instantiate runs out): an importer must reuse
 *   instances through fmi3Reset.
 *
 * Self-contained: the FMI 3.0 types are declared here (the same ABI as the
 * standard's headers). Every fmi3* function of the standard is exported
 * (fmpy resolves them all, whatever interfaces an FMU declares); those of
 * Model Exchange, Scheduled Execution, event mode, clocks and derivatives
 * return fmi3Error (or no instance): this FMU declares only Co-Simulation.
 */
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EXPORT __attribute__((visibility("default")))

typedef void *fmi3Instance;
typedef void *fmi3InstanceEnvironment;
typedef void *fmi3FMUState;
typedef uint32_t fmi3ValueReference;
typedef const char *fmi3String;
typedef const uint8_t *fmi3Binary;
typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String);
typedef void (*fmi3IntermediateUpdateCallback)(fmi3InstanceEnvironment, double, bool, bool, bool,
                                               bool, bool *, double *);

#define TOKEN "{5b0f6a3e-2f4d-4c1e-9a57-3d0c0de30003}"
#define N 3
#define MAX_TEXT 64

enum {
    VR_TIME = 0, VR_N = 1, VR_K = 2, VR_X = 3, VR_DER_X = 4, VR_U = 5, VR_GAIN = 6, VR_Y32 = 7,
    VR_I8_IN = 8, VR_I8_OUT = 9, VR_STEPS = 10, VR_BIG = 11, VR_POSITIVE = 12, VR_LABEL = 13,
    VR_ECHO = 14, VR_BLOB_IN = 15, VR_BLOB_OUT = 16, VR_T_STOP = 17, VR_M = 18, VR_TRACE_M = 19
};

/* Everything an FMU state holds: plain data, so a state is a copy. */
typedef struct {
    double time, k, x[N], u, t_stop, m[4];
    float gain;
    int8_t i8_in;
    uint64_t steps;
    int64_t big;
    char label[MAX_TEXT];
    uint8_t blob[MAX_TEXT];
    size_t blob_len;
    bool terminated;
} Data;

#ifdef GLOBAL_STATE
static Data shared_data;
#define D(c) shared_data
#else
#define D(c) ((c)->d)
#endif

typedef struct {
    Data d;
    char name[MAX_TEXT];
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    int mode; /* 0 instantiated, 1 initialization, 2 step, 3 terminated */
} Comp;

static void defaults(Data *d) {
    memset(d, 0, sizeof *d);
    d->k = 1.0;
    d->x[0] = 1.0; d->x[1] = 2.0; d->x[2] = 3.0;
    d->gain = 2.5f;
    d->i8_in = -3;
    d->big = 5000000000LL;
    d->t_stop = 1e300;
    strcpy(d->label, "decay");
    d->blob[0] = 0xca; d->blob[1] = 0xfe; d->blob_len = 2;
    d->m[0] = 1; d->m[1] = 2; d->m[2] = 3; d->m[3] = 4;
}

static fmi3Status fail(Comp *c, const char *msg) {
    if (c && c->log) c->log(c->env, fmi3Error, "logStatusError", msg);
    return fmi3Error;
}

#define COMP(i) Comp *c = (Comp *)(i); if (!c) return fmi3Error

/* ------------------------------------------------------------ lifecycle */

EXPORT const char *fmi3GetVersion(void) { return "3.0"; }

EXPORT fmi3Status fmi3SetDebugLogging(fmi3Instance i, bool on, size_t n, const fmi3String cats[]) {
    (void)on; (void)n; (void)cats;
    COMP(i);
    return fmi3OK;
}

EXPORT fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String name, fmi3String token, fmi3String resources, bool visible, bool loggingOn,
    bool eventModeUsed, bool earlyReturnAllowed, const fmi3ValueReference required[],
    size_t nRequired, fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
    fmi3IntermediateUpdateCallback update) {
    (void)visible; (void)loggingOn; (void)required; (void)nRequired; (void)update;
    (void)earlyReturnAllowed;
    if (!token || strcmp(token, TOKEN) != 0) {
        if (log) log(env, fmi3Error, "logStatusError", "wrong instantiation token");
        return NULL;
    }
    if (!resources || resources[0] == '\0' || resources[strlen(resources) - 1] != '/') {
        if (log) log(env, fmi3Error, "logStatusError", "resourcePath must end with a separator");
        return NULL;
    }
    if (eventModeUsed) {
        if (log) log(env, fmi3Error, "logStatusError", "event mode is not supported");
        return NULL;
    }
#ifdef MAX_INSTANCES
    static int instantiated;
    if (++instantiated > MAX_INSTANCES) {
        if (log) log(env, fmi3Error, "logStatusError", "out of memory (Decay3 leaks on instantiate)");
        return NULL;
    }
#endif
    Comp *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    c->env = env;
    c->log = log;
    defaults(&D(c));
    return c;
}

EXPORT void fmi3FreeInstance(fmi3Instance i) { free(i); }

EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance i, bool tolDefined, double tol,
                                              double start, bool stopDefined, double stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    COMP(i);
    D(c).time = start;
    c->mode = 1;
    return fmi3OK;
}

EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance i) {
    COMP(i);
    c->mode = 2;
    return fmi3OK;
}

EXPORT fmi3Status fmi3Terminate(fmi3Instance i) {
    COMP(i);
    c->mode = 3;
    return fmi3OK;
}

EXPORT fmi3Status fmi3Reset(fmi3Instance i) {
    COMP(i);
    defaults(&D(c));
    c->mode = 0;
    return fmi3OK;
}

EXPORT fmi3Status fmi3DoStep(fmi3Instance i, double t, double h, bool noSetPrior,
                             bool *eventHandlingNeeded, bool *terminateSimulation,
                             bool *earlyReturn, double *lastSuccessfulTime) {
    (void)noSetPrior;
    COMP(i);
    if (c->mode != 2) return fail(c, "fmi3DoStep outside Step Mode");
#ifdef CRASH_AT_STEP
    static unsigned long process_steps;
    if (++process_steps == CRASH_AT_STEP) *(volatile int *)0 = 1;
#endif
    if (h < 0 || fabs(t - D(c).time) > 1e-9 * (1 + fabs(t)))
        return fail(c, "fmi3DoStep: communication point does not match the FMU's time");
    double e = exp(-D(c).k * h), s = D(c).u / D(c).k;
    for (int j = 0; j < N; j++) D(c).x[j] = s + (D(c).x[j] - s) * e;
    D(c).time = t + h;
    D(c).steps++;
    *eventHandlingNeeded = false;
    *earlyReturn = false;
    *terminateSimulation = D(c).time >= D(c).t_stop;
    *lastSuccessfulTime = D(c).time;
    return fmi3OK;
}

EXPORT fmi3Status fmi3EnterStepMode(fmi3Instance i) { COMP(i); return fail(c, "no event mode"); }
EXPORT fmi3Status fmi3EnterEventMode(fmi3Instance i) { COMP(i); return fail(c, "no event mode"); }
EXPORT fmi3Status fmi3EnterConfigurationMode(fmi3Instance i) {
    COMP(i);
    return fail(c, "the structure is fixed");
}
EXPORT fmi3Status fmi3ExitConfigurationMode(fmi3Instance i) {
    COMP(i);
    return fail(c, "the structure is fixed");
}

/* --------------------------------------------------------------- values */

/* Value reference vr's values into out (n of them expected), as double. */
static fmi3Status get_number(Comp *c, fmi3ValueReference vr, double *out, size_t *n) {
    (void)c;
    Data *d = &D(c);
    switch (vr) {
    case VR_TIME: out[0] = d->time; *n = 1; return fmi3OK;
    case VR_K: out[0] = d->k; *n = 1; return fmi3OK;
    case VR_X: for (int j = 0; j < N; j++) out[j] = d->x[j]; *n = N; return fmi3OK;
    case VR_DER_X: for (int j = 0; j < N; j++) out[j] = -d->k * d->x[j] + d->u; *n = N; return fmi3OK;
    case VR_U: out[0] = d->u; *n = 1; return fmi3OK;
    case VR_T_STOP: out[0] = d->t_stop; *n = 1; return fmi3OK;
    case VR_M: for (int j = 0; j < 4; j++) out[j] = d->m[j]; *n = 4; return fmi3OK;
    case VR_TRACE_M: out[0] = d->m[0] + d->m[3]; *n = 1; return fmi3OK;
    default: return fmi3Error;
    }
}

EXPORT fmi3Status fmi3GetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                                 double values[], size_t nValues) {
    COMP(i);
    size_t at = 0;
    for (size_t r = 0; r < nvr; r++) {
        double buf[8];
        size_t n = 0;
        if (get_number(c, vr[r], buf, &n) != fmi3OK) return fail(c, "fmi3GetFloat64: not a Float64");
        if (at + n > nValues) return fail(c, "fmi3GetFloat64: nValues too small");
        memcpy(values + at, buf, n * sizeof(double));
        at += n;
    }
    return at == nValues ? fmi3OK : fail(c, "fmi3GetFloat64: nValues does not match");
}

EXPORT fmi3Status fmi3SetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                                 const double values[], size_t nValues) {
    COMP(i);
    Data *d = &D(c);
    size_t at = 0;
    for (size_t r = 0; r < nvr; r++) {
        switch (vr[r]) {
        case VR_K:
            if (c->mode == 2) return fail(c, "k is fixed");
            if (values[at] <= 0) return fail(c, "k must be positive");
            d->k = values[at++];
            break;
        case VR_X:
            if (c->mode == 2) return fail(c, "x is a state");
            if (at + N > nValues) return fail(c, "fmi3SetFloat64: nValues too small");
            for (int j = 0; j < N; j++) d->x[j] = values[at++];
            break;
        case VR_U: d->u = values[at++]; break;
        case VR_T_STOP: d->t_stop = values[at++]; break;
        case VR_M:
            if (at + 4 > nValues) return fail(c, "fmi3SetFloat64: nValues too small");
            for (int j = 0; j < 4; j++) d->m[j] = values[at++];
            break;
        default: return fail(c, "fmi3SetFloat64: not a settable Float64");
        }
    }
    return at == nValues ? fmi3OK : fail(c, "fmi3SetFloat64: nValues does not match");
}

EXPORT fmi3Status fmi3GetFloat32(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                                 float values[], size_t nValues) {
    COMP(i);
    if (nvr != nValues) return fail(c, "fmi3GetFloat32: scalars only");
    for (size_t r = 0; r < nvr; r++) {
        if (vr[r] == VR_GAIN) values[r] = D(c).gain;
        else if (vr[r] == VR_Y32) values[r] = D(c).gain * (float)D(c).x[0];
        else return fail(c, "fmi3GetFloat32: not a Float32");
    }
    return fmi3OK;
}

EXPORT fmi3Status fmi3SetFloat32(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                                 const float values[], size_t nValues) {
    COMP(i);
    if (nvr != nValues) return fail(c, "fmi3SetFloat32: scalars only");
    for (size_t r = 0; r < nvr; r++) {
        if (vr[r] != VR_GAIN) return fail(c, "fmi3SetFloat32: not a settable Float32");
        D(c).gain = values[r];
    }
    return fmi3OK;
}

EXPORT fmi3Status fmi3GetInt8(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                              int8_t values[], size_t nValues) {
    COMP(i);
    if (nvr != nValues) return fail(c, "fmi3GetInt8: scalars only");
    for (size_t r = 0; r < nvr; r++) {
        int v2 = 2 * D(c).i8_in;
        if (vr[r] == VR_I8_IN) values[r] = D(c).i8_in;
        else if (vr[r] == VR_I8_OUT) values[r] = (int8_t)(v2 > 127 ? 127 : v2 < -128 ? -128 : v2);
        else return fail(c, "fmi3GetInt8: not an Int8");
    }
    return fmi3OK;
}

EXPORT fmi3Status fmi3SetInt8(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                              const int8_t values[], size_t nValues) {
    COMP(i);
    if (nvr != nValues) return fail(c, "fmi3SetInt8: scalars only");
    for (size_t r = 0; r < nvr; r++) {
        if (vr[r] != VR_I8_IN) return fail(c, "fmi3SetInt8: not a settable Int8");
        D(c).i8_in = values[r];
    }
    return fmi3OK;
}

EXPORT fmi3Status fmi3GetUInt64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                                uint64_t values[], size_t nValues) {
    COMP(i);
    if (nvr != nValues) return fail(c, "fmi3GetUInt64: scalars only");
    for (size_t r = 0; r < nvr; r++) {
        if (vr[r] == VR_STEPS) values[r] = D(c).steps;
        else if (vr[r] == VR_N) values[r] = N;
        else return fail(c, "fmi3GetUInt64: not a UInt64");
    }
    return fmi3OK;
}

EXPORT fmi3Status fmi3SetUInt64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                                const uint64_t values[], size_t nValues) {
    (void)vr; (void)nvr; (void)values; (void)nValues;
    COMP(i);
    return fail(c, "fmi3SetUInt64: nothing settable");
}

EXPORT fmi3Status fmi3GetInt64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                               int64_t values[], size_t nValues) {
    COMP(i);
    if (nvr != nValues) return fail(c, "fmi3GetInt64: scalars only");
    for (size_t r = 0; r < nvr; r++) {
        if (vr[r] != VR_BIG) return fail(c, "fmi3GetInt64: not an Int64");
        values[r] = D(c).big;
    }
    return fmi3OK;
}

EXPORT fmi3Status fmi3SetInt64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                               const int64_t values[], size_t nValues) {
    COMP(i);
    if (nvr != nValues) return fail(c, "fmi3SetInt64: scalars only");
    for (size_t r = 0; r < nvr; r++) {
        if (vr[r] != VR_BIG) return fail(c, "fmi3SetInt64: not an Int64");
        D(c).big = values[r];
    }
    return fmi3OK;
}

EXPORT fmi3Status fmi3GetBoolean(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                                 bool values[], size_t nValues) {
    COMP(i);
    if (nvr != nValues) return fail(c, "fmi3GetBoolean: scalars only");
    for (size_t r = 0; r < nvr; r++) {
        if (vr[r] != VR_POSITIVE) return fail(c, "fmi3GetBoolean: not a Boolean");
        values[r] = D(c).x[0] > 0.5;
    }
    return fmi3OK;
}

EXPORT fmi3Status fmi3GetString(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                                fmi3String values[], size_t nValues) {
    COMP(i);
    if (nvr != nValues) return fail(c, "fmi3GetString: scalars only");
    for (size_t r = 0; r < nvr; r++) {
        if (vr[r] != VR_LABEL && vr[r] != VR_ECHO) return fail(c, "fmi3GetString: not a String");
        values[r] = D(c).label;
    }
    return fmi3OK;
}

EXPORT fmi3Status fmi3SetString(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3String values[], size_t nValues) {
    COMP(i);
    if (nvr != nValues) return fail(c, "fmi3SetString: scalars only");
    for (size_t r = 0; r < nvr; r++) {
        if (vr[r] != VR_LABEL) return fail(c, "fmi3SetString: not a settable String");
        if (strlen(values[r]) >= MAX_TEXT) return fail(c, "fmi3SetString: too long");
        strcpy(D(c).label, values[r]);
    }
    return fmi3OK;
}

EXPORT fmi3Status fmi3GetBinary(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                                size_t sizes[], fmi3Binary values[], size_t nValues) {
    COMP(i);
    if (nvr != nValues) return fail(c, "fmi3GetBinary: scalars only");
    for (size_t r = 0; r < nvr; r++) {
        if (vr[r] != VR_BLOB_IN && vr[r] != VR_BLOB_OUT) return fail(c, "fmi3GetBinary: not a Binary");
        sizes[r] = D(c).blob_len;
        values[r] = D(c).blob;
    }
    return fmi3OK;
}

EXPORT fmi3Status fmi3SetBinary(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                                const size_t sizes[], const fmi3Binary values[], size_t nValues) {
    COMP(i);
    if (nvr != nValues) return fail(c, "fmi3SetBinary: scalars only");
    for (size_t r = 0; r < nvr; r++) {
        if (vr[r] != VR_BLOB_IN) return fail(c, "fmi3SetBinary: not a settable Binary");
        if (sizes[r] > MAX_TEXT) return fail(c, "fmi3SetBinary: too long");
        memcpy(D(c).blob, values[r], sizes[r]);
        D(c).blob_len = sizes[r];
    }
    return fmi3OK;
}

/* The types this model has no variable of. */
#define NO_TYPE(T, NAME)                                                                          \
    EXPORT fmi3Status fmi3Get##NAME(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,   \
                                    T values[], size_t nValues) {                                 \
        (void)vr; (void)nvr; (void)values; (void)nValues;                                         \
        COMP(i);                                                                                  \
        return fail(c, "fmi3Get" #NAME ": no such variable");                                     \
    }                                                                                             \
    EXPORT fmi3Status fmi3Set##NAME(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,   \
                                    const T values[], size_t nValues) {                           \
        (void)vr; (void)nvr; (void)values; (void)nValues;                                         \
        COMP(i);                                                                                  \
        return fail(c, "fmi3Set" #NAME ": no such variable");                                     \
    }
NO_TYPE(uint8_t, UInt8)
NO_TYPE(int16_t, Int16)
NO_TYPE(uint16_t, UInt16)
NO_TYPE(int32_t, Int32)
NO_TYPE(uint32_t, UInt32)

EXPORT fmi3Status fmi3SetBoolean(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                                 const bool values[], size_t nValues) {
    (void)vr; (void)nvr; (void)values; (void)nValues;
    COMP(i);
    return fail(c, "fmi3SetBoolean: nothing settable");
}

EXPORT fmi3Status fmi3GetClock(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, bool v[]) {
    (void)vr; (void)nvr; (void)v;
    COMP(i);
    return fail(c, "no clocks");
}
EXPORT fmi3Status fmi3SetClock(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                               const bool v[]) {
    (void)vr; (void)nvr; (void)v;
    COMP(i);
    return fail(c, "no clocks");
}

/* ------------------------------------------------------------ FMU state */

EXPORT fmi3Status fmi3GetFMUState(fmi3Instance i, fmi3FMUState *state) {
    COMP(i);
    if (!*state) *state = malloc(sizeof(Data));
    if (!*state) return fail(c, "out of memory");
    memcpy(*state, &D(c), sizeof(Data));
    return fmi3OK;
}

EXPORT fmi3Status fmi3SetFMUState(fmi3Instance i, fmi3FMUState state) {
    COMP(i);
    if (!state) return fail(c, "fmi3SetFMUState: NULL state");
    memcpy(&D(c), state, sizeof(Data));
    return fmi3OK;
}

EXPORT fmi3Status fmi3FreeFMUState(fmi3Instance i, fmi3FMUState *state) {
    COMP(i);
    free(*state);
    *state = NULL;
    return fmi3OK;
}

EXPORT fmi3Status fmi3SerializedFMUStateSize(fmi3Instance i, fmi3FMUState state, size_t *size) {
    (void)state;
    COMP(i);
    *size = sizeof(Data);
    return fmi3OK;
}

EXPORT fmi3Status fmi3SerializeFMUState(fmi3Instance i, fmi3FMUState state, uint8_t bytes[],
                                        size_t size) {
    COMP(i);
    if (size != sizeof(Data)) return fail(c, "fmi3SerializeFMUState: wrong size");
    memcpy(bytes, state, size);
    return fmi3OK;
}

EXPORT fmi3Status fmi3DeserializeFMUState(fmi3Instance i, const uint8_t bytes[], size_t size,
                                          fmi3FMUState *state) {
    COMP(i);
    if (size != sizeof(Data)) return fail(c, "fmi3DeserializeFMUState: wrong size");
    *state = malloc(sizeof(Data));
    if (!*state) return fail(c, "out of memory");
    memcpy(*state, bytes, size);
    return fmi3OK;
}

/* ------------------------------------------ derivatives and the unused rest */

EXPORT fmi3Status fmi3GetDirectionalDerivative(fmi3Instance i, const fmi3ValueReference unknowns[],
                                               size_t nUnknowns, const fmi3ValueReference knowns[],
                                               size_t nKnowns, const double seed[], size_t nSeed,
                                               double sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    COMP(i);
    return fail(c, "no directional derivatives");
}

EXPORT fmi3Status fmi3GetAdjointDerivative(fmi3Instance i, const fmi3ValueReference unknowns[],
                                           size_t nUnknowns, const fmi3ValueReference knowns[],
                                           size_t nKnowns, const double seed[], size_t nSeed,
                                           double sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    COMP(i);
    return fail(c, "no adjoint derivatives");
}

EXPORT fmi3Status fmi3GetOutputDerivatives(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr,
                                           const int32_t order[], double values[], size_t nValues) {
    (void)vr; (void)nvr; (void)order; (void)values; (void)nValues;
    COMP(i);
    return fail(c, "no output derivatives");
}

EXPORT fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance i, fmi3ValueReference vr,
                                                      size_t *n) {
    (void)vr; (void)n;
    COMP(i);
    return fail(c, "no per-element dependencies");
}

EXPORT fmi3Status fmi3GetVariableDependencies(fmi3Instance i, fmi3ValueReference dependent,
                                              size_t elementIndicesOfDependent[],
                                              fmi3ValueReference independents[],
                                              size_t elementIndicesOfIndependents[],
                                              int dependencyKinds[], size_t nDependencies) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    COMP(i);
    return fail(c, "no per-element dependencies");
}

EXPORT fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance i) { COMP(i); return fail(c, "no event mode"); }

EXPORT fmi3Status fmi3UpdateDiscreteStates(fmi3Instance i, bool *a, bool *b, bool *d, bool *e,
                                           bool *f, double *g) {
    (void)a; (void)b; (void)d; (void)e; (void)f; (void)g;
    COMP(i);
    return fail(c, "no event mode");
}

/* ------------- Model Exchange, Scheduled Execution, clock intervals: none */

EXPORT fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token,
                                                 fmi3String resources, bool visible, bool loggingOn,
                                                 fmi3InstanceEnvironment env,
                                                 fmi3LogMessageCallback log) {
    (void)name; (void)token; (void)resources; (void)visible; (void)loggingOn;
    if (log) log(env, fmi3Error, "logStatusError", "Decay3 has no Model Exchange interface");
    return NULL;
}

EXPORT fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String name, fmi3String token, fmi3String resources, bool visible, bool loggingOn,
    fmi3InstanceEnvironment env, fmi3LogMessageCallback log, void *clockUpdate, void *lock,
    void *unlock) {
    (void)name; (void)token; (void)resources; (void)visible; (void)loggingOn; (void)clockUpdate;
    (void)lock; (void)unlock;
    if (log) log(env, fmi3Error, "logStatusError", "Decay3 has no Scheduled Execution interface");
    return NULL;
}

#define NONE(decl, ...)                                                                           \
    EXPORT fmi3Status decl {                                                                      \
        __VA_ARGS__;                                                                              \
        COMP(i);                                                                                  \
        return fail(c, "not supported by Decay3");                                                \
    }
NONE(fmi3ActivateModelPartition(fmi3Instance i, fmi3ValueReference v, double t), (void)v; (void)t)
NONE(fmi3EnterContinuousTimeMode(fmi3Instance i), (void)0)
NONE(fmi3CompletedIntegratorStep(fmi3Instance i, bool a, bool *b, bool *d), (void)a; (void)b; (void)d)
NONE(fmi3SetTime(fmi3Instance i, double t), (void)t)
NONE(fmi3SetContinuousStates(fmi3Instance i, const double x[], size_t n), (void)x; (void)n)
NONE(fmi3GetContinuousStateDerivatives(fmi3Instance i, double x[], size_t n), (void)x; (void)n)
NONE(fmi3GetEventIndicators(fmi3Instance i, double x[], size_t n), (void)x; (void)n)
NONE(fmi3GetContinuousStates(fmi3Instance i, double x[], size_t n), (void)x; (void)n)
NONE(fmi3GetNominalsOfContinuousStates(fmi3Instance i, double x[], size_t n), (void)x; (void)n)
NONE(fmi3GetNumberOfEventIndicators(fmi3Instance i, size_t *n), (void)n)
NONE(fmi3GetNumberOfContinuousStates(fmi3Instance i, size_t *n), (void)n)
NONE(fmi3GetIntervalDecimal(fmi3Instance i, const fmi3ValueReference v[], size_t n, double a[],
                            int q[]), (void)v; (void)n; (void)a; (void)q)
NONE(fmi3GetIntervalFraction(fmi3Instance i, const fmi3ValueReference v[], size_t n, uint64_t a[],
                             uint64_t b[], int q[]), (void)v; (void)n; (void)a; (void)b; (void)q)
NONE(fmi3GetShiftDecimal(fmi3Instance i, const fmi3ValueReference v[], size_t n, double a[]),
     (void)v; (void)n; (void)a)
NONE(fmi3GetShiftFraction(fmi3Instance i, const fmi3ValueReference v[], size_t n, uint64_t a[],
                          uint64_t b[]), (void)v; (void)n; (void)a; (void)b)
NONE(fmi3SetIntervalDecimal(fmi3Instance i, const fmi3ValueReference v[], size_t n,
                            const double a[]), (void)v; (void)n; (void)a)
NONE(fmi3SetIntervalFraction(fmi3Instance i, const fmi3ValueReference v[], size_t n,
                             const uint64_t a[], const uint64_t b[]), (void)v; (void)n; (void)a; (void)b)
NONE(fmi3SetShiftDecimal(fmi3Instance i, const fmi3ValueReference v[], size_t n,
                         const double a[]), (void)v; (void)n; (void)a)
NONE(fmi3SetShiftFraction(fmi3Instance i, const fmi3ValueReference v[], size_t n,
                          const uint64_t a[], const uint64_t b[]), (void)v; (void)n; (void)a; (void)b)
