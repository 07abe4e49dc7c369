/* The FMI 2.0 Co-Simulation interface of a native shell-body FMU (body_model.c, model_data.c).
 *
 * Strict by design: every call is checked against the FMI 2.0 call sequence,
 * the variable's causality, variability and type, and the values' ranges; a
 * host mistake returns fmi2Error with one logged line and leaves the instance
 * usable.  A step that cannot be taken (bad step size, wrong communication
 * point, Newton failure) returns fmi2Discard and leaves the state at the last
 * accepted step.  fmi2Fatal is never returned.  A component or FMU state this FMU did not
 * hand out (NULL, freed already, another FMU's) gets fmi2Error without being touched
 * (handle_registry.h).
 *
 * Logging (FMI 2.0, 2.1.5): an fmi2Error's reason always reaches the logger, so a host that never
 * turned logging on still learns why a call failed; warnings and discards only while debug
 * logging is on (fmi2Instantiate's loggingOn, fmi2SetDebugLogging) for their category, as the
 * python kind does.
 */
#if !defined(SHELLBODY_LINKED_NODELETE) && (defined(__linux__) || defined(__APPLE__))
#define PIN_AT_RUN_TIME
#define _GNU_SOURCE   /* dladdr, RTLD_NODELETE */
#include <dlfcn.h>
#endif
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "handle_registry.h"
#include "model_table.h"

typedef enum { INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED } Phase;

static const char STATE_MAGIC[8] = "SHBSTAT";
#define STATE_VERSION 1

/* Everything a saved FMU state holds, apart from the body state's doubles. */
typedef struct {
    Phase phase;
    int substeps, fresh_extras;
    double params[N_PARAMS], t_input, start_time, last_successful;
} Scalars;

typedef struct {
    Scalars s;
    double *u, *x;     /* inputs (LOAD_INPUTS ni), body state */
} Snapshot;

/* The log categories of modelDescription.xml (native_builder.LOG_CATEGORIES), by status. */
enum { LOG_WARNING, LOG_DISCARD, LOG_ERROR, N_LOG_CATEGORIES };
static const char *const LOG_CATEGORIES[N_LOG_CATEGORIES] = {"logStatusWarning", "logStatusDiscard", "logStatusError"};

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    int logged[N_LOG_CATEGORIES], warned_rotation, warned_spin, warned_inertia;
    Scalars s;
    BodyModel model;
    BodyState state;
    double *u, *x, *damping, *work, *trial;
    double *acc, *mobility, energies[3];   /* the lazily computed outputs, valid while s.fresh_extras */
} Instance;

/* Static memory that must outlive a host's dlclose of a live instance's binary (Ecos 0.7.2 closes it
 * after an instance and opens it again for the next): the binary built by native_builder is linked
 * with -z nodelete; one built from these sources without that flag (fmpy's CMake) pins itself at
 * its first instance. */
static HandleRegistry instances = HANDLE_REGISTRY_INIT, states = HANDLE_REGISTRY_INIT;

#ifdef PIN_AT_RUN_TIME
#ifdef __linux__
/* Before glibc 2.34 these are libdl's, which a binary built without -ldl finds only where its host
 * loaded libdl: where it did not, the binary still loads, unpinned. */
#pragma weak dladdr
#pragma weak dlopen
#endif
static void pin_binary(void) {
    static int pinned;
    Dl_info self;
    if (pinned || !dladdr || !dlopen) return;
    if (dladdr((void *)&pin_binary, &self) && self.dli_fname)
        pinned = dlopen(self.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE) != NULL;
}
#else
static void pin_binary(void) {}
#endif

static void logf_(Instance *c, fmi2Status status, int category, const char *fmt, ...) {
    char msg[1024];
    va_list ap;
    if (!c || !c->cb.logger || (status != fmi2Error && !c->logged[category])) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    c->cb.logger(c->cb.componentEnvironment, c->name, status, LOG_CATEGORIES[category], "%s", msg);
}

#define ERROR(c, ...) (logf_((c), fmi2Error, LOG_ERROR, __VA_ARGS__), fmi2Error)
/* The first line of every call on a component. */
#define OWN(comp) if (!handle_known(&instances, (comp))) return fmi2Error

static int state_doubles(void) { return body_state_size(&BODY); }
static int n_inputs(void) { return LOAD_INPUTS * BODY.ni; }

static const char *phase_name(Phase p) {
    static const char *names[] = {"instantiated", "initialization mode", "step mode", "terminated"};
    return names[p];
}

/* --- life cycle ---------------------------------------------------------------------------- */
static void defaults(Instance *c) {
    for (int vr = 0; vr < N_VARS; vr++) {
        const VarInfo *v = &VARS[vr];
        if (v->role == ROLE_PARAMETER) c->s.params[v->index] = v->start;
        else if (v->role == ROLE_SUBSTEPS) c->s.substeps = (int)v->start;
        else if (v->role == ROLE_INPUT) c->u[v->index] = v->start;
    }
    c->s.start_time = c->s.last_successful = 0.0;
}

static int reset_state(Instance *c) {   /* the state at the start time from the parameters */
    memcpy(c->model.params, c->s.params, sizeof c->s.params);
    int ok = body_reset(&c->model, &c->state, c->s.start_time);
    c->s.t_input = c->model.t_input;
    c->s.fresh_extras = 0;
    return ok;
}

static void instance_free(Instance *c) {
    free(c->name); free(c->u); free(c->x); free(c->damping); free(c->work); free(c->trial);
    free(c->acc); free(c->mobility);
    free(c);
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)resources; (void)visible;
    Instance tmp = {0};
    if (functions) tmp.cb = *functions;
    tmp.name = (char *)(name ? name : "shellbody");
    if (type != fmi2CoSimulation) {
        logf_(&tmp, fmi2Error, LOG_ERROR, "fmi2Instantiate: this FMU is Co-Simulation only");
        return NULL;
    }
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        logf_(&tmp, fmi2Error, LOG_ERROR, "fmi2Instantiate: GUID '%s' is not this FMU's '%s'",
              guid ? guid : "(null)", MODEL_GUID);
        return NULL;
    }
    pin_binary();
    Instance *c = calloc(1, sizeof *c);
    int k6 = 6 * BODY.ni;
    if (!c) return NULL;
    c->cb = tmp.cb;
    c->name = malloc(strlen(tmp.name) + 1);
    c->u = calloc(n_inputs(), sizeof(double));
    c->x = calloc(state_doubles(), sizeof(double));
    c->damping = calloc(BODY.m + 1, sizeof(double));
    c->work = calloc(body_model_work_size(&BODY), sizeof(double));
    c->trial = calloc(state_doubles(), sizeof(double));
    c->acc = calloc(k6, sizeof(double));
    c->mobility = calloc(k6 * k6, sizeof(double));
    if (!c->name || !c->u || !c->x || !c->damping || !c->work || !c->trial || !c->acc || !c->mobility) {
        instance_free(c);
        return NULL;
    }
    strcpy(c->name, tmp.name);
    for (int k = 0; k < N_LOG_CATEGORIES; k++) c->logged[k] = loggingOn;
    body_model_init(&c->model, &BODY, c->u, c->damping, c->work);
    body_state_bind(&c->state, c->x, BODY.m);
    defaults(c);
    c->s.phase = INSTANTIATED;
    if (!reset_state(c)) {
        logf_(c, fmi2Error, LOG_ERROR, "fmi2Instantiate: %s", c->model.error);
        instance_free(c);
        return NULL;
    }
    if (!handle_add(&instances, c)) {
        instance_free(c);
        return NULL;
    }
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    if (handle_remove(&instances, comp)) instance_free(comp);   /* one not ours, or freed already, is left alone */
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

/* No categories: all of them on or off.  With categories, on: exactly those; off: those off. */
fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    OWN(comp);
    Instance *c = comp;
    int named[N_LOG_CATEGORIES] = {0};
    if (n > 0 && !categories) return ERROR(c, "fmi2SetDebugLogging: %zu categories but no array", n);
    for (size_t k = 0; k < n; k++) {
        int found = -1;
        for (int j = 0; j < N_LOG_CATEGORIES; j++)
            if (categories[k] && strcmp(categories[k], LOG_CATEGORIES[j]) == 0) found = j;
        if (found < 0)
            return ERROR(c, "fmi2SetDebugLogging: '%s' is not a log category of this FMU (logStatusWarning, "
                         "logStatusDiscard, logStatusError); logging is unchanged", categories[k] ? categories[k] : "(null)");
        named[found] = 1;
    }
    for (int j = 0; j < N_LOG_CATEGORIES; j++)
        if (n == 0 || named[j]) c->logged[j] = on;
        else if (on) c->logged[j] = 0;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop) {
    Instance *c = comp;
    (void)tolDefined; (void)tol;
    OWN(c);
    if (c->s.phase != INSTANTIATED)
        return ERROR(c, "fmi2SetupExperiment is allowed only before fmi2EnterInitializationMode (now: %s)",
                     phase_name(c->s.phase));
    if (!isfinite(start) || (stopDefined && !(stop >= start)))
        return ERROR(c, "fmi2SetupExperiment: startTime %g and stopTime %g are not a valid interval", start, stop);
    c->s.start_time = c->s.last_successful = start;
    return reset_state(c) ? fmi2OK : ERROR(c, "fmi2SetupExperiment: %s", c->model.error);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    Instance *c = comp;
    OWN(c);
    if (c->s.phase != INSTANTIATED)
        return ERROR(c, "fmi2EnterInitializationMode called in %s", phase_name(c->s.phase));
    c->s.phase = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    Instance *c = comp;
    OWN(c);
    if (c->s.phase != INITIALIZATION)
        return ERROR(c, "fmi2ExitInitializationMode called in %s", phase_name(c->s.phase));
    if (!reset_state(c)) return ERROR(c, "fmi2ExitInitializationMode: %s", c->model.error);
    c->s.phase = STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    Instance *c = comp;
    OWN(c);
    if (c->s.phase != STEPPING && c->s.phase != INITIALIZATION)
        return ERROR(c, "fmi2Terminate called in %s", phase_name(c->s.phase));
    c->s.phase = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    Instance *c = comp;
    OWN(c);
    defaults(c);
    c->s.phase = INSTANTIATED;
    return reset_state(c) ? fmi2OK : ERROR(c, "fmi2Reset: %s", c->model.error);
}

/* --- variables ----------------------------------------------------------------------------- */
static fmi2Status check_refs(Instance *c, const char *call, const fmi2ValueReference vr[], size_t nvr, char type) {
    if (nvr > 0 && !vr) return ERROR(c, "%s: no value references", call);
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] >= (fmi2ValueReference)N_VARS)
            return ERROR(c, "%s: unknown value reference %u (this FMU has 0..%d)", call, vr[k], N_VARS - 1);
        if (VARS[vr[k]].type != type)
            return ERROR(c, "%s: variable '%s' (value reference %u) is %s", call, VARS[vr[k]].name, vr[k],
                         VARS[vr[k]].type == 'R' ? "Real" : "Integer");
    }
    return fmi2OK;
}

static fmi2Status refresh_extras(Instance *c) {
    if (c->s.fresh_extras) return fmi2OK;
    if (!body_accelerations(&c->model, &c->state, c->acc, c->mobility))
        return ERROR(c, "the accelerations cannot be computed: %s", c->model.error);
    body_energies(&c->model, &c->state, &c->energies[0], &c->energies[1], &c->energies[2]);
    c->s.fresh_extras = 1;
    return fmi2OK;
}

/* d(probe k)/d(load column j) (j = 6 i + F/M component, global) by central differences with a step
 * of SENSITIVITY_STEP of the largest load, 1 N or N m at least (slave._probe_sensitivity). */
static double probe_sensitivity(Instance *c, int k, int j) {
    double big = 1.0;
    for (int i = 0; i < BODY.ni; i++) {
        double F[3], Mo[3];
        interface_load(c->u + LOAD_INPUTS * i, c->state.t - c->model.t_input, F, Mo);
        for (int comp = 0; comp < 3; comp++) big = fmax(big, fmax(fabs(F[comp]), fabs(Mo[comp])));
    }
    double d = SENSITIVITY_STEP * big, *u = &c->u[LOAD_INPUTS * (j / 6) + j % 6], kept = *u;
    *u = kept + d;
    double up = body_probe(&c->model, &c->state, k);
    *u = kept - d;
    double down = body_probe(&c->model, &c->state, k);
    *u = kept;
    return (up - down) / (2 * d);
}

static fmi2Status real_value(Instance *c, const VarInfo *v, double *out) {
    double p[3], q[4], vel[6];
    switch (v->role) {
    case ROLE_INPUT: *out = c->u[v->index]; return fmi2OK;
    case ROLE_PARAMETER: *out = c->s.params[v->index]; return fmi2OK;
    case ROLE_KINEMATIC: {
        int i = v->index / 13, k = v->index % 13;
        body_interface_kinematics(&c->model, &c->state, i, p, q, vel);
        *out = k < 3 ? p[k] : k < 7 ? q[k - 3] : vel[k - 7];
        return fmi2OK;
    }
    case ROLE_MODAL: *out = c->state.q[v->index]; return fmi2OK;
    case ROLE_FRAME_POSE:
        if (v->index < 3) *out = c->state.R[v->index];
        else { body_quaternion(c->state.A, q); *out = q[v->index - 3]; }
        return fmi2OK;
    case ROLE_PROBE: *out = body_probe(&c->model, &c->state, v->index); return fmi2OK;
    case ROLE_SENSITIVITY:
        *out = probe_sensitivity(c, v->index / (6 * BODY.ni), v->index % (6 * BODY.ni));
        return fmi2OK;
    case ROLE_LOAD_AGE: *out = c->state.t - c->model.t_input; return fmi2OK;
    default: break;
    }
    if (refresh_extras(c) != fmi2OK) return fmi2Error;
    switch (v->role) {
    case ROLE_ACCELERATION: *out = c->acc[v->index]; break;
    case ROLE_MOBILITY: *out = c->mobility[v->index]; break;
    case ROLE_KINETIC: *out = c->energies[0]; break;
    case ROLE_STRAIN: *out = c->energies[1]; break;
    default: *out = c->energies[2]; break;
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *c = comp;
    OWN(c);
    if (c->s.phase == INSTANTIATED) return ERROR(c, "fmi2GetReal is not allowed before fmi2EnterInitializationMode");
    if (check_refs(c, "fmi2GetReal", vr, nvr, 'R') != fmi2OK) return fmi2Error;
    if (nvr > 0 && !value) return ERROR(c, "fmi2GetReal: no value array");
    for (size_t k = 0; k < nvr; k++)
        if (real_value(c, &VARS[vr[k]], &value[k]) != fmi2OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *c = comp;
    OWN(c);
    if (c->s.phase == INSTANTIATED) return ERROR(c, "fmi2GetInteger is not allowed before fmi2EnterInitializationMode");
    if (check_refs(c, "fmi2GetInteger", vr, nvr, 'I') != fmi2OK) return fmi2Error;
    if (nvr > 0 && !value) return ERROR(c, "fmi2GetInteger: no value array");
    for (size_t k = 0; k < nvr; k++) value[k] = c->s.substeps;
    return fmi2OK;
}

/* Why a value is outside the variable's range, or NULL (``why`` holds the text). */
static const char *range_problem(const VarInfo *v, double x, char *why, size_t n) {
    if (!isfinite(x)) return "must be finite";
    if (x < v->min) { snprintf(why, n, "must be >= %g", v->min); return why; }
    if (x > v->max) { snprintf(why, n, "must be <= %g", v->max); return why; }
    return NULL;
}

static fmi2Status check_settable(Instance *c, const char *call, const VarInfo *v) {
    if (v->causality != 'i' && v->causality != 'p')
        return ERROR(c, "%s: '%s' is %s and cannot be set", call, v->name, v->causality == 'o' ? "an output" : "a local");
    if (c->s.phase == TERMINATED) return ERROR(c, "%s('%s') after fmi2Terminate", call, v->name);
    if (v->variability == 'f' && c->s.phase == STEPPING)
        return ERROR(c, "%s: the fixed parameter '%s' cannot be set after initialization", call, v->name);
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *c = comp;
    int fixed_changed = 0;
    OWN(c);
    if (check_refs(c, "fmi2SetReal", vr, nvr, 'R') != fmi2OK) return fmi2Error;
    if (nvr > 0 && !value) return ERROR(c, "fmi2SetReal: no value array");
    for (size_t k = 0; k < nvr; k++) {   /* all checked before any is set */
        const VarInfo *v = &VARS[vr[k]];
        char why[64];
        const char *problem = range_problem(v, value[k], why, sizeof why);
        if (check_settable(c, "fmi2SetReal", v) != fmi2OK) return fmi2Error;
        if (problem) return ERROR(c, "fmi2SetReal: '%s' %s, got %g; the value is unchanged", v->name, problem, value[k]);
    }
    for (size_t k = 0; k < nvr; k++) {
        const VarInfo *v = &VARS[vr[k]];
        if (v->role == ROLE_INPUT) {
            c->u[v->index] = value[k];
            c->s.t_input = c->model.t_input = c->state.t;   /* a load ramps from when it was set */
        } else {
            c->s.params[v->index] = value[k];
            fixed_changed = fixed_changed || v->variability == 'f';
        }
    }
    memcpy(c->model.params, c->s.params, sizeof c->s.params);
    body_update_damping(&c->model);
    c->s.fresh_extras = 0;
    if (fixed_changed && !reset_state(c)) return ERROR(c, "fmi2SetReal: %s", c->model.error);
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    Instance *c = comp;
    OWN(c);
    if (check_refs(c, "fmi2SetInteger", vr, nvr, 'I') != fmi2OK) return fmi2Error;
    if (nvr > 0 && !value) return ERROR(c, "fmi2SetInteger: no value array");
    for (size_t k = 0; k < nvr; k++) {
        const VarInfo *v = &VARS[vr[k]];
        char why[64];
        const char *problem = range_problem(v, value[k], why, sizeof why);
        if (check_settable(c, "fmi2SetInteger", v) != fmi2OK) return fmi2Error;
        if (problem) return ERROR(c, "fmi2SetInteger: '%s' %s, got %d; the value is unchanged", v->name, problem, value[k]);
    }
    for (size_t k = 0; k < nvr; k++) c->s.substeps = value[k];
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    OWN(c);
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : ERROR((Instance *)c, "fmi2GetBoolean: this FMU has no Boolean variables");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    OWN(c);
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : ERROR((Instance *)c, "fmi2SetBoolean: this FMU has no Boolean variables");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    OWN(c);
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : ERROR((Instance *)c, "fmi2GetString: this FMU has no String variables");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    OWN(c);
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : ERROR((Instance *)c, "fmi2SetString: this FMU has no String variables");
}

/* --- stepping ------------------------------------------------------------------------------ */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *c = comp;
    (void)noSetFMUStatePriorToCurrentPoint;
    OWN(c);
    if (c->s.phase != STEPPING) return ERROR(c, "fmi2DoStep called in %s", phase_name(c->s.phase));
    double now = c->state.t;
    const char *problem = NULL;
    char why[700];
    if (!(isfinite(h) && h > 0)) problem = "the step size must be > 0 and finite";
    else if (!(fabs(t - now) <= 1e-9 * fmax(1.0, fabs(now)))) problem = "currentCommunicationPoint is not the FMU's time";
    if (problem) {
        logf_(c, fmi2Discard, LOG_DISCARD, "doStep refused at t = %.17g with h = %g: %s (the FMU is at t = %.17g)",
              t, h, problem, now);
        return fmi2Discard;
    }
    memcpy(c->trial, c->x, sizeof(double) * state_doubles());
    if (!body_advance(&c->model, &c->state, h, c->s.substeps)) {
        snprintf(why, sizeof why, "%s", c->model.error);
        memcpy(c->x, c->trial, sizeof(double) * state_doubles());   /* back to the last accepted step */
        body_state_bind(&c->state, c->x, BODY.m);
        double left = body_inertia_left(&c->model, &c->state);
        if (left < INERTIA_LIMIT) {   /* validity.with_inertia_hint: the cause instead of a smaller step */
            const char *advice = "; take a smaller step";
            size_t k = strlen(why), a = strlen(advice);
            if (k >= a && strcmp(why + k - a, advice) == 0) why[k - a] = '\0';
            snprintf(why + strlen(why), sizeof why - strlen(why), "; a smaller step will not help: the stiffening of "
                     "body '%s' by its frame's acceleration has brought the determinant of its mass matrix to %.2g of "
                     "the one without it (use frame = \"mean\")", MODEL_NAME, left);
        }
        logf_(c, fmi2Discard, LOG_DISCARD, "doStep from t = %.17g with h = %g failed: %s", now, h, why);
        return fmi2Discard;
    }
    c->s.last_successful = c->state.t;
    c->s.fresh_extras = 0;
    double theta = body_elastic_rotation(&c->model, &c->state);
    if (theta > ELASTIC_ROTATION_LIMIT && !c->warned_rotation) {   /* once per instance, as the python slave */
        c->warned_rotation = 1;
        logf_(c, fmi2Warning, LOG_WARNING, "body '%s': its elastic rotation reached %.2f rad (%.0f degrees) "
              "at t = %.4g; the floating frame's linear elastic model holds below about %g rad, so the results from "
              "here on are degraded (stiffen the body or split it into several bodies)", MODEL_NAME, theta,
              theta * 180.0 / 3.141592653589793, c->state.t, ELASTIC_ROTATION_LIMIT);
    }
    double left = c->warned_inertia ? 1.0 : body_inertia_left(&c->model, &c->state);
    if (left < INERTIA_LIMIT) {   /* validity.inertia_warning */
        c->warned_inertia = 1;
        logf_(c, fmi2Warning, LOG_WARNING, "body '%s': the geometric stiffness of its frame's acceleration acts on "
              "its accelerations like inertia, and at t = %.4g the determinant of its mass matrix with it is %.2g of "
              "the one without; where that ratio reaches 0 the accelerations have no solution and a step of any size "
              "fails: the linear stiffening of a frame attached to an interface does not hold for this motion (use "
              "frame = \"mean\")", MODEL_NAME, c->state.t, left);
    }
    if (!BODY.stiffened && BODY.m > 0 && !c->warned_spin) {   /* validity.stiffening_missed */
        double w2 = BODY.omega2[0], spin2 = 0.0;
        for (int k = 1; k < BODY.m; k++) w2 = fmin(w2, BODY.omega2[k]);
        for (int i = 0; i < 3; i++) spin2 += c->state.v[3 + i] * c->state.v[3 + i];
        if (w2 > 0 && SOUTHWELL * spin2 / w2 > STIFFENING_LIMIT) {
            c->warned_spin = 1;
            logf_(c, fmi2Warning, LOG_WARNING, "body '%s' spins at %.3g rad/s at t = %.4g, against the %.3g rad/s "
                  "of its softest mode: centrifugal (geometric) stiffening, which this model does not have, would "
                  "stiffen that mode by about %.0f%%; the elastic response from here on is degraded", MODEL_NAME,
                  sqrt(spin2), c->state.t, sqrt(w2), 100 * SOUTHWELL * spin2 / w2);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    OWN(c);
    return ERROR((Instance *)c, "fmi2CancelStep: doStep is never asynchronous here");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    OWN(c);
    if (!value) return ERROR((Instance *)c, "fmi2GetStatus: no value pointer");
    if (s != fmi2DoStepStatus) return ERROR((Instance *)c, "fmi2GetStatus: status kind %d is not a fmi2Status", s);
    *value = fmi2OK;   /* doStep is synchronous: never pending */
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    Instance *c = comp;
    OWN(c);
    if (!value) return ERROR(c, "fmi2GetRealStatus: no value pointer");
    if (s != fmi2LastSuccessfulTime) return ERROR(c, "fmi2GetRealStatus: only fmi2LastSuccessfulTime is a Real status");
    *value = c->s.last_successful;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    OWN(c);
    (void)s; (void)value;
    return ERROR((Instance *)c, "fmi2GetIntegerStatus: there is no Integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    OWN(c);
    if (!value) return ERROR((Instance *)c, "fmi2GetBooleanStatus: no value pointer");
    if (s != fmi2Terminated) return ERROR((Instance *)c, "fmi2GetBooleanStatus: only fmi2Terminated is a Boolean status");
    *value = fmi2False;   /* a discarded step can always be retried: the FMU never ends the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    OWN(c);
    if (!value) return ERROR((Instance *)c, "fmi2GetStringStatus: no value pointer");
    if (s != fmi2PendingStatus) return ERROR((Instance *)c, "fmi2GetStringStatus: only fmi2PendingStatus is a String status");
    *value = "";
    return fmi2OK;
}

/* A load's first and second time derivatives at the communication point are its rate inputs
 * d<F|M> and dd<F|M> (canInterpolateInputs): the same values, the same polynomial in t - t_set. */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    Instance *c = comp;
    OWN(c);
    if (check_refs(c, "fmi2SetRealInputDerivatives", vr, nvr, 'R') != fmi2OK) return fmi2Error;
    if (nvr > 0 && (!order || !value)) return ERROR(c, "fmi2SetRealInputDerivatives: no order or value array");
    for (size_t k = 0; k < nvr; k++) {   /* all checked before any is set */
        const VarInfo *v = &VARS[vr[k]];
        if (check_settable(c, "fmi2SetRealInputDerivatives", v) != fmi2OK) return fmi2Error;
        if (v->role != ROLE_INPUT || v->index % LOAD_INPUTS >= 6)
            return ERROR(c, "fmi2SetRealInputDerivatives: '%s' is not a load input F or M (a rate input has no "
                            "derivatives here)", v->name);
        if (order[k] < 1 || order[k] > 2)
            return ERROR(c, "fmi2SetRealInputDerivatives: order %d of '%s': the loads take orders 1 and 2 (their "
                            "rate and second rate inputs)", (int)order[k], v->name);
        if (!isfinite(value[k]))
            return ERROR(c, "fmi2SetRealInputDerivatives: the order %d derivative of '%s' is %g; the value is "
                            "unchanged", (int)order[k], v->name, value[k]);
    }
    for (size_t k = 0; k < nvr; k++) {
        c->u[VARS[vr[k]].index + 6 * order[k]] = value[k];
        c->s.t_input = c->model.t_input = c->state.t;   /* derivatives at the communication point */
    }
    c->s.fresh_extras = 0;
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    OWN(c);
    (void)vr; (void)nvr; (void)order; (void)value;
    return ERROR((Instance *)c, "fmi2GetRealOutputDerivatives: maxOutputDerivativeOrder is 0");
}

/* d(accelerations)/d(loads) from the mobility; a rate input dF acts through s = t - t_set, a second
 * rate ddF through s^2 / 2. */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference unknown[], size_t nu,
                                        const fmi2ValueReference known[], size_t nk, const fmi2Real dknown[],
                                        fmi2Real dunknown[]) {
    Instance *c = comp;
    OWN(c);
    if (c->s.phase == INSTANTIATED) return ERROR(c, "fmi2GetDirectionalDerivative before initialization");
    if (check_refs(c, "fmi2GetDirectionalDerivative", unknown, nu, 'R') != fmi2OK ||
        check_refs(c, "fmi2GetDirectionalDerivative", known, nk, 'R') != fmi2OK) return fmi2Error;
    if ((nu && !dunknown) || (nk && !dknown)) return ERROR(c, "fmi2GetDirectionalDerivative: missing arrays");
    for (size_t k = 0; k < nk; k++)
        if (VARS[known[k]].causality != 'i')
            return ERROR(c, "fmi2GetDirectionalDerivative: '%s' is not an input", VARS[known[k]].name);
    for (size_t k = 0; k < nu; k++)
        if (VARS[unknown[k]].causality != 'o')
            return ERROR(c, "fmi2GetDirectionalDerivative: '%s' is not an output", VARS[unknown[k]].name);
    if (refresh_extras(c) != fmi2OK) return fmi2Error;
    int k6 = 6 * BODY.ni;
    for (size_t r = 0; r < nu; r++) {
        const VarInfo *v = &VARS[unknown[r]];
        double s = 0.0;
        if (v->role == ROLE_ACCELERATION || v->role == ROLE_PROBE)   /* the direct feedthroughs */
            for (size_t k = 0; k < nk; k++) {
                int in = VARS[known[k]].index, i = in / LOAD_INPUTS, order = in % LOAD_INPUTS / 6;
                double s_age = c->state.t - c->s.t_input, w = order == 0 ? 1.0 : order == 1 ? s_age : 0.5 * s_age * s_age;
                double entry = v->role == ROLE_ACCELERATION ? c->mobility[v->index * k6 + 6 * i + in % 6]
                                                            : probe_sensitivity(c, v->index, 6 * i + in % 6);
                s += entry * w * dknown[k];
            }
        dunknown[r] = s;
    }
    return fmi2OK;
}

/* --- FMU states ---------------------------------------------------------------------------- */
/* Every state this FMU handed out and has not freed, for all its instances, is in ``states``: any
 * instance of this binary may set it; a pointer not among them is refused. */
static int snapshot_known(const void *state) { return handle_known(&states, state); }

static void snapshot_free(Snapshot *s) {
    handle_remove(&states, s);
    free(s->u); free(s->x); free(s);
}

static Snapshot *snapshot_new(void) {
    Snapshot *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->u = calloc(n_inputs(), sizeof(double));
    s->x = calloc(state_doubles(), sizeof(double));
    if (!s->u || !s->x || !handle_add(&states, s)) { free(s->u); free(s->x); free(s); return NULL; }
    return s;
}

#define UNKNOWN_STATE(c, call) ERROR(c, call ": the state was not made by this FMU or was freed already")

static void snapshot_take(Instance *c, Snapshot *s) {
    s->s = c->s;
    memcpy(s->u, c->u, sizeof(double) * n_inputs());
    memcpy(s->x, c->x, sizeof(double) * state_doubles());
}

static void snapshot_apply(Instance *c, const Snapshot *s) {
    c->s = s->s;
    c->s.fresh_extras = 0;
    memcpy(c->u, s->u, sizeof(double) * n_inputs());
    memcpy(c->x, s->x, sizeof(double) * state_doubles());
    body_state_bind(&c->state, c->x, BODY.m);
    memcpy(c->model.params, c->s.params, sizeof c->s.params);
    c->model.t_input = c->s.t_input;
    body_update_damping(&c->model);
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    Instance *c = comp;
    OWN(c);
    if (!state) return ERROR(c, "fmi2GetFMUstate: no state pointer");
    if (*state && !snapshot_known(*state)) return UNKNOWN_STATE(c, "fmi2GetFMUstate");
    Snapshot *s = *state ? (Snapshot *)*state : snapshot_new();   /* an existing state is overwritten */
    if (!s) return ERROR(c, "fmi2GetFMUstate: out of memory");
    snapshot_take(c, s);
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    Instance *c = comp;
    OWN(c);
    if (!state) return ERROR(c, "fmi2SetFMUstate: no state");
    if (!snapshot_known(state)) return UNKNOWN_STATE(c, "fmi2SetFMUstate");
    snapshot_apply(c, state);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    OWN(comp);
    if (!state || !*state) return fmi2OK;
    if (!snapshot_known(*state)) return UNKNOWN_STATE((Instance *)comp, "fmi2FreeFMUstate");
    snapshot_free(*state);
    *state = NULL;
    return fmi2OK;
}

/* Serialized: magic, version, the GUID, the scalars, inputs and body state, and a checksum. */
static size_t serialized_size(void) {
    return sizeof STATE_MAGIC + sizeof(int) + strlen(MODEL_GUID) + 1 + sizeof(Scalars) +
           sizeof(double) * (n_inputs() + state_doubles()) + sizeof(unsigned long long);
}

static unsigned long long checksum(const unsigned char *p, size_t n) {   /* FNV-1a */
    unsigned long long h = 1469598103934665603ULL;
    for (size_t k = 0; k < n; k++) h = (h ^ p[k]) * 1099511628211ULL;
    return h;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    OWN(c);
    if (!state || !size) return ERROR((Instance *)c, "fmi2SerializedFMUstateSize: no state or no size pointer");
    if (!snapshot_known(state)) return UNKNOWN_STATE((Instance *)c, "fmi2SerializedFMUstateSize");
    *size = serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    Instance *c = comp;
    OWN(c);
    if (!state || !bytes) return ERROR(c, "fmi2SerializeFMUstate: no state or no buffer");
    if (!snapshot_known(state)) return UNKNOWN_STATE(c, "fmi2SerializeFMUstate");
    if (size < serialized_size())
        return ERROR(c, "fmi2SerializeFMUstate: the buffer holds %zu bytes, the state needs %zu", size, serialized_size());
    const Snapshot *s = state;
    unsigned char *p = (unsigned char *)bytes;
    int version = STATE_VERSION;
    memcpy(p, STATE_MAGIC, sizeof STATE_MAGIC); p += sizeof STATE_MAGIC;
    memcpy(p, &version, sizeof version); p += sizeof version;
    memcpy(p, MODEL_GUID, strlen(MODEL_GUID) + 1); p += strlen(MODEL_GUID) + 1;
    memcpy(p, &s->s, sizeof s->s); p += sizeof s->s;
    memcpy(p, s->u, sizeof(double) * n_inputs()); p += sizeof(double) * n_inputs();
    memcpy(p, s->x, sizeof(double) * state_doubles()); p += sizeof(double) * state_doubles();
    unsigned long long h = checksum((unsigned char *)bytes, (size_t)(p - (unsigned char *)bytes));
    memcpy(p, &h, sizeof h);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    Instance *c = comp;
    OWN(c);
    if (!bytes || !state) return ERROR(c, "fmi2DeSerializeFMUstate: no bytes or no state pointer");
    const unsigned char *p = (const unsigned char *)bytes;
    size_t need = serialized_size(), guid = strlen(MODEL_GUID) + 1;
    unsigned long long h;
    if (size != need || memcmp(p, STATE_MAGIC, sizeof STATE_MAGIC) != 0)
        return ERROR(c, "fmi2DeSerializeFMUstate: %zu bytes that are no state of a shellbody FMU (one is %zu bytes)",
                     size, need);
    if (memcmp(p + sizeof STATE_MAGIC + sizeof(int), MODEL_GUID, guid) != 0)
        return ERROR(c, "fmi2DeSerializeFMUstate: the state belongs to another FMU");
    memcpy(&h, p + need - sizeof h, sizeof h);
    if (h != checksum(p, need - sizeof h)) return ERROR(c, "fmi2DeSerializeFMUstate: the bytes are corrupt (checksum)");
    Snapshot *s = snapshot_new();
    if (!s) return ERROR(c, "fmi2DeSerializeFMUstate: out of memory");
    p += sizeof STATE_MAGIC + sizeof(int) + guid;
    memcpy(&s->s, p, sizeof s->s); p += sizeof s->s;
    memcpy(s->u, p, sizeof(double) * n_inputs()); p += sizeof(double) * n_inputs();
    memcpy(s->x, p, sizeof(double) * state_doubles());
    if (s->s.phase > TERMINATED || s->s.substeps < 1) {
        snapshot_free(s);
        return ERROR(c, "fmi2DeSerializeFMUstate: the state's values are invalid");
    }
    if (*state && snapshot_known(*state)) snapshot_free(*state);   /* replaced; a pointer not ours is left alone */
    *state = s;
    return fmi2OK;
}
