/* One row of the time series in C: auv_mj/run/telemetry.py's _Sampler.row, for the
 * compiled closed loop (loop.h). The Python sampler is the readable reference (the
 * Python loop logs with it); tests/test_compiled_row.py and tests/test_compiled_loop.py
 * hold the two together to the bit.
 *
 * The row reads the mjData, the model's constants (below) and the loop's state (the
 * set-point, the commands, the trim's output, the drive's saturation count, the spin,
 * the towing force) and writes the sampler's columns in its order: the base columns
 * (time ... current_z_m_s, AUV_ROW_BASE of them), the hydrodynamic hook's force terms
 * (copied from its terms array, layout.h), and the towing force at its column. The
 * guidance columns (between the force terms and the towing force) stay Python's.
 *
 * Frames and units as the sampler: world frame, W for the wrist, angles in degrees
 * where the column name says so, SI otherwise. */
#ifndef AUV_CONTROL_ROW_H
#define AUV_CONTROL_ROW_H

#include <mujoco/mujoco.h>

#include "common.h"
#include "loop.h"
#include "planner.h"

#define AUV_ROW_BASE 77       /* base columns, t_s .. current_z_m_s */
#define AUV_ROW_MAX_FORCES 64 /* force-term columns the configuration holds */

/* The model's addresses and constants the row reads. Mirrored by
 * auv_mj/run/compiled/loop.py (RowConfig), filled from a _Sampler and its simulator. */
typedef struct {
  int hull_body, platform_body;
  int free_dof;         /* < 0: the hull is clamped (velocities read 0) */
  int distal[2];        /* bodies of WRIST_DISTAL[1], WRIST_DISTAL[2] (legs 2, 3) */
  int yoke_body, screw_body; /* < 0 (fast model): no drive loop, its closure reads 0 */
  int wrist_qpos[3], wrist_dof[3], wrist_motor[3], wrist_act[3];
  int screw_motor, screw_dof; /* the screw motor's actuator; the screw hinge's dof */
  int shaft_dof;        /* Simulator._vadr[SHAFT_JOINT] */
  int fast;             /* 1: the fast model (Simulator.shaft_speed, screw_motor_torque) */
  int screw_actadr;     /* fast model: the screw motor's activation slot */
  int current_on;       /* the environment's current is switched on */
  int n_force;          /* force-term columns, each terms[force_slot[k]] */
  int calls_slot;       /* terms[calls_slot] == 0: no hook call yet, every term NaN */
  int force_slot[AUV_ROW_MAX_FORCES];
  int tow_col;          /* the column of tow_force_n, or -1 */
  int ncols;            /* the row's length (the guidance columns included) */
  double home[3];       /* wrist.home_theta() (rad) */
  double gear;          /* servo gear ratio (WristDrive's motor torque at the joint) */
  double screw_kv;      /* fast model: the screw servo's gain, actuator_gainprm[0] */
  double rest_rate;     /* AxisPlaneError.rest_rate (1/s) */
  double body_wrist[9]; /* R_BODY_WRIST, row-major */
  double v0[6];         /* wrist.v(I) rows 1 and 2: legs 2 and 3's platform-joint axes */
  /* before the first control period (no set-point): the _Loop's */
  double ref_angles[3]; /* _Loop.ref_angles (rad) */
  double R_ref[9];      /* _Loop.R_ref, row-major */
  double theta_ref[3];  /* _Loop.planner.theta (rad) */
} auv_row_cfg_t;

typedef struct auv_row auv_row_t;

/* A row reader over a loop's state (borrowed: valid while the loop lives), the loop's
 * planner (for the achieved pose's kappa), the packed force model (for the current)
 * and the hook's terms array (may be NULL when cfg->n_force is 0). NULL on bad input. */
AUV_EXPORT auv_row_t* auv_row_new(const auv_row_cfg_t* cfg, const auv_loop_state_t* st,
                                  const auv_planner_t* planner, const double* P,
                                  const int* I, const double* terms);
AUV_EXPORT void auv_row_free(auv_row_t* r);
/* Write one row of d's state into out (cfg->ncols doubles; the guidance columns are
 * left as they are). Returns the number of non-finite values among the columns that
 * must be finite (the base columns and the towing force; the force terms and the
 * guidance may be NaN). Advances the axis error's plane (AxisPlaneError's state). */
AUV_EXPORT int auv_row_fill(auv_row_t* r, const mjData* d, double* out);
/* AxisPlaneError.normal: get (set = 0) or set (set = 1) it; *has = 0 for None. */
AUV_EXPORT void auv_row_plane(auv_row_t* r, int set, double normal[3], int* has);

#endif
