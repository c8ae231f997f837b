/* The roll trim in C: auv_mj/control/trim.py, operation for operation (see trim.h).
 *
 * DuctTorqueModel: operating_point, net_torque, sensitivity, trim_spin (with its
 * quantized key), _scan and _illinois. TrimController: reset, update, track. The force
 * model's functions are hydro.c's kernels (hydro_kernels.h) on the packed coefficients
 * P, I of auv_mj/plant/hydro_hook.py (layout.h): the very functions the hook applies.
 *
 * The configuration cfg (AUV_TRIM_NCFG doubles, packed by
 * auv_mj/run/compiled/trim.py:trim_config) holds the trim's own constants, already
 * derived in Python so that they are the same doubles as TrimController's:
 *
 *    0  kp           TrimGains.kp (N m/rad)
 *    1  ki           TrimGains.ki (N m/(rad s))
 *    2  kd           TrimGains.kd (N m s/rad)
 *    3  feedforward  TrimGains.feedforward (1 or 0)
 *    4  max_spin     TrimController._max = max_spin_rpm * RPM (rad/s)
 *    5  ff_max       TrimController._ff_max = min(ff_range_rpm, max_spin_rpm) * RPM (rad/s)
 *    6  max_accel    TrimController._amax = max_accel_rpm_s * RPM (rad/s^2)
 *    7  bandwidth    TrimGains.bandwidth (rad/s)
 *    8  min_flow     TrimGains.min_flow (m/s)
 *    9  period       TrimController.period (s)
 *   10  lift_damping DuctTorqueModel._lift_damping (N m s/rad per m/s of V_x)
 *   11  skin_k       PlantCoefficients.duct_skin_k (the nozzle's skin torque constant)
 *   12  duct_radius  PlantCoefficients.duct_radius (m)
 *   13  scan_step    DuctTorqueModel.scan_step (rad/s)
 *   14  n_quantum    trim._N_QUANTUM (rev/s), the key's grid of the screw speed
 *   15  u_quantum    trim._U_QUANTUM (m/s), the key's grid of the surge speed
 *
 * The screw's advance speed, density and disk area come from P (ONE_MINUS_W, RHO,
 * DISK_AREA: the same doubles as (1 - w), c.rho and c.screw_disk_area; the glue checks
 * that P belongs to the trim's coefficients).
 *
 * Where the results are not bit-identical to Python: only inside the force model, in
 * BSeriesScrew._outer_star (numpy's complex matmul against hydro.c's loop; the screw
 * outside quadrant 1: reversing, or water from astern). Every operation here is a
 * Python operation repeated in the same order, on IEEE doubles, with libm's functions.
 *
 * The Python trim_spin caches its result on the quantized key (an LRU of pure
 * memoization: the result is a function of the key alone); this version recomputes,
 * so no state is shared between calls and the object is safe to read from several
 * threads (auv_duct_* take a const object). */
#include "trim.h"

#include <math.h>
#include <stdlib.h>

#include "hydro_kernels.h"
#include "layout.h"

enum {
#define X(name, n) TP_##name, TP_##name##_LAST = TP_##name + (n) - 1,
  AUV_PRM_LAYOUT(X)
#undef X
  TP_COUNT
};

enum {
  C_KP, C_KI, C_KD, C_FEEDFORWARD, C_MAX_SPIN, C_FF_MAX, C_MAX_ACCEL, C_BANDWIDTH,
  C_MIN_FLOW, C_PERIOD, C_LIFT_DAMPING, C_SKIN_K, C_DUCT_RADIUS, C_SCAN_STEP,
  C_N_QUANTUM, C_U_QUANTUM, AUV_TRIM_NCFG
};

#define TRIM_MEMO 256 /* memo slots (a few hundred keys cover a run's speeds) */

/* _illinois's defaults */
#define ILLINOIS_TOL 1e-9
#define ILLINOIS_MAX_ITER 60

struct auv_trim {
  double cfg[AUV_TRIM_NCFG];
  const double* P; /* the caller's packed coefficients (kept alive by the caller) */
  const int* I;
  /* TrimController's state */
  double integral;        /* rad s */
  double integral_before; /* the integral before this period's integration (track) */
  double spin_rate;       /* rad/s, the output filter's state */
  auv_trim_out_t last;
  /* The controller's memo of trim_spin (Python's LRU cache, direct-mapped): pure
   * memoization of a function of the quantized key, so the results are the same
   * with or without it. Only auv_trim_update uses it (the auv_duct_* read-outs stay
   * const and recompute). */
  struct {
    long long kn, ku;
    double max_spin;
    double out[3];
    int valid;
  } memo[TRIM_MEMO];
};

/* ---- DuctTorqueModel ------------------------------------------------------------- */

/* DuctTorqueModel.operating_point: (T, Q, V_x) at n_rev (rev/s), u (m/s). */
static void operating_point(const auv_trim_t* t, double n_rev, double u, double* T,
                            double* Q, double* vx) {
  const double* P = t->P;
  const double rho = P[TP_RHO];
  const double va = P[TP_ONE_MINUS_W] * u; /* BSeriesScrew.advance_speed: (1 - w) u */
  auv_k_thrust_torque(P, t->I, n_rev, va, rho, T, Q);
  *vx = auv_k_disk_axial_flow(*T, va, rho, P[TP_DISK_AREA]);
}

/* The closure f of trim_spin: q_d(om) - Q at the key's operating point (Q, vx). */
static double net(const auv_trim_t* t, double Q, double vx, double om) {
  return auv_k_duct_fin_torque(t->P, t->I, Q, vx, om) - Q;
}

/* DuctTorqueModel.sensitivity(axial_flow, spin): D = dq_d/dOmega (N m s/rad, < 0). */
static double sensitivity(const auv_trim_t* t, double axial_flow, double spin) {
  const double vx = auv_pymax(axial_flow, 0.0);
  const double wr = spin * t->cfg[C_DUCT_RADIUS];
  const double s = sqrt(vx * vx + wr * wr);
  const double skin = s > 0.0 ? t->cfg[C_SKIN_K] * (s + wr * wr / s) : 0.0;
  return -(t->cfg[C_LIFT_DAMPING] * vx + skin);
}

/* _illinois(f, a, fa, b, fb): a root in [a, b] (fa fb <= 0), Illinois regula falsi. */
static double illinois(const auv_trim_t* t, double Q, double vx, double a, double fa,
                       double b, double fb) {
  if (fa == 0.0) return a;
  if (fb == 0.0) return b;
  double c = b;
  for (int it = 0; it < ILLINOIS_MAX_ITER; it++) {
    const double c_new = (a * fb - b * fa) / (fb - fa);
    const double fc = net(t, Q, vx, c_new);
    const double step = fabs(c_new - c);
    c = c_new;
    if (fc == 0.0 || step < ILLINOIS_TOL) return c;
    if (fc * fb < 0.0) {
      a = b;
      fa = fb;
    } else {
      fa *= 0.5;
    }
    b = c;
    fb = fc;
  }
  return c;
}

/* DuctTorqueModel._scan: the root nearest 0 by an outward scan (alternating sides,
 * + first), or the scanned point of the smallest |residual| (saturated).
 * out = (Omega, residual, saturated). */
static void scan(const auv_trim_t* t, double Q, double vx, double max_spin, double out[3]) {
  const double f0 = net(t, Q, vx, 0.0);
  if (f0 == 0.0) {
    out[0] = 0.0;
    out[1] = 0.0;
    out[2] = 0.0;
    return;
  }
  double best_abs = fabs(f0), best_om = 0.0, best_f = f0;
  const double step = t->cfg[C_SCAN_STEP];
  /* int(math.ceil(max_spin / scan_step)); a non-finite ratio (Python raises) or one
   * beyond a long scans nothing here */
  const double ratio = ceil(max_spin / step);
  const long steps = (ratio >= 0.0 && ratio < 1e15) ? (long)ratio : 0;
  double prev_om[2] = {0.0, 0.0}, prev_f[2] = {f0, f0}; /* [0]: sgn +1, [1]: sgn -1 */
  for (long k = 1; k <= steps; k++) {
    for (int side = 0; side < 2; side++) {
      const double sgn = side == 0 ? 1.0 : -1.0;
      const double om = sgn * auv_pymin((double)k * step, max_spin);
      const double fo = net(t, Q, vx, om);
      if (fabs(fo) < best_abs) {
        best_abs = fabs(fo);
        best_om = om;
        best_f = fo;
      }
      const double a = prev_om[side], fa = prev_f[side];
      if (fa * fo <= 0.0) {
        const double root = illinois(t, Q, vx, a, fa, om, fo);
        out[0] = root;
        out[1] = net(t, Q, vx, root);
        out[2] = 0.0;
        return;
      }
      prev_om[side] = om;
      prev_f[side] = fo;
    }
  }
  out[0] = best_om;
  out[1] = best_f;
  out[2] = 1.0;
}

/* DuctTorqueModel.trim_spin: solved at the key's grid point (n, u rounded to the
 * quanta, half to even like Python's round(); nearbyint in the default rounding mode),
 * so that the result depends on the key alone, as the Python cache makes it. */
static void trim_spin(const auv_trim_t* t, double n_rev, double u, double max_spin,
                      double out[3]) {
  const double n_q = nearbyint(n_rev / t->cfg[C_N_QUANTUM]) * t->cfg[C_N_QUANTUM];
  const double u_q = nearbyint(u / t->cfg[C_U_QUANTUM]) * t->cfg[C_U_QUANTUM];
  double T, Q, vx;
  operating_point(t, n_q, u_q, &T, &Q, &vx);
  scan(t, Q, vx, max_spin, out);
}

/* trim_spin through the controller's memo (keyed by the quantized n and u and the
 * range; keys too large for an integer go straight to trim_spin). */
static void trim_spin_memo(auv_trim_t* t, double n_rev, double u, double max_spin,
                           double out[3]) {
  const double kn = nearbyint(n_rev / t->cfg[C_N_QUANTUM]);
  const double ku = nearbyint(u / t->cfg[C_U_QUANTUM]);
  if (!(fabs(kn) < 1e15 && fabs(ku) < 1e15)) { /* NaN too */
    trim_spin(t, n_rev, u, max_spin, out);
    return;
  }
  const long long a = (long long)kn, b = (long long)ku;
  const unsigned long long h = ((unsigned long long)a * 1000003ULL) ^ (unsigned long long)b;
  __typeof__(t->memo[0])* e = &t->memo[h % TRIM_MEMO];
  if (e->valid && e->kn == a && e->ku == b && e->max_spin == max_spin) {
    out[0] = e->out[0];
    out[1] = e->out[1];
    out[2] = e->out[2];
    return;
  }
  trim_spin(t, n_rev, u, max_spin, out);
  e->kn = a;
  e->ku = b;
  e->max_spin = max_spin;
  e->out[0] = out[0];
  e->out[1] = out[1];
  e->out[2] = out[2];
  e->valid = 1;
}

/* ---- TrimController ------------------------------------------------------------- */

AUV_EXPORT auv_trim_t* auv_trim_new(const double* cfg, int ncfg, const double* P,
                                    const int* I) {
  if (ncfg != AUV_TRIM_NCFG || cfg == NULL || P == NULL || I == NULL) return NULL;
  auv_trim_t* t = calloc(1, sizeof *t); /* (the memo starts empty) */
  if (t == NULL) return NULL;
  for (int i = 0; i < AUV_TRIM_NCFG; i++) t->cfg[i] = cfg[i];
  t->P = P;
  t->I = I;
  auv_trim_reset(t);
  return t;
}

AUV_EXPORT void auv_trim_free(auv_trim_t* t) { free(t); }

/* TrimController.reset: zero the integrator and the output filter. */
AUV_EXPORT void auv_trim_reset(auv_trim_t* t) {
  t->integral = 0.0;
  t->integral_before = 0.0;
  t->spin_rate = 0.0;
  const auv_trim_out_t zero = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0};
  t->last = zero;
}

/* TrimController.update (docstring there): one period's spin rate and acceleration. */
AUV_EXPORT void auv_trim_update(auv_trim_t* t, double roll, double roll_rate, double n_rev,
                                double u, int hold, int saturated, auv_trim_out_t* out) {
  const double* g = t->cfg;
  const double max = g[C_MAX_SPIN], amax = g[C_MAX_ACCEL], ki = g[C_KI];
  double ff = 0.0, residual = 0.0;
  int ff_sat = 0;
  if (g[C_FEEDFORWARD] != 0.0) {
    double r[3];
    trim_spin_memo(t, n_rev, u, g[C_FF_MAX], r);
    ff = r[0];
    residual = r[1];
    ff_sat = r[2] != 0.0;
  }
  double T, Q, vx;
  operating_point(t, n_rev, u, &T, &Q, &vx);
  const double D = sensitivity(t, auv_pymax(vx, g[C_MIN_FLOW]), 0.0);
  const double tau = -(g[C_KP] * roll + ki * t->integral + g[C_KD] * roll_rate);
  const double fb = tau / D;
  const double raw = ff + fb;
  const double target = auv_pymin(auv_pymax(raw, -max), max);
  const int clamped = target != raw;
  /* Conditional integration: not while the clamp holds the target against the
   * direction the integral would push it; not while the spin is slowed downstream and
   * the integral would push it further the same way. */
  t->integral_before = t->integral;
  const int further = saturated && -ki * roll / D * target > 0.0;
  if (!hold && !further && !(clamped && roll * (raw - target) > 0.0)) {
    t->integral += roll * g[C_PERIOD];
    if (ki > 0.0) {
      const double bound = 2.0 * max * fabs(D) / ki;
      t->integral = auv_pymin(auv_pymax(t->integral, -bound), bound);
    }
  }
  const double w = g[C_BANDWIDTH], Tp = g[C_PERIOD];
  const double om = t->spin_rate, om_d = t->last.spin_accel;
  const double jerk = w * w * (target - om) - 2.0 * w * om_d;
  double acc;
  if (hold) /* yield: slow the spin down at the acceleration limit */
    acc = om != 0.0 ? -copysign(auv_pymin(amax, fabs(om) / Tp), om) : 0.0;
  else
    acc = om_d + jerk * Tp;
  const int limited = hold || fabs(acc) > amax;
  acc = auv_pymin(auv_pymax(acc, -amax), amax);
  t->spin_rate = om + acc * Tp; /* the state at the next update */
  const auv_trim_out_t o = {om, acc, ff, fb, target, residual,
                            clamped || limited || ff_sat};
  t->last = o;
  if (out != NULL) *out = o;
}

/* TrimController.track: restart the output filter from the measured spin rate (rad/s),
 * its acceleration from zero, and undo this period's integration. */
AUV_EXPORT void auv_trim_track(auv_trim_t* t, double rate, auv_trim_out_t* out) {
  t->integral = t->integral_before;
  t->spin_rate = rate;
  t->last.spin_rate = rate;
  t->last.spin_accel = 0.0;
  t->last.saturated = 1;
  if (out != NULL) *out = t->last;
}

AUV_EXPORT void auv_duct_operating_point(const auv_trim_t* t, double n_rev, double u,
                                         double out[3]) {
  operating_point(t, n_rev, u, &out[0], &out[1], &out[2]);
}

AUV_EXPORT void auv_duct_trim_spin(const auv_trim_t* t, double n_rev, double u,
                                   double max_spin, double out[3]) {
  trim_spin(t, n_rev, u, max_spin, out);
}

/* Not in trim.h (for the tests and logging): out = (integral (rad s), the integral
 * before the last update's integration, the filter's spin rate (rad/s)). */
AUV_EXPORT void auv_trim_state(const auv_trim_t* t, double out[3]);
AUV_EXPORT void auv_trim_state(const auv_trim_t* t, double out[3]) {
  out[0] = t->integral;
  out[1] = t->integral_before;
  out[2] = t->spin_rate;
}

/* DuctTorqueModel.net_torque(n_rev, u, spin): q_d(Omega) - Q (N m) with the duct
 * spinning at spin (rad/s); not in trim.h (for the tests). */
AUV_EXPORT double auv_duct_net_torque(const auv_trim_t* t, double n_rev, double u,
                                      double spin);
AUV_EXPORT double auv_duct_net_torque(const auv_trim_t* t, double n_rev, double u,
                                      double spin) {
  double T, Q, vx;
  operating_point(t, n_rev, u, &T, &Q, &vx);
  return net(t, Q, vx, spin);
}

/* DuctTorqueModel.sensitivity; not in trim.h (for the tests). */
AUV_EXPORT double auv_duct_sensitivity(const auv_trim_t* t, double axial_flow, double spin);
AUV_EXPORT double auv_duct_sensitivity(const auv_trim_t* t, double axial_flow, double spin) {
  return sensitivity(t, axial_flow, spin);
}
