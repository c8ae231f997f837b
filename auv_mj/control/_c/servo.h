/* The wrist servo in C: auv_mj/control/servo.py (ServoController.step and the
 * due rule of WristServo.apply) and auv_mj/control/drive.py (JointPD.apply). The
 * Python code is the readable reference; tests/test_compiled_servo.py holds them
 * together. */
#ifndef AUV_CONTROL_SERVO_H
#define AUV_CONTROL_SERVO_H

#include "common.h"

typedef struct auv_servo auv_servo_t;

/* A servo controller of three axes from the ServoController's derived constants (the
 * order is documented in servo.c, packed by auv_mj/run/compiled/servo.py); NULL when
 * ncfg does not match. Starts reset, with no update yet (WristServo._last = inf). */
AUV_EXPORT auv_servo_t* auv_servo_new(const double* cfg, int ncfg);
AUV_EXPORT void auv_servo_free(auv_servo_t* s);
/* WristServo.reset(): controller state zeroed, the next auv_servo_due is 1. */
AUV_EXPORT void auv_servo_reset(auv_servo_t* s);
/* WristServo.apply's rule: 1 when an update is due at time t (s) (a period has passed
 * since the last one, time went back, or there was none); then records t. */
AUV_EXPORT int auv_servo_due(auv_servo_t* s, double t);
/* ServoController.step: the armature voltages (V) into out; acc and load may be NULL
 * (no acceleration / load feed-forward). Returns the number of clamped axes. */
AUV_EXPORT int auv_servo_step(auv_servo_t* s, const double ref[3], const double rate_ref[3],
                              const double meas[3], const double omega[3],
                              const double* acc, const double* load, double out[3]);
/* The controller's state, for tests: lead[3], xi[3], iff[3], voltage[3], saturated[3]
 * (0/1), last update time (inf: none) = 16 doubles. */
AUV_EXPORT void auv_servo_state(const auv_servo_t* s, double out[16]);

/* JointPD.apply: voltages (V) into v_out from the reference (theta_ref, rate_ref) and
 * the measured joint angles and rates; cfg = [kp, kd, amps_per_nm, current_limit,
 * resistance, emf, supply_voltage]. */
AUV_EXPORT void auv_joint_pd(const double cfg[7], const double theta_ref[3],
                             const double rate_ref[3], const double theta[3],
                             const double rate[3], double v_out[3]);

#endif
