/* Shared by the compiled control loop (auv_mj/control/_c). Compiled with
 * -ffp-contract=off -fno-fast-math (auv_mj/plant/native.py): one rounding per
 * operation, as in Python, so that the C code can repeat the Python reference's
 * arithmetic to the bit where it performs the same operations in the same order. */
#ifndef AUV_CONTROL_COMMON_H
#define AUV_CONTROL_COMMON_H

#if defined(_WIN32)
#define AUV_EXPORT __declspec(dllexport)
#else
#define AUV_EXPORT __attribute__((visibility("default")))
#endif

#include <math.h>

#define AUV_CTL_PI 3.14159265358979323846
#define AUV_CTL_TWO_PI (2.0 * AUV_CTL_PI)

/* Python's max(a, b) / min(a, b) for floats: a unless b is strictly larger/smaller. */
static inline double auv_pymax(double a, double b) { return b > a ? b : a; }
static inline double auv_pymin(double a, double b) { return b < a ? b : a; }

/* Python's float x % y (Objects/floatobject.c float_rem): the sign of y. */
static inline double auv_py_mod(double x, double y) {
  double mod = fmod(x, y);
  if (mod != 0.0 || isnan(mod)) {
    if ((y < 0.0) != (mod < 0.0)) mod += y;
  } else {
    mod = copysign(0.0, y);
  }
  return mod;
}

/* auv_mj.base.frames.cross: out = a x b, each component as the Python forms it. */
static inline void auv_cross3(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

/* A command law of the mission time tau (s): out = (delta_r, delta_d, spin) in rad
 * (the planner's Command), or, for the governor's look-ahead, (delta_r, delta_d,
 * spin rate in rad/s) (the planner's Preview). */
typedef void (*auv_command_fn)(void* ctx, double tau, double out[3]);

#endif
