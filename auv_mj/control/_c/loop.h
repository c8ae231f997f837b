/* The scenario's control period in C: auv_mj/run/loop.py (_Loop.control and what it
 * calls: measure, _pull, _spin_lead, duct_rate, _command, _preview, _load_torque, the
 * drive's update) composed of the planner, servo, trim and channels units, and a run
 * function that steps the physics with it (mj_step from here: the loop never returns to
 * Python between its stops). The Python _Loop is the readable reference;
 * tests/test_compiled_loop.py holds the two together over whole scenarios.
 *
 * Frames and units as auv_mj/run/loop.py: world frame for MuJoCo's vectors, W (the
 * wrist base frame) for the planner, rad and rad/s, N and N m, SI throughout. */
#ifndef AUV_CONTROL_LOOP_H
#define AUV_CONTROL_LOOP_H

#include <mujoco/mujoco.h>

#include "channels.h"
#include "common.h"
#include "planner.h"
#include "servo.h"
#include "trim.h"

#define AUV_LOOP_MAX_GROUP 16

/* Everything the control period reads that is not a controller's own: model
 * addresses, switches and constants. Mirrored by auv_mj/run/compiled/loop.py (ctypes),
 * which fills it from a Python _Loop. */
typedef struct {
  /* model addresses */
  int hull_body, platform_body, centre_site, duct_site;
  int shaft_dof, screw_ctrl, free_dof; /* free_dof < 0: the hull is clamped */
  int shaft_moment; /* 1: the motor's speed is its moment row times qvel (the fast
                     * model, Simulator.shaft_speed); 0: qvel[shaft_dof] */
  int wrist_ctrl[3], wrist_qpos[3], wrist_dof[3], wrist_act[3];
  int n_group, group[AUV_LOOP_MAX_GROUP], prox[3];
  /* switches (0/1) */
  int servo_kind;    /* 1: the lead servo (WristDrive kind "servo"), 0: JointPD */
  int load_ff;       /* the S_m load feed-forward */
  int trim_on;       /* a TrimController runs */
  int spin_axis;     /* planner spin mode "axis" (1) or "paper" (0) */
  int duct_forces;   /* the duct's ring-wing force in the load feed-forward */
  int duct_torque;   /* the duct's water torque in the load feed-forward */
  int current_on;    /* the water moves: measure through it */
  int tow_on;        /* the towing carriage pulls */
  int yield_to_steering;
  int k_ctrl;        /* physics steps per control period */
  /* constants */
  double period;     /* control period (s) */
  double home[3];    /* wrist.home_theta() (rad) */
  double group_mass[AUV_LOOP_MAX_GROUP], group_total, prox_mass[3];
  double gravity[3];
  double body_wrist[9]; /* R_BODY_WRIST row-major */
  double max_lead;      /* rad, the trim's spin lead bound */
  double yield_current; /* fraction of the current limit */
  double current_limit; /* A */
  double supply_voltage; /* V, JointPD saturation count */
  double pd[7];         /* JointPD config (servo.h auv_joint_pd) */
  double tow_speed, tow_tau, tow_mass, cob[3];
  /* the buoyancy of what the load feed-forward's bodies displace ([hydro]
   * appendage_buoyancy, HydroHook.appendages): n_buoy of the group's bodies, each the
   * mass of water rho V (kg) at its centroid (body frame); buoy_total their sum; and
   * per proximal link (prox_buoy 0/1) the same */
  int n_buoy, buoy_body[AUV_LOOP_MAX_GROUP], prox_buoy[3];
  double buoy_mass[AUV_LOOP_MAX_GROUP], buoy_centroid[3 * AUV_LOOP_MAX_GROUP], buoy_total;
  double prox_buoy_mass[3], prox_buoy_centroid[9];
} auv_loop_cfg_t;

/* The loop's state after each control period, read by the Python side for the logged
 * rows (auv_mj/run/telemetry.py reads these names off a _Loop). */
typedef struct {
  double cmd[4];          /* the channels in effect (deg, deg, rpm, rpm) */
  double spin;            /* rad, commanded duct spin angle */
  double trim_angle, trim_rate, trim_accel;
  double reading[3];      /* roll (rad), roll rate (rad/s), surge (m/s) the trim read */
  double tow_force, tow_integral;
  long ticks, saturated_ticks;
  int drive_sat;          /* clamped wrist motors in the last period */
  int has_setpoint, has_trim_out;
  auv_setpoint_t setpoint;
  auv_trim_out_t trim_out;
  long frozen_steps;      /* consecutive steps up to now in which the constraint solver
                           * made no iteration (run.health's frozen-solver check) */
} auv_loop_state_t;

typedef struct auv_loop auv_loop_t;

/* A loop over the given units (borrowed: the caller keeps them alive and frees them
 * after the loop). trim may be NULL when cfg->trim_on is 0, servo NULL when
 * cfg->servo_kind is 0. P, I: the packed force model (layout.h) of the hook, for the
 * current and the duct's forces. NULL on bad input. */
AUV_EXPORT auv_loop_t* auv_loop_new(const auv_loop_cfg_t* cfg, auv_planner_t* planner,
                                    auv_servo_t* servo, auv_trim_t* trim,
                                    auv_channels_t* channels, const double* P, const int* I);
AUV_EXPORT void auv_loop_free(auv_loop_t* L);
/* The state: a pointer into the loop (valid until auv_loop_free); the Python side sets
 * it once from the _Loop it continues (ticks, spin, trim state, tow integral). */
AUV_EXPORT auv_loop_state_t* auv_loop_state(auv_loop_t* L);
/* One control period at d->time (_Loop.control without the guidance update, which the
 * Python side runs first when due). */
AUV_EXPORT void auv_loop_control(auv_loop_t* L, const mjModel* m, mjData* d);
/* Physics steps k .. stop - 1 (step indices), running the control period before each
 * step j > k with j % k_ctrl == 0 (the one before step k is the caller's). Returns the
 * step index reached: stop, or earlier when MuJoCo flagged the state unstable
 * (mjWARN_BADQPOS, BADQVEL, BADQACC counted up), right after that step. */
AUV_EXPORT long auv_loop_run(auv_loop_t* L, const mjModel* m, mjData* d, long k, long stop);

#endif
