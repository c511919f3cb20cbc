/* Written by `python -m hpamd_fmu.variable_table` from hpamd_fmu/variable_table.py (the
 * one definition of the variable layout): do not edit. */

#ifndef HPAMD_VARIABLES_H
#define HPAMD_VARIABLES_H

#include "hpamd_core.h"

/* HPAMDController: dimensions, then groups in value-reference order. */
enum { HPAMD_CONTROLLER_DIM_SENSORS, HPAMD_CONTROLLER_DIM_FORCES, HPAMD_CONTROLLER_NDIMS };
enum { HPAMD_CONTROLLER_SENSOR, HPAMD_CONTROLLER_FORCE, HPAMD_CONTROLLER_GAIN, HPAMD_CONTROLLER_FORCE_LIMIT, HPAMD_CONTROLLER_COMMAND_GAIN, HPAMD_CONTROLLER_DT, HPAMD_CONTROLLER_DELAY, HPAMD_CONTROLLER_STEP, HPAMD_CONTROLLER_NGROUPS };
extern const hpamd_layout hpamd_controller_layout;

/* HPAMDStructure: dimensions, then groups in value-reference order. */
enum { HPAMD_STRUCTURE_DIM_AMDS, HPAMD_STRUCTURE_DIM_OUTPUTS, HPAMD_STRUCTURE_DIM_SENSED, HPAMD_STRUCTURE_NDIMS };
enum { HPAMD_STRUCTURE_FORCE, HPAMD_STRUCTURE_GROUND, HPAMD_STRUCTURE_OUTPUT, HPAMD_STRUCTURE_ALPHA, HPAMD_STRUCTURE_MASS, HPAMD_STRUCTURE_COUPLING, HPAMD_STRUCTURE_END_STOPS, HPAMD_STRUCTURE_STROKE_LIMIT, HPAMD_STRUCTURE_SENSED, HPAMD_STRUCTURE_NGROUPS };
extern const hpamd_layout hpamd_structure_layout;

/* HPAMDGroundMotion: dimensions, then groups in value-reference order. */
enum { HPAMD_GROUND_MOTION_DIM_SAMPLES, HPAMD_GROUND_MOTION_NDIMS };
enum { HPAMD_GROUND_MOTION_OUTPUT, HPAMD_GROUND_MOTION_SCALE, HPAMD_GROUND_MOTION_NGROUPS };
extern const hpamd_layout hpamd_ground_motion_layout;

#endif
