/* The wrist's kinematics and set-point planner in C (planner.h): the C twin of
 *
 *   auv_mj/kinematics/wrist.py    SphericalWrist.ik, constraint_matrices, tilt,
 *                                 tilt_torsion, from_tilt_torsion
 *   auv_mj/base/frames.py         wrap_closed
 *   auv_mj/kinematics/kernels.py  orientation_fast, precess_fast,
 *                                 jacobian_from_matrices, kappa_from_matrices,
 *                                 jacobian_fast
 *   auv_mj/control/planner.py     WristPlanner (reset, mission_time, desired,
 *                                 _soft_saturate, _ik, limit, plan, _bound, _advance),
 *                                 TimeScaling.cap, _Preview
 *
 * The Python code is the readable reference; every function here repeats its
 * arithmetic operation for operation, in the same order (compiled with
 * -ffp-contract=off -fno-fast-math: one rounding per operation, as in Python; math.*
 * is this process's libm), so that the results are the same to the bit. The places
 * where that needs care:
 *
 *   - math.hypot is not libm's hypot but CPython's own vector_norm (Modules/
 *     mathmodule.c); py_hypot repeats it.
 *   - from_tilt_torsion's two 3x3 products are scalar sums in index order in the
 *     Python (wrist._mat3; numpy's matmul would go through BLAS, whose rounding
 *     depends on the build and the CPU); mat3_mul repeats them.
 *   - Python's float %, max()/min() of two floats, numpy's np.round (rint), np.clip
 *     and ndarray.max() (NaN-propagating) have their own small helpers below.
 *
 * Frames and units as the Python: orientations R are the platform (duct) frame P in
 * the wrist base frame W, row-major 3x3; angles in rad, times in s, rates in rad/s,
 * accelerations in rad/s^2.
 *
 * Configuration (auv_planner_new; packed by auv_mj/run/compiled/planner.py,
 * planner_config, from a WristPlanner), AUV_PLANNER_NCFG = 31 doubles:
 *
 *   0  a1              wrist.alpha1 (rad), proximal link arc  } for the record: the
 *   1  a2              wrist.alpha2 (rad), distal link arc    } C uses s1, c1, ca2
 *   2  s1              sin(alpha1), as the wrist holds it (wrist._s1)
 *   3  c1              cos(alpha1) (wrist._c1)
 *   4  ca2             cos(alpha2) (wrist._ca2)
 *   5  mode            wrist.mode, +1 or -1 (the working-mode root)
 *   6  max_tilt        wrist.max_tilt (rad)
 *   7  cos_eta[3]      math.cos of wrist.ETA (wrist._COS_ETA), 7..9
 *   10 sin_eta[3]      math.sin of wrist.ETA (wrist._SIN_ETA), 10..12
 *   13 reach_tol       the IK's slack on C_i^2 <= A_i^2 + B_i^2 (wrist._REACH_TOL)
 *   14 spin_mode       0: "axis", 1: "paper"
 *   15 max_condition   the dexterity guard's bound on kappa
 *   16 step            h (s), the differencing step (the control period)
 *   17 max_rate        rad/s (may be inf)
 *   18 max_accel       rad/s^2 (may be inf)
 *   19 soft_zone       rad, width of the smooth approach to max_tilt
 *   20 clip            the feed-forward's clip, times max_rate / max_accel
 *   21 governed        1: TimeScaling governor, 0: none (22..27 then unused)
 *   22 rate_fraction   TimeScaling.rate_fraction
 *   23 accel_fraction  TimeScaling.accel_fraction
 *   24 brake_fraction  TimeScaling.brake_fraction
 *   25 horizon_s       TimeScaling.horizon_s (s of mission time)
 *   26 sample_s        TimeScaling.sample_s (s of mission time)
 *   27 min_speed       TimeScaling.min_speed
 *   28 theta0[3]       the angles the branch rule starts from (WristPlanner._prev),
 *                      28..30 (rad)
 *
 * Where the Python raises: SphericalWrist.ik's UnreachableError is the return value
 * -1 of wrist_ik (limit() catches it as the Python does). The two places the Python
 * would let an exception out are made total, see limit() (tilt 0 unreachable: not
 * possible for a valid wrist) and preview_update (a non-finite mission time: Python's
 * math.floor raises; here the look-ahead is skipped). Neither arises from finite
 * commands.
 *
 * No global mutable state: everything lives in the auv_planner_t (malloc'd, one per
 * planner; the look-ahead rows are its only other allocation). The command and
 * preview callbacks are called synchronously, in the Python's order and with its
 * arguments, and never stored: in auv_planner_plan, command(tau), command(tau + h),
 * then command(tau - h) unless the last set-point is the point behind; governed, the
 * look-ahead (at its start, or when it fell behind: command(k dt) for the two samples
 * behind tau; then for each new sample up to tau + horizon, command(k dt) without a
 * preview, else preview(k dt) and preview((k - 1/2) dt)); in "paper" spin mode
 * command(tau) once more for R_desired. Mission times may be negative (tau - h at
 * the start, the samples behind). */
#include "planner.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define AUV_PLANNER_NCFG 31
#define BISECTIONS 30 /* planner._BISECTIONS */

typedef struct {
  double R[9];     /* the limited orientation */
  double theta[3]; /* its IK by the branch rule */
  int tilt_lim;
  int dex_lim;
  int reset;
  double kappa; /* nan without the guard */
} limit_t;

struct auv_planner {
  /* wrist (SphericalWrist) */
  double a1, a2, s1, c1, ca2, mode, max_tilt, ce[3], se[3], reach_tol;
  double sign; /* -mode: the sign of B_ii in the working mode (WristPlanner._sign) */
  /* WristPlanner */
  int paper;
  double max_condition, step, max_rate, max_accel, soft_zone, clip;
  /* TimeScaling */
  int governed;
  double rate_fraction, accel_fraction, brake_fraction, horizon, sample, min_speed;
  /* WristPlanner state */
  double prev[3];                   /* _prev */
  int has_last;                     /* _last is not None */
  double last_tau, last_R[9], last_theta[3];
  double lag, speed, speed_rate;    /* lag, speed, _speed_rate */
  /* _Preview state */
  int pv_has_j;                     /* j is not None */
  long long pv_j;
  double pv_theta[2][3];            /* the last two solved samples */
  double pv_spin;
  long pv_lo, pv_hi, pv_short, pv_size;
  double* rows;                     /* 3 rows of pv_size: tau_j, cap_j, max|theta'_j| */
};

/* ---------------------------------------------------------------------------------
 * Python's arithmetic helpers
 * --------------------------------------------------------------------------------- */


/* frames.wrap_closed: an angle (rad) to (-pi, pi]. */
static double wrap_closed(double x) {
  double r = AUV_CTL_PI - auv_py_mod(AUV_CTL_PI - x, AUV_CTL_TWO_PI);
  if (r <= -AUV_CTL_PI) r += AUV_CTL_TWO_PI; /* rounding of the modulo */
  return r;
}

/* math.hypot(x, y): CPython's vector_norm (Modules/mathmodule.c, 3.10+) for n = 2,
 * which is not libm's hypot (CPython's is correctly rounded in nearly all cases,
 * libm's within an ulp). Lossless scaling, exact squares (fma(), as CPython 3.12+;
 * 3.10-3.11 split the factors instead, exact as well), a compensated sum and one
 * differential correction of the square root. The test holds it to the running
 * Python's math.hypot bit for bit. */
typedef struct {
  double hi, lo;
} dl_t;

static dl_t dl_mul(double x, double y) {
  dl_t r;
  r.hi = x * y;
  r.lo = fma(x, y, -r.hi);
  return r;
}

static dl_t dl_fast_sum(double a, double b) {
  dl_t r;
  r.hi = a + b;
  r.lo = (a - r.hi) + b;
  return r;
}

static double py_hypot(double x0, double y0) {
  double vec[2] = {fabs(x0), fabs(y0)};
  double max = 0.0;
  int found_nan = 0;
  for (int i = 0; i < 2; i++) {
    found_nan |= isnan(vec[i]);
    if (vec[i] > max) max = vec[i];
  }
  if (isinf(max)) return max;
  if (found_nan) return NAN;
  if (max == 0.0) return max;
  int max_e;
  frexp(max, &max_e);
  if (max_e < -1023) { /* subnormal max: as CPython, rescale by DBL_MIN and recurse */
    const double dbl_min = 2.2250738585072014e-308;
    return dbl_min * py_hypot(vec[0] / dbl_min, vec[1] / dbl_min);
  }
  double scale = ldexp(1.0, -max_e);
  double csum = 1.0, frac1 = 0.0, frac2 = 0.0, x, h;
  dl_t pr, sm;
  for (int i = 0; i < 2; i++) {
    x = vec[i] * scale;
    pr = dl_mul(x, x);
    sm = dl_fast_sum(csum, pr.hi);
    csum = sm.hi;
    frac1 += pr.lo;
    frac2 += sm.lo;
  }
  h = sqrt(csum - 1.0 + (frac1 + frac2));
  pr = dl_mul(-h, h);
  sm = dl_fast_sum(csum, pr.hi);
  csum = sm.hi;
  frac1 += pr.lo;
  frac2 += sm.lo;
  x = csum - 1.0 + (frac1 + frac2);
  h += x / (2.0 * h);
  return h / scale;
}

/* max(abs(x) for x in v) (Python's max: the first of equals, NaN never replaces). */
static double py_absmax3(const double v[3]) {
  double m = fabs(v[0]);
  m = auv_pymax(m, fabs(v[1]));
  m = auv_pymax(m, fabs(v[2]));
  return m;
}

/* np.abs(v).max(): NaN if any is NaN. */
static double np_absmax3(const double v[3]) {
  double m = fabs(v[0]);
  for (int i = 1; i < 3; i++) {
    double a = fabs(v[i]);
    if (isnan(m)) break;
    if (isnan(a) || a > m) m = a;
  }
  return m;
}

/* ndarray.max() / .min() over n > 0 values: NaN-propagating. */
static double np_max(const double* v, long n) {
  double m = v[0];
  for (long i = 1; i < n && !isnan(m); i++)
    if (isnan(v[i]) || v[i] > m) m = v[i];
  return m;
}

/* np.clip(x, lo, hi) for one element: NaN kept (numpy's _NPY_CLIP). */
static double np_clip(double x, double lo, double hi) {
  double m = isnan(x) ? x : (x > lo ? x : lo);
  return isnan(m) ? m : (m < hi ? m : hi);
}

/* ---------------------------------------------------------------------------------
 * Rotations (frames, wrist, kernels)
 * --------------------------------------------------------------------------------- */

/* wrist._mat3: a @ b for 3x3 (row-major), c_ij = a_i0 b_0j + a_i1 b_1j + a_i2 b_2j
 * left to right, one rounding per operation. out must not alias a or b. */
static void mat3_mul(const double a[9], const double b[9], double out[9]) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      out[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
}

/* frames.rot_z / rot_y */
static void rot_z(double angle, double R[9]) {
  double c = cos(angle), s = sin(angle);
  double v[9] = {c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0};
  memcpy(R, v, sizeof v);
}

static void rot_y(double angle, double R[9]) {
  double c = cos(angle), s = sin(angle);
  double v[9] = {c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c};
  memcpy(R, v, sizeof v);
}

/* wrist.from_tilt_torsion: rot_z(a) @ rot_y(psi) @ rot_z(b) (left to right). */
static void from_tilt_torsion(double a, double psi, double b, double R[9]) {
  double za[9], yp[9], zb[9], m[9];
  rot_z(a, za);
  rot_y(psi, yp);
  rot_z(b, zb);
  mat3_mul(za, yp, m);
  mat3_mul(m, zb, R);
}

/* wrist.tilt: the angle (rad) between the duct axis R z and z_W. */
static double tilt(const double R[9]) { return atan2(py_hypot(R[2], R[5]), R[8]); }

/* wrist.tilt_torsion: R = Rz(a) Ry(psi) Rz(b), out = (a, psi, b). */
static void tilt_torsion(const double R[9], double out[3]) {
  double s_psi = py_hypot(R[2], R[5]);
  double psi = atan2(s_psi, R[8]);
  out[1] = psi;
  if (s_psi < 1e-14) {
    out[0] = 0.0;
    out[2] = R[8] > 0.0 ? atan2(R[3], R[0]) : atan2(R[1], -R[0]);
    return;
  }
  out[0] = atan2(R[5], R[2]);
  out[2] = atan2(R[7], -R[6]);
}

/* kernels.orientation_fast: the platform orientation in W for pan delta_r, tilt
 * delta_d and spin about the duct's own axis (rad; paper eq. 3.5). */
static void orientation_fast(double delta_r, double delta_d, double spin, double R[9]) {
  double ca = cos(delta_r), sa = sin(delta_r);
  double cd = cos(delta_d), sd = sin(delta_d);
  double cs = cos(spin), ss = sin(spin);
  double casd = ca * sd, sasd = sa * sd;
  double m00 = ca * cd, m01 = -sa * cs - casd * ss, m02 = sa * ss - casd * cs;
  double m10 = sa * cd, m11 = ca * cs - sasd * ss, m12 = -ca * ss - sasd * cs;
  double m20 = sd, m21 = cd * ss, m22 = cd * cs;
  double v[9] = {m22, -m21, -m20, -m12, m11, m10, -m02, m01, m00};
  memcpy(R, v, sizeof v);
}

/* kernels.precess_fast: rot_z(D) @ R, rows 0 and 1 elementwise. out may not alias R. */
static void precess_fast(const double R[9], double D, double out[9]) {
  double c = cos(D), s = sin(D);
  for (int j = 0; j < 3; j++) {
    out[j] = c * R[j] - s * R[3 + j];
    out[3 + j] = s * R[j] + c * R[3 + j];
    out[6 + j] = R[6 + j];
  }
}

/* ---------------------------------------------------------------------------------
 * Wrist kinematics
 * --------------------------------------------------------------------------------- */

/* SphericalWrist.ik(R, prev): the closed-form IK; prev NULL: the working-mode roots
 * wrapped to (-pi, pi]; else each leg's root nearest prev_i, unwrapped. Returns 0, or
 * -1 when a leg cannot reach R (UnreachableError; out untouched). out may alias prev. */
static int wrist_ik(const auv_planner_t* p, const double R[9], const double* prev,
                    double out[3]) {
  double r00 = R[0], r01 = R[1], r10 = R[3], r11 = R[4], r20 = R[6], r21 = R[7];
  double s1 = p->s1, c1 = p->c1, ca2 = p->ca2, mode = p->mode;
  double res[3];
  for (int i = 0; i < 3; i++) {
    double ce = p->ce[i], se = p->se[i];
    double vx = r00 * ce + r01 * se;
    double vy = r10 * ce + r11 * se;
    double vz = r20 * ce + r21 * se;
    double A = s1 * vx;
    double B = s1 * vy;
    double C = ca2 - c1 * vz;
    double rho2 = A * A + B * B;
    if (C * C > rho2 + p->reach_tol) return -1;
    double rho = sqrt(rho2);
    double ratio = rho == 0.0 ? 1.0 : auv_pymax(-1.0, auv_pymin(1.0, C / rho));
    double phi = atan2(B, A);
    double delta = acos(ratio);
    double root = phi + mode * delta; /* working-mode root */
    if (prev == NULL) {
      res[i] = wrap_closed(root);
    } else {
      double pv = prev[i];
      double d1 = wrap_closed(root - pv);
      double d2 = wrap_closed(phi - mode * delta - pv);
      res[i] = pv + (fabs(d2) < fabs(d1) ? d2 : d1);
    }
  }
  memcpy(out, res, sizeof res);
  return 0;
}

/* SphericalWrist.constraint_matrices: rows of A (w_i x v_i, row-major) and the
 * diagonal b of B ((u x w_i) . v_i) of A omega = B thetadot. */
static void constraint_matrices(const auv_planner_t* p, const double th[3],
                                const double R[9], double A[9], double b[3]) {
  double r00 = R[0], r01 = R[1], r10 = R[3], r11 = R[4], r20 = R[6], r21 = R[7];
  double s1 = p->s1, c1 = p->c1;
  for (int i = 0; i < 3; i++) {
    double ce = p->ce[i], se = p->se[i];
    double vx = r00 * ce + r01 * se;
    double vy = r10 * ce + r11 * se;
    double vz = r20 * ce + r21 * se;
    double wx = s1 * cos(th[i]), wy = s1 * sin(th[i]), wz = c1;
    A[3 * i] = wy * vz - wz * vy;
    A[3 * i + 1] = wz * vx - wx * vz;
    A[3 * i + 2] = wx * vy - wy * vx;
    b[i] = wx * vy - wy * vx;
  }
}

/* kernels.jacobian_from_matrices: J = A^-1 diag(b) row-major; returns 1 (J untouched)
 * when |det A| <= 1e-12 (a parallel singularity), else 0. */
static int jacobian_from_matrices(const double A[9], const double b[3], double J[9]) {
  double a00 = A[0], a01 = A[1], a02 = A[2];
  double a10 = A[3], a11 = A[4], a12 = A[5];
  double a20 = A[6], a21 = A[7], a22 = A[8];
  double c00 = a11 * a22 - a12 * a21, c01 = a12 * a20 - a10 * a22,
         c02 = a10 * a21 - a11 * a20;
  double c10 = a21 * a02 - a22 * a01, c11 = a22 * a00 - a20 * a02,
         c12 = a20 * a01 - a21 * a00;
  double c20 = a01 * a12 - a02 * a11, c21 = a02 * a10 - a00 * a12,
         c22 = a00 * a11 - a01 * a10;
  double det = a00 * c00 + a01 * c01 + a02 * c02;
  if (!(fabs(det) > 1e-12)) return 1;
  double b0 = b[0] / det, b1 = b[1] / det, b2 = b[2] / det;
  double v[9] = {c00 * b0, c10 * b1, c20 * b2, c01 * b0, c11 * b1,
                 c21 * b2, c02 * b0, c12 * b1, c22 * b2};
  memcpy(J, v, sizeof v);
  return 0;
}

/* kernels.kappa_from_matrices: kappa = cond_2(J) from the eigenvalues of J^T J
 * (trigonometric method); inf at a singularity. */
static double kappa_from_matrices(const double A[9], const double b[3]) {
  double J[9];
  if (jacobian_from_matrices(A, b, J)) return INFINITY;
  double j00 = J[0], j01 = J[1], j02 = J[2], j10 = J[3], j11 = J[4], j12 = J[5],
         j20 = J[6], j21 = J[7], j22 = J[8];
  double m00 = j00 * j00 + j10 * j10 + j20 * j20;
  double m11 = j01 * j01 + j11 * j11 + j21 * j21;
  double m22 = j02 * j02 + j12 * j12 + j22 * j22;
  double m01 = j00 * j01 + j10 * j11 + j20 * j21;
  double m02 = j00 * j02 + j10 * j12 + j20 * j22;
  double m12 = j01 * j02 + j11 * j12 + j21 * j22;
  double q = (m00 + m11 + m22) / 3.0;
  if (!(q > 0.0)) return INFINITY;
  double p1 = m01 * m01 + m02 * m02 + m12 * m12;
  double d0 = m00 - q, d1 = m11 - q, d2 = m22 - q;
  double p2 = d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * p1;
  if (p2 <= pow(1e-15 * q, 2.0)) return 1.0; /* Python's ** 2 is libm pow */
  double pp = sqrt(p2 / 6.0);
  double detB = (d0 * (d1 * d2 - m12 * m12) - m01 * (m01 * d2 - m12 * m02) +
                 m02 * (m01 * m12 - d1 * m02)) /
                (pp * pp * pp);
  double phi = acos(auv_pymax(-1.0, auv_pymin(1.0, 0.5 * detB))) / 3.0;
  double lmax = q + 2.0 * pp * cos(phi);
  double lmin = q + 2.0 * pp * cos(phi + AUV_CTL_TWO_PI / 3.0);
  if (!(lmin > 1e-12 * lmax)) return INFINITY;
  return sqrt(lmax / lmin);
}

/* ---------------------------------------------------------------------------------
 * WristPlanner: orientation and limits
 * --------------------------------------------------------------------------------- */

/* WristPlanner.desired(delta_r, delta_d, spin): the orientation before the limits. */
static void desired(const auv_planner_t* p, const double cmd[3], double R[9]) {
  if (!p->paper) {
    orientation_fast(cmd[0], cmd[1], cmd[2], R);
  } else {
    double R0[9];
    orientation_fast(cmd[0], cmd[1], 0.0, R0);
    precess_fast(R0, cmd[2], R);
  }
}

/* WristPlanner._soft_saturate: R1 = R with its tilt compressed smoothly towards
 * max_tilt above max_tilt - soft_zone; returns tilt_limited. */
static int soft_saturate(const auv_planner_t* p, const double R[9], double R1[9]) {
  double psi = tilt(R);
  double w = p->soft_zone;
  double start = p->max_tilt - w;
  if (psi <= start) {
    memcpy(R1, R, 9 * sizeof(double));
    return 0;
  }
  double tt[3];
  tilt_torsion(R, tt);
  double limited = w > 0.0 ? start + w * tanh((tt[1] - start) / w) : start;
  from_tilt_torsion(tt[0], limited, tt[2], R1);
  return 1;
}

/* WristPlanner._ik: the branch rule's IK; with kappa_on, the working-mode check (the
 * working-mode root on the turn nearest prev when the nearest root is not it) and
 * kappa, else reset 0 and kappa nan. Returns -1 when unreachable. theta must not
 * alias prev. */
static int branch_ik(const auv_planner_t* p, const double R[9], const double prev[3],
                     int kappa_on, double theta[3], int* reset, double* kappa) {
  if (wrist_ik(p, R, prev, theta)) return -1;
  if (!kappa_on) {
    *reset = 0;
    *kappa = NAN;
    return 0;
  }
  double A[9], b[3];
  constraint_matrices(p, theta, R, A, b);
  int rs = !(b[0] * p->sign > 0.0 && b[1] * p->sign > 0.0 && b[2] * p->sign > 0.0);
  if (rs) {
    double root[3];
    if (wrist_ik(p, R, NULL, root)) return -1;
    for (int i = 0; i < 3; i++)
      theta[i] = root[i] + AUV_CTL_TWO_PI * rint((prev[i] - root[i]) / AUV_CTL_TWO_PI);
    constraint_matrices(p, theta, R, A, b);
  }
  *reset = rs;
  *kappa = kappa_from_matrices(A, b);
  return 0;
}

/* WristPlanner.limit(R, prev, guard): the soft tilt limit, the IK from prev and (with
 * guard, or when the IK fails) the dexterity guard's bisection of the tilt. */
static void limit(const auv_planner_t* p, const double R[9], const double prev[3],
                  int guard, limit_t* out) {
  double R1[9], theta[3] = {0.0, 0.0, 0.0}, kappa;
  int reset = 0;
  int tilt_lim = soft_saturate(p, R, R1);
  if (branch_ik(p, R1, prev, guard, theta, &reset, &kappa)) {
    reset = 0; /* not expected after the saturation: bisect like a singularity */
    kappa = INFINITY;
  }
  out->tilt_lim = tilt_lim;
  if (!(kappa > p->max_condition)) { /* within the bound, or nan (no guard) */
    memcpy(out->R, R1, sizeof R1);
    memcpy(out->theta, theta, sizeof theta);
    out->dex_lim = 0;
    out->kappa = kappa;
    out->reset = reset;
    return;
  }
  /* The dexterity guard: the largest tilt at this azimuth and spin within the bound. */
  double tt[3];
  tilt_torsion(R1, tt);
  double lo = 0.0, hi = tt[1];
  int found = 0;
  for (int n = 0; n < BISECTIONS; n++) {
    double mid = 0.5 * (lo + hi);
    double Rm[9], th[3], k;
    int rs = 0;
    from_tilt_torsion(tt[0], mid, tt[2], Rm);
    if (branch_ik(p, Rm, prev, 1, th, &rs, &k)) k = INFINITY;
    if (k <= p->max_condition) {
      lo = mid;
      found = 1;
      memcpy(out->R, Rm, sizeof Rm);
      memcpy(out->theta, th, sizeof th);
      out->kappa = k;
      out->reset = rs;
    } else {
      hi = mid;
    }
  }
  if (!found) { /* Python: "pragma: no cover", tilt 0 is within the bound */
    double th[3], k;
    int rs = 0;
    from_tilt_torsion(tt[0], 0.0, tt[2], out->R);
    if (branch_ik(p, out->R, prev, 1, th, &rs, &k)) {
      /* Python would raise UnreachableError here (impossible for a valid wrist: tilt
       * 0 is reachable): hold the previous angles, report a singular pose. */
      memcpy(th, prev, sizeof th);
      k = INFINITY;
      rs = 0;
    }
    memcpy(out->theta, th, sizeof th);
    out->kappa = k;
    out->reset = rs;
  }
  out->dex_lim = 1;
}

/* ---------------------------------------------------------------------------------
 * The governor: TimeScaling.cap, _Preview.update, WristPlanner._bound and _advance
 * --------------------------------------------------------------------------------- */

/* TimeScaling.cap: the largest pace (<= 1) at which dtheta/dtau = d and
 * d^2theta/dtau^2 = dd ask at most the rate and curvature fractions of the joints. */
static double gov_cap(const auv_planner_t* p, const double d[3], const double dd[3]) {
  double rate = py_absmax3(d);
  double curv = py_absmax3(dd);
  double out = 1.0;
  if (rate * out > p->rate_fraction * p->max_rate) out = p->rate_fraction * p->max_rate / rate;
  if (curv * out * out > p->accel_fraction * p->max_accel)
    out = sqrt(p->accel_fraction * p->max_accel / curv);
  return out;
}

/* _Preview.reset */
static void preview_reset(auv_planner_t* p) {
  p->pv_has_j = 0;
  p->pv_j = 0;
  p->pv_spin = 0.0;
  p->pv_lo = p->pv_hi = 0;
  p->pv_short = 0;
}

/* _Preview.update(tau, theta0, command, preview): extends the grid of look-ahead
 * samples to tau + horizon and drops those at or behind tau; the samples ahead are
 * rows [pv_lo, pv_hi). */
static void preview_update(auv_planner_t* p, double tau, const double theta0[3],
                           auv_command_fn command, void* cctx, auv_command_fn preview,
                           void* pctx) {
  double dt = p->sample;
  double* rows0 = p->rows;
  double* rows1 = p->rows + p->pv_size;
  double* rows2 = p->rows + 2 * p->pv_size;
  double f0 = floor(tau / dt), f1 = ceil((tau + p->horizon) / dt);
  if (!(fabs(f0) < 4e18 && fabs(f1) < 4e18)) return; /* Python: math.floor raises */
  long long first = (long long)f0 + 1;
  long long last = (long long)f1 + 1;
  double cmd[3], R[9];
  limit_t L;
  if (!p->pv_has_j || p->pv_j < first - 1) { /* start, or fallen behind the grid */
    preview_reset(p);
    double prev[3];
    memcpy(prev, theta0, sizeof prev);
    for (long long k = first - 2; k <= first - 1; k++) {
      command(cctx, (double)k * dt, cmd);
      desired(p, cmd, R);
      limit(p, R, prev, 0, &L);
      memcpy(prev, L.theta, sizeof prev);
      memcpy(p->pv_theta[k - (first - 2)], prev, sizeof prev);
      p->pv_spin = cmd[2];
      p->pv_j = k;
    }
    p->pv_has_j = 1;
  }
  while (p->pv_j < last) {
    long long k = p->pv_j + 1;
    if (preview == NULL) {
      command(cctx, (double)k * dt, cmd);
    } else {
      double pv[3], mid[3];
      preview(pctx, (double)k * dt, pv);
      preview(pctx, ((double)k - 0.5) * dt, mid);
      p->pv_spin += dt * mid[2];
      cmd[0] = pv[0];
      cmd[1] = pv[1];
      cmd[2] = p->pv_spin;
    }
    desired(p, cmd, R);
    limit(p, R, p->pv_theta[1], 0, &L);
    const double* th = L.theta;
    const double* a = p->pv_theta[0];
    const double* b = p->pv_theta[1];
    double d[3], dd[3];
    for (int c = 0; c < 3; c++) { /* at sample k - 1 */
      d[c] = (th[c] - a[c]) / (2.0 * dt);
      dd[c] = (th[c] - 2.0 * b[c] + a[c]) / (dt * dt);
    }
    if (p->pv_hi == p->pv_size) { /* compact */
      long n = p->pv_hi - p->pv_lo;
      memmove(rows0, rows0 + p->pv_lo, (size_t)n * sizeof(double));
      memmove(rows1, rows1 + p->pv_lo, (size_t)n * sizeof(double));
      memmove(rows2, rows2 + p->pv_lo, (size_t)n * sizeof(double));
      p->pv_lo = 0;
      p->pv_hi = n;
      if (n == p->pv_size) { /* cannot happen: the rows hold 2 horizons + 8; Python
                              * would raise IndexError. Drop the oldest. */
        p->pv_short -= rows1[0] < 1.0;
        memmove(rows0, rows0 + 1, (size_t)(n - 1) * sizeof(double));
        memmove(rows1, rows1 + 1, (size_t)(n - 1) * sizeof(double));
        memmove(rows2, rows2 + 1, (size_t)(n - 1) * sizeof(double));
        p->pv_hi = n - 1;
      }
    }
    rows0[p->pv_hi] = (double)(k - 1) * dt;
    double cap = gov_cap(p, d, dd);
    rows1[p->pv_hi] = cap;
    p->pv_short += cap < 1.0;
    rows2[p->pv_hi] = py_absmax3(d);
    p->pv_hi += 1;
    memcpy(p->pv_theta[0], b, 3 * sizeof(double));
    memcpy(p->pv_theta[1], th, 3 * sizeof(double));
    p->pv_j = k;
  }
  while (p->pv_lo < p->pv_hi && rows0[p->pv_lo] <= tau) {
    p->pv_short -= rows1[p->pv_lo] < 1.0;
    p->pv_lo += 1;
  }
}

/* WristPlanner._bound: the governor's bound on the pace and its braking rate (1/s). */
static void gov_bound(auv_planner_t* p, double tau, const double theta[3], const double d[3],
                      const double dd[3], auv_command_fn command, void* cctx,
                      auv_command_fn preview, void* pctx, double* bound_out,
                      double* brake_out) {
  preview_update(p, tau, theta, command, cctx, preview, pctx);
  long lo = p->pv_lo, n = p->pv_hi - p->pv_lo;
  const double* taus = p->rows + lo;
  const double* caps = p->rows + p->pv_size + lo;
  const double* rates = p->rows + 2 * p->pv_size + lo;
  double bound = gov_cap(p, d, dd);
  if (bound == 1.0 && !p->pv_short && p->speed == 1.0) {
    *bound_out = 1.0; /* nothing here or ahead to slow down for */
    *brake_out = INFINITY;
    return;
  }
  double here = py_absmax3(d);
  double top = n > 0 ? auv_pymax(here, np_max(rates, n)) : here;
  double brake = top > 0.0 ? p->brake_fraction * p->max_accel / top : INFINITY;
  if (p->pv_short && isfinite(brake)) {
    /* float(np.sqrt(caps * caps + 2.0 * brake * (taus - tau)).min()) */
    double m = NAN;
    for (long j = 0; j < n; j++) {
      double v = sqrt(caps[j] * caps[j] + 2.0 * brake * (taus[j] - tau));
      if (j == 0 || isnan(v) || v < m) m = v;
      if (isnan(m)) break;
    }
    bound = auv_pymin(bound, m);
  }
  *bound_out = auv_pymax(p->min_speed, bound);
  *brake_out = brake;
}

/* WristPlanner._advance: move the pace towards bound at no more than brake, and
 * advance the lag. */
static void gov_advance(auv_planner_t* p, double bound, double brake) {
  double h = p->step, speed = p->speed;
  double step = brake * h;
  double nxt = auv_pymax(p->min_speed,
                         auv_pymin(auv_pymin(auv_pymax(bound, speed - step), speed + step), 1.0));
  p->speed_rate = (nxt - speed) / h;
  p->speed = nxt;
  if (nxt != 1.0 || p->lag != 0.0) p->lag += (1.0 - nxt) * h;
}

/* ---------------------------------------------------------------------------------
 * The API (planner.h)
 * --------------------------------------------------------------------------------- */

AUV_EXPORT auv_planner_t* auv_planner_new(const double* cfg, int ncfg) {
  if (cfg == NULL || ncfg != AUV_PLANNER_NCFG) return NULL;
  auv_planner_t* p = (auv_planner_t*)calloc(1, sizeof(auv_planner_t));
  if (p == NULL) return NULL;
  p->a1 = cfg[0];
  p->a2 = cfg[1];
  p->s1 = cfg[2];
  p->c1 = cfg[3];
  p->ca2 = cfg[4];
  p->mode = cfg[5];
  p->max_tilt = cfg[6];
  for (int i = 0; i < 3; i++) {
    p->ce[i] = cfg[7 + i];
    p->se[i] = cfg[10 + i];
  }
  p->reach_tol = cfg[13];
  p->sign = -p->mode;
  p->paper = cfg[14] != 0.0;
  p->max_condition = cfg[15];
  p->step = cfg[16];
  p->max_rate = cfg[17];
  p->max_accel = cfg[18];
  p->soft_zone = cfg[19];
  p->clip = cfg[20];
  p->governed = cfg[21] != 0.0;
  p->rate_fraction = cfg[22];
  p->accel_fraction = cfg[23];
  p->brake_fraction = cfg[24];
  p->horizon = cfg[25];
  p->sample = cfg[26];
  p->min_speed = cfg[27];
  if (!(p->mode == 1.0 || p->mode == -1.0) || !(p->step > 0.0)) {
    free(p);
    return NULL;
  }
  if (p->governed) {
    /* _Preview.size = 2 ceil(horizon / sample) + 8 rows (TimeScaling checks
     * 0 < sample_s <= horizon_s <= 10) */
    if (!(p->sample > 0.0 && p->horizon >= p->sample && p->horizon / p->sample < 1e8)) {
      free(p);
      return NULL;
    }
    p->pv_size = 2 * (long)ceil(p->horizon / p->sample) + 8;
    p->rows = (double*)calloc(3 * (size_t)p->pv_size, sizeof(double));
    if (p->rows == NULL) {
      free(p);
      return NULL;
    }
  }
  auv_planner_reset(p, cfg + 28);
  return p;
}

AUV_EXPORT void auv_planner_free(auv_planner_t* p) {
  if (p == NULL) return;
  free(p->rows);
  free(p);
}

AUV_EXPORT void auv_planner_reset(auv_planner_t* p, const double theta[3]) {
  memcpy(p->prev, theta, sizeof p->prev);
  p->has_last = 0;
  p->lag = 0.0;
  p->speed = 1.0;
  p->speed_rate = 0.0;
  preview_reset(p);
}

AUV_EXPORT double auv_planner_mission_time(const auv_planner_t* p, double t) {
  return p->lag != 0.0 ? t - p->lag : t;
}

AUV_EXPORT double auv_planner_speed(const auv_planner_t* p) { return p->speed; }

AUV_EXPORT void auv_planner_plan(auv_planner_t* p, double t, auv_command_fn command,
                                 void* command_ctx, auv_command_fn preview,
                                 void* preview_ctx, auv_setpoint_t* out) {
  double h = p->step;
  double prev[3];
  memcpy(prev, p->prev, sizeof prev);
  double tau = auv_planner_mission_time(p, t);
  double speed = p->speed;
  double cmd[3], Rd[9], R[9];
  command(command_ctx, tau, cmd);
  desired(p, cmd, Rd);
  limit_t L0, Lp, Lm;
  limit(p, Rd, prev, 1, &L0);
  /* The neighbours get the dexterity guard only near its bound (where it could act
   * within h), so that the differenced rates are those of the limited path. */
  int near = L0.dex_lim || L0.kappa > 0.9 * p->max_condition;
  const double* th0 = L0.theta;
  double span = 2.0 * h; /* mission time from the point behind to the point ahead */
  command(command_ctx, tau + h, cmd);
  desired(p, cmd, R);
  limit(p, R, th0, near, &Lp);
  const double* thp = Lp.theta;
  const double *Rm, *thm;
  double d[3], dd[3];
  if (p->has_last && fabs(tau - h - p->last_tau) <= 1e-9 * auv_pymax(1.0, fabs(tau))) {
    Rm = p->last_R; /* the last set-point is the point behind */
    thm = p->last_theta;
    for (int c = 0; c < 3; c++) {
      d[c] = (thp[c] - thm[c]) / (2.0 * h); /* dtheta/dtau */
      dd[c] = (thp[c] - 2.0 * th0[c] + thm[c]) / (h * h);
    }
  } else if (p->governed && p->has_last && 0.0 < tau - p->last_tau && tau - p->last_tau < h) {
    /* Governed: the last set-point is tau - sigma h back; three-point differences on
     * the uneven spacing (h1 behind, h ahead). */
    Rm = p->last_R;
    thm = p->last_theta;
    double h1 = tau - p->last_tau;
    span = h1 + h;
    double den = h1 * h * span;
    for (int c = 0; c < 3; c++) {
      d[c] = (h1 * h1 * thp[c] - h * h * thm[c] - (h1 * h1 - h * h) * th0[c]) / den;
      dd[c] = 2.0 * (h1 * thp[c] - span * th0[c] + h * thm[c]) / den;
    }
  } else {
    command(command_ctx, tau - h, cmd);
    desired(p, cmd, R);
    limit(p, R, th0, near, &Lm);
    Rm = Lm.R;
    thm = Lm.theta;
    for (int c = 0; c < 3; c++) {
      d[c] = (thp[c] - thm[c]) / (2.0 * h);
      dd[c] = (thp[c] - 2.0 * th0[c] + thm[c]) / (h * h);
    }
  }
  double rate[3], accel[3], axis_rate[3];
  for (int c = 0; c < 3; c++) {
    rate[c] = d[c];
    accel[c] = dd[c];
    axis_rate[c] = (Lp.R[3 * c + 2] - Rm[3 * c + 2]) / span; /* column 2: R z */
  }
  /* (Rm may point at last_R: everything from it is taken before it is replaced.) */
  memcpy(p->prev, th0, sizeof p->prev);
  int first = !p->has_last;
  p->has_last = 1;
  p->last_tau = tau;
  memcpy(p->last_R, L0.R, sizeof p->last_R);
  memcpy(p->last_theta, th0, sizeof p->last_theta);
  if (p->governed) {
    double bound, brake;
    gov_bound(p, tau, th0, d, dd, command, command_ctx, preview, preview_ctx, &bound, &brake);
    if (first && bound < 1.0) {
      /* A mission may begin with more than the joints can do: start at the bound. */
      speed = p->speed = bound;
    }
    if (speed != 1.0 || p->speed_rate != 0.0) { /* (at 1: the plain path, exactly) */
      for (int c = 0; c < 3; c++) {
        rate[c] = d[c] * speed;
        accel[c] = dd[c] * (speed * speed) + d[c] * p->speed_rate;
        axis_rate[c] = axis_rate[c] * speed;
      }
    }
    gov_advance(p, bound, brake);
  }
  int rate_lim = np_absmax3(rate) > p->max_rate || np_absmax3(accel) > p->max_accel;
  if (rate_lim) {
    double c = p->clip;
    for (int k = 0; k < 3; k++) {
      rate[k] = np_clip(rate[k], -c * p->max_rate, c * p->max_rate);
      accel[k] = np_clip(accel[k], -c * p->max_accel, c * p->max_accel);
    }
  }
  if (p->paper) {
    command(command_ctx, tau, cmd);
    orientation_fast(cmd[0], cmd[1], cmd[2], out->R_desired);
  } else {
    memcpy(out->R_desired, Rd, sizeof Rd);
  }
  out->t = t;
  memcpy(out->theta, th0, 3 * sizeof(double));
  memcpy(out->rate, rate, sizeof rate);
  memcpy(out->accel, accel, sizeof accel);
  memcpy(out->R, L0.R, sizeof L0.R);
  memcpy(out->axis_rate, axis_rate, sizeof axis_rate);
  out->condition = L0.kappa;
  out->tilt_limited = L0.tilt_lim;
  out->dexterity_limited = L0.dex_lim;
  out->rate_limited = rate_lim;
  out->branch_reset = L0.reset;
  out->mission_time = tau;
  out->speed = speed;
}

AUV_EXPORT int auv_planner_jacobian(const auv_planner_t* p, const double theta[3],
                                    const double R[9], double J[9]) {
  double A[9], b[3];
  constraint_matrices(p, theta, R, A, b);
  return jacobian_from_matrices(A, b, J);
}

/* ---------------------------------------------------------------------------------
 * Test hooks (not in planner.h): the pieces, for tests/test_compiled_planner.py
 * --------------------------------------------------------------------------------- */

AUV_EXPORT int auv_planner_ncfg(void);
AUV_EXPORT int auv_planner_setpoint_size(void);
AUV_EXPORT void auv_planner_state(const auv_planner_t* p, double out[6]);
AUV_EXPORT int auv_planner_ik(const auv_planner_t* p, const double R[9], const double* prev,
                              double theta[3]);
AUV_EXPORT void auv_planner_constraint_matrices(const auv_planner_t* p, const double theta[3],
                                                const double R[9], double A[9], double b[3]);
AUV_EXPORT double auv_planner_kappa(const double A[9], const double b[3]);
AUV_EXPORT void auv_planner_rotations(double a, double psi, double b, const double R[9],
                                      double out[31]);
AUV_EXPORT double auv_planner_hypot(double x, double y);
AUV_EXPORT double auv_planner_wrap_closed(double x);
AUV_EXPORT int auv_planner_limit(const auv_planner_t* p, const double R[9],
                                 const double prev[3], int guard, double R_out[9],
                                 double theta_out[3], double out[4]);

/* The length of the configuration (AUV_PLANNER_NCFG). */
AUV_EXPORT int auv_planner_ncfg(void) { return AUV_PLANNER_NCFG; }

/* sizeof(auv_setpoint_t), for the ctypes mirror's check. */
AUV_EXPORT int auv_planner_setpoint_size(void) { return (int)sizeof(auv_setpoint_t); }

/* The planner's state: out = (_prev[3], lag, speed, _speed_rate). */
AUV_EXPORT void auv_planner_state(const auv_planner_t* p, double out[6]) {
  memcpy(out, p->prev, 3 * sizeof(double));
  out[3] = p->lag;
  out[4] = p->speed;
  out[5] = p->speed_rate;
}

/* SphericalWrist.ik(R, prev) (prev may be NULL): 0, or -1 if unreachable. */
AUV_EXPORT int auv_planner_ik(const auv_planner_t* p, const double R[9], const double* prev,
                              double theta[3]) {
  return wrist_ik(p, R, prev, theta);
}

AUV_EXPORT void auv_planner_constraint_matrices(const auv_planner_t* p, const double theta[3],
                                                const double R[9], double A[9], double b[3]) {
  constraint_matrices(p, theta, R, A, b);
}

AUV_EXPORT double auv_planner_kappa(const double A[9], const double b[3]) {
  return kappa_from_matrices(A, b);
}

/* out[0:9] = from_tilt_torsion(a, psi, b), out[9:12] = tilt_torsion(R), out[12] =
 * tilt(R), out[13:22] = orientation_fast(a, psi, b), out[22:31] = precess_fast(R, a). */
AUV_EXPORT void auv_planner_rotations(double a, double psi, double b, const double R[9],
                                      double out[31]) {
  from_tilt_torsion(a, psi, b, out);
  tilt_torsion(R, out + 9);
  out[12] = tilt(R);
  orientation_fast(a, psi, b, out + 13);
  precess_fast(R, a, out + 22);
}

AUV_EXPORT double auv_planner_hypot(double x, double y) { return py_hypot(x, y); }

AUV_EXPORT double auv_planner_wrap_closed(double x) { return wrap_closed(x); }

/* WristPlanner.limit(R, prev, guard): R_out, theta_out and out = (tilt_limited,
 * dexterity_limited, kappa, branch_reset). */
AUV_EXPORT int auv_planner_limit(const auv_planner_t* p, const double R[9],
                                 const double prev[3], int guard, double R_out[9],
                                 double theta_out[3], double out[4]) {
  limit_t L;
  limit(p, R, prev, guard, &L);
  memcpy(R_out, L.R, sizeof L.R);
  memcpy(theta_out, L.theta, sizeof L.theta);
  out[0] = L.tilt_lim;
  out[1] = L.dex_lim;
  out[2] = L.kappa;
  out[3] = L.reset;
  return 0;
}

/* ---------------------------------------------------------------------------------
 * The environments' high-level drive: auv_mj/envs/actuation.py
 * ThrustVectorDrive.command (its kinematics; the action's check and the screw channel
 * stay Python). Called once per agent step through auv_mj/run/compiled/ramp.py
 * (CompiledRamp.command); tests/test_compiled_envs.py holds it to the Python.
 * --------------------------------------------------------------------------------- */

/* Mirrored by auv_mj/run/compiled/ramp.py (DriveStruct). */
typedef struct {
  double scale[3];       /* ActionScales: thrust_pan, thrust_tilt (rad), spin_rate (rad/s) */
  double max_joint_rate; /* rad/s, the references' rate limit */
  double command[3];     /* in and out: the thrust angles reached (delta_r, delta_d, spin) */
  int saturated;         /* out: the tilt was limited by wrist.saturate */
  int rate_limited;      /* out: the step was limited by max_joint_rate */
} auv_drive_t;

#define DRIVE_BISECTIONS 12 /* actuation._RATE_BISECTIONS */

/* SphericalWrist.saturate: R with its tilt limited to max_tilt (azimuth and spin
 * kept); returns 1 when limited. out must not alias R. */
static int wrist_saturate(const auv_planner_t* p, const double R[9], double out[9]) {
  if (tilt(R) <= p->max_tilt) {
    memcpy(out, R, 9 * sizeof(double));
    return 0;
  }
  double tt[3];
  tilt_torsion(R, tt);
  from_tilt_torsion(tt[0], p->max_tilt, tt[2], out);
  return 1;
}

/* ThrustVectorDrive.command's kinematics for the control step [t, t + period]: a is the
 * clipped action (pan, tilt, spin rate elements), ramp the drive's reference ramp as
 * 11 doubles (theta0[3], theta1[3], rate[3], t0, period: the head of ramp.c's
 * auv_ramp_t), read (theta1: the angles to continue from) and written. p holds the
 * wrist (its IK constants and max_tilt; the planner settings are unused). Returns 0,
 * or -1 (nothing written) when an IK fails, where the Python raises UnreachableError. */
AUV_EXPORT int auv_planner_drive_command(const auv_planner_t* p, auv_drive_t* dr,
                                         const double a[3], double period, double t,
                                         double ramp[11]) {
  const double* prev = ramp + 3;
  double target[3] = {a[0] * dr->scale[0], a[1] * dr->scale[1],
                      dr->command[2] + a[2] * dr->scale[2] * period};
  double Rd[9], R[9], theta[3], diff[3];
  orientation_fast(target[0], target[1], target[2], Rd);
  int saturated = wrist_saturate(p, Rd, R);
  if (wrist_ik(p, R, prev, theta)) return -1;
  double limit = dr->max_joint_rate * period;
  for (int i = 0; i < 3; i++) diff[i] = theta[i] - prev[i];
  int rate_limited = np_absmax3(diff) > limit;
  if (rate_limited) {
    /* The bisection along the thrust angles from the last command. */
    double start[3], lo = 0.0, hi = 1.0, theta_lo[3], cmd_lo[3];
    memcpy(start, dr->command, sizeof start);
    memcpy(theta_lo, prev, sizeof theta_lo);
    memcpy(cmd_lo, start, sizeof cmd_lo);
    for (int n = 0; n < DRIVE_BISECTIONS; n++) {
      double mid = 0.5 * (lo + hi), cmd[3], th[3];
      for (int i = 0; i < 3; i++) cmd[i] = start[i] + mid * (target[i] - start[i]);
      orientation_fast(cmd[0], cmd[1], cmd[2], Rd);
      wrist_saturate(p, Rd, R);
      if (wrist_ik(p, R, prev, th)) return -1;
      for (int i = 0; i < 3; i++) diff[i] = th[i] - prev[i];
      if (np_absmax3(diff) <= limit) {
        lo = mid;
        memcpy(theta_lo, th, sizeof th);
        memcpy(cmd_lo, cmd, sizeof cmd);
      } else {
        hi = mid;
      }
    }
    memcpy(theta, theta_lo, sizeof theta);
    memcpy(target, cmd_lo, sizeof target);
  }
  memcpy(dr->command, target, sizeof target);
  dr->saturated = saturated;
  dr->rate_limited = rate_limited;
  for (int i = 0; i < 3; i++) {
    ramp[i] = ramp[3 + i]; /* theta0 = the old theta1 */
    ramp[3 + i] = theta[i];
    ramp[6 + i] = (theta[i] - ramp[i]) / period;
  }
  ramp[9] = t;
  ramp[10] = period;
  return 0;
}

/* sizeof(auv_drive_t), for the ctypes mirror's check. */
AUV_EXPORT long auv_planner_drive_size(void) { return (long)sizeof(auv_drive_t); }
