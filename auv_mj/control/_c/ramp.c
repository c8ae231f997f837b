/* The environments' high-level drive between two agent commands, in C: the substeps of
 * auv_mj/envs/physics.py Physics.step with auv_mj/envs/actuation.py
 * ThrustVectorDrive._before_substep as the substep callback (the ramp's reference at
 * the end of each substep, ThrustVectorDrive.reference; the wrist servo at its own
 * rate, WristServo.apply), then mj_step, without entering Python. The Python drive is
 * the readable reference; tests/test_compiled_envs.py holds the two together. */
#include <math.h>

#include <mujoco/mujoco.h>

#include "common.h"
#include "servo.h"

/* Mirrored by auv_mj/run/compiled/ramp.py (ctypes). */
typedef struct {
  double theta0[3], theta1[3], rate[3]; /* the ramp: from, to (rad) and slope (rad/s) */
  double t0;                            /* s, the ramp's start */
  double period;                        /* s, its length (inf: hold theta1) */
  double h;                             /* s, the physics step */
  double home[3];                       /* wrist.home_theta() (rad) */
  int wrist_qpos[3], wrist_dof[3], wrist_ctrl[3];
} auv_ramp_t;

/* ThrustVectorDrive.reference(t): (theta, rate) for the substep starting at t. */
static void reference(const auv_ramp_t* r, double t, double theta[3], double rate[3]) {
  const double tau = t + r->h - r->t0;
  if (tau >= r->period - 1e-12) {
    const int moving = tau <= r->period + 1e-12;
    for (int i = 0; i < 3; i++) {
      theta[i] = r->theta1[i];
      rate[i] = moving ? r->rate[i] : 0.0;
    }
    return;
  }
  const double s = auv_pymax(tau, 0.0);
  for (int i = 0; i < 3; i++) {
    theta[i] = r->theta0[i] + r->rate[i] * s;
    rate[i] = r->rate[i];
  }
}

/* n substeps; returns the substeps taken (fewer when MuJoCo flagged the state
 * unstable: mjWARN_BADQPOS/BADQVEL/BADQACC counted up). */
AUV_EXPORT long auv_ramp_run(auv_servo_t* s, const mjModel* m, mjData* d, const auv_ramp_t* r,
                             long n) {
  const int bad0 = d->warning[mjWARN_BADQPOS].number + d->warning[mjWARN_BADQVEL].number +
                   d->warning[mjWARN_BADQACC].number;
  for (long k = 0; k < n; k++) {
    double ref[3], rate[3];
    reference(r, d->time, ref, rate);
    if (auv_servo_due(s, d->time)) {
      double meas[3], omega[3], v[3];
      for (int i = 0; i < 3; i++) {
        meas[i] = d->qpos[r->wrist_qpos[i]] + r->home[i];
        omega[i] = d->qvel[r->wrist_dof[i]];
      }
      auv_servo_step(s, ref, rate, meas, omega, NULL, NULL, v);
      for (int i = 0; i < 3; i++) d->ctrl[r->wrist_ctrl[i]] = v[i];
    }
    mj_step(m, d);
    const int bad = d->warning[mjWARN_BADQPOS].number + d->warning[mjWARN_BADQVEL].number +
                    d->warning[mjWARN_BADQACC].number;
    if (bad != bad0) return k + 1;
  }
  return n;
}

AUV_EXPORT long auv_ramp_size(void) { return (long)sizeof(auv_ramp_t); }
