/* The wrist's kinematics and set-point planner in C: auv_mj/kinematics/wrist.py
 * (SphericalWrist.ik, constraint_matrices), auv_mj/kinematics/kernels.py
 * (orientation_fast, precess_fast, jacobian_from_matrices, kappa_from_matrices) and
 * auv_mj/control/planner.py (WristPlanner: limit, plan, the TimeScaling governor and
 * its _Preview). The Python code is the readable reference; tests/test_compiled_planner.py
 * holds the two together. */
#ifndef AUV_CONTROL_PLANNER_H
#define AUV_CONTROL_PLANNER_H

#include "common.h"

typedef struct auv_planner auv_planner_t;

/* One control instant's set-points: planner.Setpoint, field for field (R and
 * R_desired row-major 3x3; flags 0/1). */
typedef struct {
  double t;
  double theta[3];
  double rate[3];
  double accel[3];
  double R[9];
  double R_desired[9];
  double axis_rate[3];
  double condition;
  int tilt_limited;
  int dexterity_limited;
  int rate_limited;
  int branch_reset;
  double mission_time;
  double speed;
} auv_setpoint_t;

/* A planner from a flat configuration (the order is documented in planner.c and
 * packed by auv_mj/run/compiled/planner.py from a WristPlanner); NULL when ncfg does
 * not match or malloc fails. It starts as WristPlanner.reset(theta0) with the cfg's
 * theta0. */
AUV_EXPORT auv_planner_t* auv_planner_new(const double* cfg, int ncfg);
AUV_EXPORT void auv_planner_free(auv_planner_t* p);
/* WristPlanner.reset(theta) */
AUV_EXPORT void auv_planner_reset(auv_planner_t* p, const double theta[3]);
/* WristPlanner.mission_time(t) and .speed (the pace to the next set-point) */
AUV_EXPORT double auv_planner_mission_time(const auv_planner_t* p, double t);
AUV_EXPORT double auv_planner_speed(const auv_planner_t* p);
/* WristPlanner.plan(t, command, preview): preview may be NULL (no preview). */
AUV_EXPORT void auv_planner_plan(auv_planner_t* p, double t, auv_command_fn command,
                                 void* command_ctx, auv_command_fn preview,
                                 void* preview_ctx, auv_setpoint_t* out);
/* kernels.jacobian_fast(wrist, theta, R): J row-major; returns 1 (J untouched) at a
 * parallel singularity, 0 otherwise. */
AUV_EXPORT int auv_planner_jacobian(const auv_planner_t* p, const double theta[3],
                                    const double R[9], double J[9]);

#endif
