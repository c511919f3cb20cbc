/* Written by `python -m hpamd_fmu.variable_table` from hpamd_fmu/variable_table.py (the
 * one definition of the variable layout): do not edit. */

#include "hpamd_variables.h"

static const hpamd_group controller_groups[HPAMD_CONTROLLER_NGROUPS] = {
    {"sensor", HPAMD_REAL, HPAMD_INPUT, HPAMD_CONTINUOUS, 1, {HPAMD_CONTROLLER_DIM_SENSORS, -1}},
    {"force", HPAMD_REAL, HPAMD_OUTPUT, HPAMD_DISCRETE, 1, {HPAMD_CONTROLLER_DIM_FORCES, -1}},
    {"gain", HPAMD_REAL, HPAMD_PARAMETER, HPAMD_TUNABLE, 1, {HPAMD_CONTROLLER_DIM_FORCES, HPAMD_CONTROLLER_DIM_SENSORS}},
    {"force_limit", HPAMD_REAL, HPAMD_PARAMETER, HPAMD_TUNABLE, 1, {HPAMD_CONTROLLER_DIM_FORCES, -1}},
    {"command_gain", HPAMD_REAL, HPAMD_PARAMETER, HPAMD_TUNABLE, 4, {HPAMD_CONTROLLER_DIM_FORCES, HPAMD_CONTROLLER_DIM_FORCES}},
    {"dt", HPAMD_REAL, HPAMD_PARAMETER, HPAMD_FIXED, 1, {-1, -1}},
    {"delay", HPAMD_REAL, HPAMD_PARAMETER, HPAMD_FIXED, 1, {-1, -1}},
    {"step", HPAMD_REAL, HPAMD_PARAMETER, HPAMD_FIXED, 1, {-1, -1}},
};
const hpamd_layout hpamd_controller_layout = {HPAMD_CONTROLLER_NDIMS, HPAMD_CONTROLLER_NGROUPS, controller_groups};

static const hpamd_group structure_groups[HPAMD_STRUCTURE_NGROUPS] = {
    {"force", HPAMD_REAL, HPAMD_INPUT, HPAMD_CONTINUOUS, 1, {HPAMD_STRUCTURE_DIM_AMDS, -1}},
    {"ground", HPAMD_REAL, HPAMD_INPUT, HPAMD_CONTINUOUS, 1, {-1, -1}},
    {"output", HPAMD_REAL, HPAMD_OUTPUT, HPAMD_CONTINUOUS, 1, {HPAMD_STRUCTURE_DIM_OUTPUTS, -1}},
    {"alpha", HPAMD_REAL, HPAMD_PARAMETER, HPAMD_FIXED, 1, {HPAMD_STRUCTURE_DIM_AMDS, -1}},
    {"mass", HPAMD_REAL, HPAMD_PARAMETER, HPAMD_FIXED, 1, {HPAMD_STRUCTURE_DIM_AMDS, -1}},
    {"coupling", HPAMD_STRING, HPAMD_PARAMETER, HPAMD_FIXED, 1, {HPAMD_STRUCTURE_DIM_AMDS, -1}},
    {"end_stops", HPAMD_BOOLEAN, HPAMD_PARAMETER, HPAMD_FIXED, 1, {-1, -1}},
    {"stroke_limit", HPAMD_REAL, HPAMD_PARAMETER, HPAMD_FIXED, 1, {HPAMD_STRUCTURE_DIM_AMDS, -1}},
    {"sensed", HPAMD_REAL, HPAMD_OUTPUT, HPAMD_CONTINUOUS, 1, {HPAMD_STRUCTURE_DIM_SENSED, -1}},
    {"storey_force", HPAMD_REAL, HPAMD_OUTPUT, HPAMD_CONTINUOUS, 1, {HPAMD_STRUCTURE_DIM_STOREYS, -1}},
    {"ductility", HPAMD_REAL, HPAMD_OUTPUT, HPAMD_CONTINUOUS, 1, {HPAMD_STRUCTURE_DIM_STOREYS, -1}},
    {"hysteretic_energy", HPAMD_REAL, HPAMD_OUTPUT, HPAMD_CONTINUOUS, 1, {HPAMD_STRUCTURE_DIM_STOREYS, -1}},
};
const hpamd_layout hpamd_structure_layout = {HPAMD_STRUCTURE_NDIMS, HPAMD_STRUCTURE_NGROUPS, structure_groups};

static const hpamd_group ground_motion_groups[HPAMD_GROUND_MOTION_NGROUPS] = {
    {"output", HPAMD_REAL, HPAMD_OUTPUT, HPAMD_DISCRETE, 1, {-1, -1}},
    {"scale", HPAMD_REAL, HPAMD_PARAMETER, HPAMD_TUNABLE, 1, {-1, -1}},
};
const hpamd_layout hpamd_ground_motion_layout = {HPAMD_GROUND_MOTION_NDIMS, HPAMD_GROUND_MOTION_NGROUPS, ground_motion_groups};
