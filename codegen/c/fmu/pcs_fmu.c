/*
 * pcs_fmu.c - the controller as an FMI 2.0 co-simulation FMU (`pcs export-fmu`).
 *
 * One instance owns one pcs workspace and the four records of the API; its
 * variables (fmu/pcs_fmu_vars.h, rendered from design/fields.py like the
 * modelDescription.xml beside the binary) map one to one onto record fields:
 *   parameters  the pcs_calibration fields (tunable: a changed value after
 *               initialisation re-runs pcs_init at the next sample, a cold
 *               start with the new calibration; if pcs_init's rules reject
 *               it, the old calibration is kept, the step runs, and it
 *               returns fmi2Warning; writing an unchanged value does nothing);
 *   inputs      the pcs_measurement and pcs_preview fields (stage i of a
 *               preview is NAME[i]);
 *   outputs     the pcs_output fields.
 * Sampling: the controller samples at startTime + k * PCS_TS_S.  fmi2DoStep(t,
 * h) runs pcs_step once for every sample instant in [t, t + h) (relative
 * tolerance 1e-9 of the period), with the inputs set before the call; the
 * outputs hold the last sample's result between samples.  With h = PCS_TS_S
 * each communication step is one control step, as in the cffi bindings.
 * Memory: the instance comes from the environment's allocateMemory; pcs_step
 * itself allocates nothing.  Instances are independent (no globals).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "pcs_fmi2.h"
#include "pcs_mpc.h"
#include "pcs_fmu_vars.h"

enum { PCS_FMU_INSTANTIATED, PCS_FMU_INITIALISING, PCS_FMU_RUNNING, PCS_FMU_TERMINATED, PCS_FMU_FAILED };

typedef struct pcs_fmu {
    pcs_workspace ws;
    pcs_calibration calib;
    pcs_measurement meas;
    pcs_preview preview;
    pcs_output out;
    double t_start;
    double t_next;  /* next sample instant */
    double t_now;   /* end of the last communication step */
    long n_samples; /* samples taken since initialisation */
    int state;
    int calib_dirty;
    int logging;
    fmi2CallbackLogger logger;
    fmi2CallbackFreeMemory free_memory;
    fmi2ComponentEnvironment env;
    char name[64];
} pcs_fmu;

static void say(const pcs_fmu *f, fmi2Status status, const char *category, const char *msg)
{
    if (f != NULL && f->logger != NULL && (f->logging || status >= fmi2Error)) {
        f->logger(f->env, f->name, status, category, "%s", msg);
    }
}

static unsigned char *field_address(pcs_fmu *f, const pcs_fmu_var *v)
{
    unsigned char *base;
    switch (v->record) {
    case PCS_FMU_CALIBRATION: base = (unsigned char *)&f->calib; break;
    case PCS_FMU_MEASUREMENT: base = (unsigned char *)&f->meas; break;
    case PCS_FMU_PREVIEW: base = (unsigned char *)&f->preview; break;
    default: base = (unsigned char *)&f->out; break;
    }
    return base + v->offset;
}

static const pcs_fmu_var *var_of(pcs_fmu *f, fmi2ValueReference vr, int type, const char *what)
{
    if (vr >= (fmi2ValueReference)PCS_FMU_NVARS || pcs_fmu_vars[vr].type != type) {
        say(f, fmi2Error, "logStatusError", what);
        return NULL;
    }
    return &pcs_fmu_vars[vr];
}

/* May the environment set this variable now? */
static int settable(pcs_fmu *f, const pcs_fmu_var *v)
{
    if (v->causality == PCS_FMU_OUTPUT_VAR) {
        say(f, fmi2Error, "logStatusError", "an output cannot be set");
        return 0;
    }
    if (f->state == PCS_FMU_TERMINATED || f->state == PCS_FMU_FAILED) {
        say(f, fmi2Error, "logStatusError", "the instance is terminated or failed");
        return 0;
    }
    return 1;
}

/* Write a value into a variable's field; a parameter whose value changes while running is tuned
   (pcs_init again at the next sample); writing the value it has changes nothing. */
static void write_var(pcs_fmu *f, const pcs_fmu_var *v, const void *value, size_t size)
{
    unsigned char *dst = field_address(f, v);
    if (v->causality == PCS_FMU_PARAMETER && f->state == PCS_FMU_RUNNING && memcmp(dst, value, size) != 0) {
        f->calib_dirty = 1;
    }
    memcpy(dst, value, size);
}

static int instance_ok(const pcs_fmu *f)
{
    return f != NULL;
}

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    pcs_fmu *f = (pcs_fmu *)c;
    (void)nCategories;
    (void)categories;
    if (!instance_ok(f)) {
        return fmi2Error;
    }
    f->logging = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    pcs_fmu *f;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) {
        return NULL;
    }
    if (fmuType != fmi2CoSimulation || fmuGUID == NULL || strcmp(fmuGUID, PCS_FMU_GUID) != 0) {
        if (functions->logger != NULL) {
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              "%s", fmuType != fmi2CoSimulation ? "this FMU supports co-simulation only"
                                                                : "the GUID is not this FMU's (" PCS_FMU_GUID ")");
        }
        return NULL;
    }
    f = (pcs_fmu *)functions->allocateMemory(1, sizeof(pcs_fmu));
    if (f == NULL) {
        return NULL;
    }
    memset(f, 0, sizeof(*f));
    f->logger = functions->logger;
    f->free_memory = functions->freeMemory;
    f->env = functions->componentEnvironment;
    f->logging = loggingOn != fmi2False;
    if (instanceName != NULL) {
        strncpy(f->name, instanceName, sizeof(f->name) - 1);
    }
    pcs_default_calibration(&f->calib);
    pcs_fmu_start_values(&f->meas, &f->preview, &f->out);
    f->state = PCS_FMU_INSTANTIATED;
    return f;
}

void fmi2FreeInstance(fmi2Component c)
{
    pcs_fmu *f = (pcs_fmu *)c;
    if (!instance_ok(f)) {
        return;
    }
    pcs_free(&f->ws);
    f->free_memory(f);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    pcs_fmu *f = (pcs_fmu *)c;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!instance_ok(f) || f->state != PCS_FMU_INSTANTIATED || !isfinite(startTime)) {
        return fmi2Error;
    }
    f->t_start = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    pcs_fmu *f = (pcs_fmu *)c;
    if (!instance_ok(f) || f->state != PCS_FMU_INSTANTIATED) {
        return fmi2Error;
    }
    f->state = PCS_FMU_INITIALISING;
    return fmi2OK;
}

static fmi2Status init_controller(pcs_fmu *f)
{
    const int32_t rc = pcs_init(&f->ws, &f->calib);
    if (rc != PCS_STATUS_OK) {
        char msg[160];
        const int32_t bad = pcs_check_calibration(&f->calib);
        strcpy(msg, "pcs_init: ");
        strncat(msg, pcs_status_message(rc), 60);
        if (bad >= 0) {
            strcat(msg, "; field ");
            strncat(msg, pcs_calibration_field_name(bad), 60);
        }
        say(f, fmi2Error, "logStatusError", msg);
        return fmi2Error;
    }
    f->calib_dirty = 0;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    pcs_fmu *f = (pcs_fmu *)c;
    if (!instance_ok(f) || f->state != PCS_FMU_INITIALISING) {
        return fmi2Error;
    }
    if (init_controller(f) != fmi2OK) {
        f->state = PCS_FMU_FAILED;
        return fmi2Error;
    }
    f->t_next = f->t_start;
    f->t_now = f->t_start;
    f->n_samples = 0;
    f->state = PCS_FMU_RUNNING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    pcs_fmu *f = (pcs_fmu *)c;
    if (!instance_ok(f)) {
        return fmi2Error;
    }
    pcs_free(&f->ws);
    f->state = PCS_FMU_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    pcs_fmu *f = (pcs_fmu *)c;
    if (!instance_ok(f)) {
        return fmi2Error;
    }
    pcs_free(&f->ws);
    pcs_default_calibration(&f->calib);
    memset(&f->meas, 0, sizeof(f->meas));
    memset(&f->preview, 0, sizeof(f->preview));
    memset(&f->out, 0, sizeof(f->out));
    pcs_fmu_start_values(&f->meas, &f->preview, &f->out);
    f->t_start = 0.0;
    f->calib_dirty = 0;
    f->state = PCS_FMU_INSTANTIATED;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    pcs_fmu *f = (pcs_fmu *)c;
    size_t i;
    if (!instance_ok(f) || (nvr > 0 && (vr == NULL || value == NULL))) {
        return fmi2Error;
    }
    for (i = 0; i < nvr; ++i) {
        const pcs_fmu_var *v = var_of(f, vr[i], PCS_FMU_REAL, "fmi2GetReal: not a Real variable");
        if (v == NULL) {
            return fmi2Error;
        }
        {
            pcs_real x;
            memcpy(&x, field_address(f, v), sizeof(x));
            value[i] = (fmi2Real)x;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    pcs_fmu *f = (pcs_fmu *)c;
    size_t i;
    if (!instance_ok(f) || (nvr > 0 && (vr == NULL || value == NULL))) {
        return fmi2Error;
    }
    for (i = 0; i < nvr; ++i) {
        const pcs_fmu_var *v = var_of(f, vr[i], PCS_FMU_INTEGER, "fmi2GetInteger: not an Integer variable");
        int32_t x;
        if (v == NULL) {
            return fmi2Error;
        }
        memcpy(&x, field_address(f, v), sizeof(x));
        value[i] = (fmi2Integer)x;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    pcs_fmu *f = (pcs_fmu *)c;
    size_t i;
    if (!instance_ok(f) || (nvr > 0 && (vr == NULL || value == NULL))) {
        return fmi2Error;
    }
    for (i = 0; i < nvr; ++i) {
        const pcs_fmu_var *v = var_of(f, vr[i], PCS_FMU_REAL, "fmi2SetReal: not a Real variable");
        if (v == NULL || !settable(f, v)) {
            return fmi2Error;
        }
        {
            /* any value: pcs_step checks its inputs (in the float build, a value beyond float's range
               becomes +-inf by IEEE 754 conversion, which the checks reject) */
            const pcs_real x = (pcs_real)value[i];
            write_var(f, v, &x, sizeof(x));
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    pcs_fmu *f = (pcs_fmu *)c;
    size_t i;
    if (!instance_ok(f) || (nvr > 0 && (vr == NULL || value == NULL))) {
        return fmi2Error;
    }
    for (i = 0; i < nvr; ++i) {
        const pcs_fmu_var *v = var_of(f, vr[i], PCS_FMU_INTEGER, "fmi2SetInteger: not an Integer variable");
        int32_t x;
        if (v == NULL || !settable(f, v)) {
            return fmi2Error;
        }
        x = (int32_t)value[i];
        write_var(f, v, &x, sizeof(x));
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    (void)c;
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fmi2Error; /* no Boolean variables */
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    (void)c;
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fmi2Error; /* no String variables */
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    (void)c;
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    (void)c;
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fmi2Error;
}

/* Not supported (canGetAndSetFMUstate, canSerializeFMUstate, providesDirectionalDerivative,
   canInterpolateInputs, maxOutputDerivativeOrder 0, canRunAsynchronuously are false). */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    (void)c;
    (void)state;
    return fmi2Error;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    (void)c;
    (void)state;
    return fmi2Error;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    (void)c;
    (void)state;
    return fmi2Error;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    (void)c;
    (void)state;
    (void)size;
    return fmi2Error;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    (void)c;
    (void)state;
    (void)bytes;
    (void)size;
    return fmi2Error;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    (void)c;
    (void)bytes;
    (void)size;
    (void)state;
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[], size_t nUnknown,
                                        const fmi2ValueReference vKnown[], size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    (void)c;
    (void)vUnknown;
    (void)nUnknown;
    (void)vKnown;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)c;
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)c;
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    pcs_fmu *f = (pcs_fmu *)c;
    const double eps = 1e-9 * PCS_TS_S;
    double t_end;
    int n = 0;
    fmi2Status result = fmi2OK;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!instance_ok(f) || f->state != PCS_FMU_RUNNING) {
        return fmi2Error;
    }
    if (!isfinite(currentCommunicationPoint) || !isfinite(communicationStepSize) || communicationStepSize < 0.0 ||
        !isfinite(currentCommunicationPoint + communicationStepSize) ||
        fabs(currentCommunicationPoint + communicationStepSize - f->t_start) > 1e15 * PCS_TS_S) {
        say(f, fmi2Error, "logStatusError",
            "fmi2DoStep: the communication point or step is not finite, < 0, or beyond 1e15 control periods");
        return fmi2Error;
    }
    if (f->calib_dirty) {
        const int32_t bad = pcs_check_calibration(&f->calib);
        if (bad >= 0) { /* rejected: the running controller and its calibration stay as they were; the step runs */
            char msg[128];
            strcpy(msg, "tuned calibration rejected by pcs_init's rules, kept the previous one; field ");
            strncat(msg, pcs_calibration_field_name(bad), 40);
            say(f, fmi2Warning, "logStatusWarning", msg);
            pcs_get_calibration(&f->ws, &f->calib);
            f->calib_dirty = 0;
            result = fmi2Warning;
        } else if (init_controller(f) != fmi2OK) {
            f->state = PCS_FMU_FAILED;
            return fmi2Error;
        }
    }
    t_end = currentCommunicationPoint + communicationStepSize;
    /* every sample instant in [t, t + h); an instant the master skipped is taken now (late) */
    while (f->t_next < t_end - eps && n < 1000) {
        (void)pcs_step(&f->ws, &f->meas, &f->preview, &f->out);
        f->n_samples++;
        f->t_next = f->t_start + (double)f->n_samples * PCS_TS_S;
        n++;
    }
    if (f->t_next < t_end - eps) { /* a step of 1000 periods or more: the rest would see the same inputs */
        f->n_samples = (long)ceil((t_end - eps - f->t_start) / PCS_TS_S);
        f->t_next = f->t_start + (double)f->n_samples * PCS_TS_S;
    }
    f->t_now = t_end;
    return result;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    (void)c;
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    pcs_fmu *f = (pcs_fmu *)c;
    if (!instance_ok(f) || value == NULL || s != fmi2LastSuccessfulTime) {
        return fmi2Discard;
    }
    *value = f->t_now;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}
