/* What fmu/native_builder.py generates per FMU (model_data.c): the body's data and its variable
 * table, one entry per value reference, in the order of shellbody.fmu.variables.body_variables. */
#ifndef SHELLBODY_MODEL_TABLE_H
#define SHELLBODY_MODEL_TABLE_H

#include <math.h>

#include "body_model.h"

/* This body's data is internal to the binary, whatever flags built it (fmpy's CMake passes none):
 * it binds to its own definitions, not to another shell FMU's of the same names that a host loaded
 * into the global scope first (body_model.c hides the body model's functions likewise). */
#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility push(hidden)
#endif

typedef enum {
    ROLE_INPUT,        /* index: into the inputs (per interface F, M, dF, dM, ddF, ddM) */
    ROLE_PARAMETER,    /* index: into BodyModel.params */
    ROLE_SUBSTEPS,
    ROLE_KINEMATIC,    /* index: 13 i + (x, y, z, qw, qx, qy, qz, vx, vy, vz, wx, wy, wz) */
    ROLE_ACCELERATION, /* index: 6 i + (ax, ay, az, alphax, alphay, alphaz) */
    ROLE_KINETIC, ROLE_STRAIN, ROLE_POTENTIAL,
    ROLE_MODAL,        /* index: mode */
    ROLE_FRAME_POSE,   /* index: x, y, z, qw, qx, qy, qz */
    ROLE_PROBE,        /* index: probe */
    ROLE_MOBILITY,     /* index: row (acceleration) * 6 ni + column (load) */
    ROLE_SENSITIVITY,  /* index: probe * 6 ni + column (load): d(probe)/d(load) */
    ROLE_LOAD_AGE      /* t - t_set, through which a rate input acts */
} Role;

typedef struct {
    const char *name;
    char causality;    /* 'i' input, 'p' parameter, 'o' output, 'l' local */
    char variability;  /* 'c' continuous, 'f' fixed, 't' tunable */
    char type;         /* 'R' Real, 'I' Integer */
    Role role;
    int index;
    double start;
    double min, max;   /* the FMI range (-HUGE_VAL, HUGE_VAL: none) */
} VarInfo;

extern const BodyData BODY;
extern const VarInfo VARS[];
extern const int N_VARS;
extern const char MODEL_GUID[];   /* also the key of this body's serialized states */
extern const char MODEL_NAME[];
extern const double ELASTIC_ROTATION_LIMIT;   /* rad: the linear elastic model's validity */
extern const double SOUTHWELL, STIFFENING_LIMIT;   /* a spin's missed stiffening (reduction/validity.py) */
extern const double INERTIA_LIMIT;   /* inertia an attached frame's stiffening leaves (validity.inertia_left) */
extern const double SENSITIVITY_STEP;   /* a probe's central differences, of the largest load (variables.py) */

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility pop
#endif

#endif
