/* The roll trim in C: auv_mj/control/trim.py (DuctTorqueModel.operating_point,
 * sensitivity, trim_spin with its outward scan and Illinois root; TrimController.update
 * and track). The force model's functions are hydro.c's (hydro_kernels.h), on the packed
 * coefficients of auv_mj/plant/hydro_hook.py. The Python code is the readable
 * reference; tests/test_compiled_trim.py holds them together. */
#ifndef AUV_CONTROL_TRIM_H
#define AUV_CONTROL_TRIM_H

#include "common.h"

typedef struct auv_trim auv_trim_t;

/* trim.TrimOutput, field for field. */
typedef struct {
  double spin_rate;
  double spin_accel;
  double feedforward;
  double feedback;
  double target;
  double residual;
  int saturated;
} auv_trim_out_t;

/* A trim controller from a flat configuration (TrimGains, the period and the duct
 * model's constants; the order is documented in trim.c, packed by
 * auv_mj/run/compiled/trim.py) and the packed force model P, I (layout.h; the caller
 * keeps them alive). NULL when ncfg does not match. Starts reset. */
AUV_EXPORT auv_trim_t* auv_trim_new(const double* cfg, int ncfg, const double* P,
                                    const int* I);
AUV_EXPORT void auv_trim_free(auv_trim_t* t);
AUV_EXPORT void auv_trim_reset(auv_trim_t* t);
/* TrimController.update(roll, roll_rate, n_rev, u, hold=, saturated=) */
AUV_EXPORT void auv_trim_update(auv_trim_t* t, double roll, double roll_rate, double n_rev,
                                double u, int hold, int saturated, auv_trim_out_t* out);
/* TrimController.track(rate) */
AUV_EXPORT void auv_trim_track(auv_trim_t* t, double rate, auv_trim_out_t* out);
/* DuctTorqueModel.operating_point(n_rev, u): out = (T, Q, V_x). */
AUV_EXPORT void auv_duct_operating_point(const auv_trim_t* t, double n_rev, double u,
                                         double out[3]);
/* DuctTorqueModel.trim_spin(n_rev, u, max_spin): (Omega, residual, saturated). */
AUV_EXPORT void auv_duct_trim_spin(const auv_trim_t* t, double n_rev, double u,
                                   double max_spin, double out[3]);

#endif
