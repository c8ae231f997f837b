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

#define AUV_CTL_PI 3.14159265358979323846
#define AUV_CTL_TWO_PI (2.0 * AUV_CTL_PI)

/* Python's max(a, b) / min(a, b) for floats: a unless b is strictly larger/smaller. */
static inline double auv_pymax(double a, double b) { return b > a ? b : a; }
static inline double auv_pymin(double a, double b) { return b < a ? b : a; }

/* A command law of the mission time tau (s): out = (delta_r, delta_d, spin) in rad
 * (the planner's Command), or, for the governor's look-ahead, (delta_r, delta_d,
 * spin rate in rad/s) (the planner's Preview). */
typedef void (*auv_command_fn)(void* ctx, double tau, double out[3]);

#endif
