/* The vehicle's hydrodynamics, compiled: what auv_mj.hydrodynamics.HydroHook.__call__
 * does, line for line, on a flat parameter array (layout.h).
 *
 * The Python hook is the reference implementation. This file mirrors it term by term
 * and keeps its order of floating-point operations where that is cheap (so that the
 * two agree to a few ulps; the remaining differences come from numpy's BLAS kernels,
 * which use fused multiply-adds and their own summation order). Build without
 * -ffast-math and with -ffp-contract=off (auv_mj/hydro_native.py does).
 *
 * Entry point:
 *   void auv_hydro(const mjModel* m, mjData* d, const double* prm, const int* iprm,
 *                  double* terms)
 * called from the mjcb_control hook: after the position and velocity stages (d->M
 * built and factored), before actuation and the acceleration solve. It adds to
 * d->qfrc_passive, adds the hull's added mass to d->M and refactors it (mj_factorM),
 * and writes the terms (layout.h, AUV_TERMS_LAYOUT) when `terms` is not NULL.
 *
 * Frames: world z up; hull body frame FLU; SI units (see hydrodynamics.py).
 */
#include <math.h>
#include <stddef.h>

#include <mujoco/mujoco.h>

#include "layout.h"

#if defined(_WIN32)
#define AUV_EXPORT __declspec(dllexport)
#else
#define AUV_EXPORT __attribute__((visibility("default")))
#endif

enum {
#define X(name, n) P_##name, P_##name##_LAST = P_##name + (n) - 1,
  AUV_PRM_LAYOUT(X)
#undef X
  P_COUNT
};

enum {
#define X(name, n) I_##name, I_##name##_LAST = I_##name + (n) - 1,
  AUV_IPRM_LAYOUT(X)
#undef X
  I_COUNT
};

enum {
#define X(name, n) T_##name, T_##name##_LAST = T_##name + (n) - 1,
  AUV_TERMS_LAYOUT(X)
#undef X
  T_COUNT
};

/* The same doubles as Python's math.pi-based constants (products by powers of two are
 * exact; 0.7 * pi is folded by the compiler with IEEE rounding, as Python computes it). */
#define AUV_PI 3.14159265358979323846
static const double TWO_PI = 2.0 * AUV_PI;
static const double HALF_PI = 0.5 * AUV_PI;
static const double SEVEN_TENTHS_PI = 0.7 * AUV_PI;

/* libm's pow, called (the compiler would turn pow(x, 2.0) into x * x, which differs
 * from glibc's pow, hence from Python's x ** 2, in about 1 case in 1000). */
static double (*volatile libm_pow)(double, double) = pow;

/* Python's max(a, b) for floats: a unless b > a. */
static inline double pymax(double a, double b) { return b > a ? b : a; }

AUV_EXPORT int auv_hydro_layout(int* counts) {
  counts[0] = P_COUNT;
  counts[1] = I_COUNT;
  counts[2] = T_COUNT;
  return AUV_HYDRO_LAYOUT_VERSION;
}

/* The address of mj_version as this library resolved it: hydro_native.py compares it
 * with the Python mujoco module's library, to prove both use one libmujoco instance. */
AUV_EXPORT const void* auv_hydro_mj_version_address(void) {
  return (const void*)&mj_version;
}

/* ------------------------------------------------------------------------------------
 * The current (auv_mj.environment.Current.at / rate) at the hull's depth
 * ------------------------------------------------------------------------------------ */
static void current_at(const double* P, const int* I, const mjData* d, double vc[3],
                       double dvc[3]) {
  if (I[I_STILL]) {
    vc[0] = vc[1] = vc[2] = 0.0;
    dvc[0] = dvc[1] = dvc[2] = 0.0;
    return;
  }
  const double t = d->time;
  const double depth = -d->xpos[3 * I[I_HULL] + 2];
  const double depth_rate = I[I_CLAMPED] ? 0.0 : -d->qvel[2];
  const double* vel = P + P_CUR_VEL;
  const double* shear = P + P_CUR_SHEAR;
  const double amp = P[P_CUR_AMP], period = P[P_CUR_PERIOD];
  /* at(): k = 1 + amplitude sin(2 pi t / period) */
  const double k_at = 1.0 + amp * sin(2.0 * AUV_PI * t / period);
  /* rate(): w = 2 pi / period */
  const double w = 2.0 * AUV_PI / period;
  const double k = 1.0 + amp * sin(w * t);
  const double dk = amp * w * cos(w * t);
  for (int i = 0; i < 3; i++) {
    vc[i] = (vel[i] + shear[i] * depth) * k_at;
    dvc[i] = (vel[i] + shear[i] * depth) * dk + shear[i] * depth_rate * k;
  }
}

/* ------------------------------------------------------------------------------------
 * Hull (HydroHook._hull, hull_wrench, hydro.added_mass_coriolis_force)
 * ------------------------------------------------------------------------------------ */
static double hoerner_axial_cd(const double* P, double speed) {
  /* hydro.hoerner_axial_cd with the form factor precomputed (same expression) */
  double re = pymax(fabs(speed) * P[P_LENGTH] / P[P_NU_WATER], P[P_RE_MIN]);
  double cf = 0.075 / libm_pow(log10(re) - 2.0, 2.0); /* ittc57_friction (Python's ** 2) */
  return cf * P[P_HOERNER_FORM];
}

static void hull_wrench(const double* P, const int* I, const double nu[6], int drag,
                        int lift, const double g[2], double out[6]) {
  const double u = nu[0], v = nu[1], w = nu[2], p = nu[3], q = nu[4], r = nu[5];
  double X = 0.0, Y = 0.0, Z = 0.0, K = 0.0, M = 0.0, N = 0.0;
  const double rho = P[P_RHO];
  if (drag) {
    double speed = sqrt(u * u + v * v + w * w);
    double cd = hoerner_axial_cd(P, speed);
    X = -0.5 * rho * cd * P[P_FRONTAL_AREA] * fabs(u) * u;
    /* Crossflow strips: lateral section velocity v + x r, vertical w - x q (FLU);
     * dF = k |s| s = -(dY, dZ) per strip. */
    const int n = I[I_N_STRIPS];
    const double* xs = P + I[I_OFF_STRIP_X];
    const double* ks = P + I[I_OFF_STRIP_K];
    const double rg = r + g[0], mq = g[1] - q; /* with the shear along the hull */
    double sum_lat = 0.0, sum_vert = 0.0, x_lat = 0.0, x_vert = 0.0;
    for (int i = 0; i < n; i++) {
      double s_lat = xs[i] * rg + v;
      double s_vert = xs[i] * mq + w;
      double f_lat = fabs(s_lat) * s_lat * ks[i];
      double f_vert = fabs(s_vert) * s_vert * ks[i];
      sum_lat += f_lat;
      sum_vert += f_vert;
      x_lat += f_lat * xs[i];
      x_vert += f_vert * xs[i];
    }
    Y = -sum_lat;
    Z = -sum_vert;
    M = x_vert; /* M = -sum x dZ, dZ = -dF_vert */
    N = -x_lat; /* N = sum x dY, dY = -dF_lat */
    const double pr = p * P[P_ROLL_RADIUS];
    K = -P[P_ROLL_K] * sqrt(u * u + pr * pr) * p;
  }
  if (lift && P[P_BASE_AREA] > 0.0 && u > 0.0) {
    /* the stern plane's own crossflow (the strip at x = stern_x, shear included) */
    const double vb = v + P[P_STERN_X] * (r + g[0]);
    const double wb = w + P[P_STERN_X] * (g[1] - q);
    double cross2 = vb * vb + wb * wb;
    if (cross2 > 0.0) {
      double alpha = atan2(sqrt(cross2), u);
      double k = -rho * P[P_BASE_AREA] * cos(0.5 * alpha) * u;
      double fy = k * vb, fz = k * wb;
      Y += fy;
      Z += fz;
      /* moment of a force at (stern_x, 0, 0) */
      M -= P[P_STERN_X] * fz;
      N += P[P_STERN_X] * fy;
    }
  }
  out[0] = X;
  out[1] = Y;
  out[2] = Z;
  out[3] = K;
  out[4] = M;
  out[5] = N;
}

static void hull(const mjModel* m, mjData* d, const double* P, const int* I,
                 const double vc[3], const double dvc[3], double* terms) {
  const double* R = d->xmat + 9 * I[I_HULL];
  const double R0 = R[0], R1 = R[1], R2 = R[2], R3 = R[3], R4 = R[4], R5 = R[5],
               R6 = R[6], R7 = R[7], R8 = R[8];
  double x = d->qvel[0], y = d->qvel[1], z = d->qvel[2];
  const double p = d->qvel[3], q = d->qvel[4], r = d->qvel[5];
  /* Body-frame velocity relative to the water: v_r = R^T (v_world - V_c). */
  x -= vc[0];
  y -= vc[1];
  z -= vc[2];
  const double u = R0 * x + R3 * y + R6 * z;
  const double v = R1 * x + R4 * y + R7 * z;
  const double w = R2 * x + R5 * y + R8 * z;
  const double nu[6] = {u, v, w, p, q, r};
  const double* MA = P + P_MA; /* 6x6, row-major */
  double f[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};

  if (I[I_SW_ADDED_MASS]) {
    /* M += T^T M_A T, T = blkdiag(R^T, I): blocks R MA11 R^T, R MA12, MA22. */
    double RM[3][3], A11[3][3], A12[3][3];
    for (int i = 0; i < 3; i++) {
      for (int j = 0; j < 3; j++) {
        RM[i][j] = R[3 * i] * MA[j] + R[3 * i + 1] * MA[6 + j] + R[3 * i + 2] * MA[12 + j];
        A12[i][j] = R[3 * i] * MA[3 + j] + R[3 * i + 1] * MA[9 + j] +
                    R[3 * i + 2] * MA[15 + j];
      }
    }
    for (int i = 0; i < 3; i++) {
      for (int j = 0; j < 3; j++) {
        A11[i][j] = RM[i][0] * R[3 * j] + RM[i][1] * R[3 * j + 1] + RM[i][2] * R[3 * j + 2];
      }
    }
    /* Lower triangle of the 6x6 block, rows 0..5, columns 0..row (the slot order of
     * hydrodynamics._hull_block_csr). */
    const int* slots = I + I_M_SLOTS;
    int s = 0;
    for (int i = 0; i < 6; i++) {
      for (int j = 0; j <= i; j++, s++) {
        double a;
        if (i < 3) {
          a = A11[i][j];
        } else if (j < 3) {
          a = A12[j][i - 3]; /* A[3:, :3] = (R MA12)^T */
        } else {
          a = MA[6 * i + j];
        }
        d->M[slots[s]] += a;
      }
    }
    mj_factorM(m, d);
    /* M_A nu_r' = M_A T q'' - M_A[:, :3] (omega x v_r + R^T V_c'): the known part goes
     * to the right-hand side. */
    const double s0 = q * w - r * v + R0 * dvc[0] + R3 * dvc[1] + R6 * dvc[2];
    const double s1 = r * u - p * w + R1 * dvc[0] + R4 * dvc[1] + R7 * dvc[2];
    const double s2 = p * v - q * u + R2 * dvc[0] + R5 * dvc[1] + R8 * dvc[2];
    for (int i = 0; i < 6; i++) {
      double ff = MA[6 * i] * s0 + MA[6 * i + 1] * s1 + MA[6 * i + 2] * s2;
      f[i] += ff;
      if (terms) terms[T_ADDED_MASS_FRAME + i] = ff;
    }
  }
  if (I[I_SW_ADDED_MASS_CORIOLIS]) {
    /* -C_A(nu) nu = [p1 x nu2; p1 x nu1 + p2 x nu2], (p1, p2) = sym(M_A) nu */
    const double* S = P + P_MA_SYM; /* MA + MA^T */
    double a[6];
    for (int i = 0; i < 6; i++) {
      double acc = 0.0;
      for (int j = 0; j < 6; j++) acc += S[6 * i + j] * nu[j];
      a[i] = 0.5 * acc;
    }
    const double a0 = a[0], a1 = a[1], a2 = a[2], b0 = a[3], b1 = a[4], b2 = a[5];
    const double fca[6] = {
        a1 * r - a2 * q,
        a2 * p - a0 * r,
        a0 * q - a1 * p,
        (a1 * w - a2 * v) + (b1 * r - b2 * q),
        (a2 * u - a0 * w) + (b2 * p - b0 * r),
        (a0 * v - a1 * u) + (b0 * q - b1 * p),
    };
    for (int i = 0; i < 6; i++) {
      f[i] += fca[i];
      if (terms) terms[T_ADDED_MASS_CORIOLIS + i] = fca[i];
    }
  }
  if (I[I_SW_DRAG] || I[I_SW_LIFT]) {
    double fv[6];
    double g[2] = {0.0, 0.0};
    if (!I[I_STILL]) { /* Current.depth_gradient: shear * (1 + amp sin(2 pi t / period)) */
      const double* shear = P + P_CUR_SHEAR;
      const double kg = 1.0 + P[P_CUR_AMP] * sin(2.0 * AUV_PI * d->time / P[P_CUR_PERIOD]);
      const double s0 = shear[0] * kg, s1 = shear[1] * kg, s2 = shear[2] * kg;
      g[0] = R6 * (R1 * s0 + R4 * s1 + R7 * s2);
      g[1] = R6 * (R2 * s0 + R5 * s1 + R8 * s2);
    }
    hull_wrench(P, I, nu, I[I_SW_DRAG], I[I_SW_LIFT], g, fv);
    for (int i = 0; i < 6; i++) {
      f[i] += fv[i];
      if (terms) terms[T_HULL_VISCOUS + i] = fv[i];
    }
  }
  if (I[I_SW_RESTORING]) {
    /* Buoyancy rho g V up (world) at the centre of buoyancy: R^T e_z B. */
    const double B = P[P_BUOYANCY];
    const double fb0 = B * R6, fb1 = B * R7, fb2 = B * R8;
    const double r0 = P[P_BUOY_COB], r1 = P[P_BUOY_COB + 1], r2 = P[P_BUOY_COB + 2];
    const double fb[6] = {fb0, fb1, fb2, r1 * fb2 - r2 * fb1, r2 * fb0 - r0 * fb2,
                          r0 * fb1 - r1 * fb0};
    for (int i = 0; i < 6; i++) {
      f[i] += fb[i];
      if (terms) terms[T_BUOYANCY + i] = fb[i];
    }
  }
  if (!I[I_STILL]) {
    /* Froude-Krylov (HydroHook._hull): rho V times the water's own acceleration,
     * dVc/dt + (Vc . grad) Vc = Current.rate at the water's depth rate -Vc_z, at the
     * centre of buoyancy. */
    const double* vel = P + P_CUR_VEL;
    const double* shear = P + P_CUR_SHEAR;
    const double amp = P[P_CUR_AMP], w = 2.0 * AUV_PI / P[P_CUR_PERIOD];
    const double t = d->time, depth = -d->xpos[3 * I[I_HULL] + 2];
    const double k = 1.0 + amp * sin(w * t), dk = amp * w * cos(w * t);
    const double vcz = (vel[2] + shear[2] * depth) * (1.0 + amp * sin(2.0 * AUV_PI * t / P[P_CUR_PERIOD]));
    double a[3];
    for (int i = 0; i < 3; i++) a[i] = (vel[i] + shear[i] * depth) * dk - shear[i] * vcz * k;
    const double mv = P[P_DISPLACED_MASS];
    const double g0 = mv * (R0 * a[0] + R3 * a[1] + R6 * a[2]);
    const double g1 = mv * (R1 * a[0] + R4 * a[1] + R7 * a[2]);
    const double g2 = mv * (R2 * a[0] + R5 * a[1] + R8 * a[2]);
    const double r0 = P[P_COB], r1 = P[P_COB + 1], r2 = P[P_COB + 2];
    const double fk[6] = {g0, g1, g2, r1 * g2 - r2 * g1, r2 * g0 - r0 * g2, r0 * g1 - r1 * g0};
    for (int i = 0; i < 6; i++) {
      f[i] += fk[i];
      if (terms) terms[T_FROUDE_KRYLOV + i] = fk[i];
    }
  }
  /* Free joint: linear dofs take world forces, angular dofs body torques. */
  double* qf = d->qfrc_passive;
  qf[0] += R0 * f[0] + R1 * f[1] + R2 * f[2];
  qf[1] += R3 * f[0] + R4 * f[1] + R5 * f[2];
  qf[2] += R6 * f[0] + R7 * f[1] + R8 * f[2];
  qf[3] += f[3];
  qf[4] += f[4];
  qf[5] += f[5];
}

/* ------------------------------------------------------------------------------------
 * Screw: BSeriesScrew.thrust_torque, all four quadrants
 * ------------------------------------------------------------------------------------ */
static void q1_coefficients(const double* P, const int* I, double J, double* kt,
                            double* kq) {
  const double* c = P + P_KT_POLY;
  *kt = I[I_KT_CONST_ON] ? P[P_KT_CONST] : c[0] + J * (c[1] + J * (c[2] + J * c[3]));
  c = P + P_KQ_POLY;
  *kq = I[I_KQ_CONST_ON] ? P[P_KQ_CONST] : c[0] + J * (c[1] + J * (c[2] + J * c[3]));
}

/* Blended (CT*, CQ*) at beta in [0, 2 pi) outside quadrant 1: s0 F_4Q + d1 w1. */
static void outer_star(const double* P, double beta, double* ct, double* cq) {
  /* F_4Q = Re(sum_k (A_k - i B_k) exp(i k beta)) = sum_k Re_k cos(k beta) - Im_k sin(k beta) */
  const double* re = P + P_FQ_RE;
  const double* im = P + P_FQ_IM;
  double ct4 = 0.0, cq4 = 0.0;
  for (int k = 0; k < 31; k++) {
    double arg = (double)k * beta;
    double c = cos(arg), s = sin(arg);
    ct4 += re[k] * c - im[k] * s;
    cq4 += re[31 + k] * c - im[31 + k] * s;
  }
  double t = P[P_S0] * ct4;
  double qq = P[P_S0 + 1] * cq4;
  const double beta_max = P[P_BETA_MAX];
  if (beta_max <= beta && beta < HALF_PI) {
    double w1 = (HALF_PI - beta) / (HALF_PI - beta_max);
    t += P[P_D1] * w1;
    qq += P[P_D1 + 1] * w1;
  }
  *ct = t;
  *cq = qq;
}

static void thrust_torque(const double* P, const int* I, double n, double va, double rho,
                          double* T, double* Q) {
  const double D = P[P_SCREW_D];
  if (n > 0.0 && 0.0 <= va && va <= P[P_J_MAX] * n * D) {
    double kt, kq;
    q1_coefficients(P, I, va / (n * D), &kt, &kq);
    double n2 = n * n;
    double D4 = D * D * D * D;
    *T = kt * rho * n2 * D4;
    *Q = kq * rho * n2 * D4 * D;
    return;
  }
  double vt = SEVEN_TENTHS_PI * n * D;
  double beta = atan2(va, vt);
  if (beta < 0.0) beta += TWO_PI;
  double ct, cq;
  outer_star(P, beta, &ct, &cq);
  /* 0.5 rho V^2 (pi/4) D^2 */
  double qa = 0.125 * AUV_PI * rho * (va * va + vt * vt) * D * D;
  *T = ct * qa;
  *Q = cq * qa * D;
}

/* ------------------------------------------------------------------------------------
 * Duct: disk_axial_flow, duct_fin_torque, ring_wing_force
 * ------------------------------------------------------------------------------------ */
static double disk_axial_flow(double thrust, double va, double rho, double area) {
  double t = pymax(thrust, 0.0);
  return pymax(0.5 * (va + sqrt(va * va + 2.0 * t / (rho * area))), 0.0);
}

/* forces._fin_tangential: (1 + tm^2) C_t on the vector-mean flow of slope tm */
static double fin_tangential(const double* P, double tm, double kw, int stalled) {
  const double alpha = atan(tm) - P[P_FIN_PITCH];
  double cl, cd;
  if (!stalled) {
    cl = kw * P[P_FIN_LIFT_SLOPE] * alpha;
    cd = P[P_FIN_CD0];
  } else {
    const double cn = kw * P[P_FLAT_PLATE_CN] * sin(alpha);
    cl = cn * cos(alpha);
    cd = P[P_FIN_CD0] + cn * sin(alpha);
  }
  return sqrt(1.0 + tm * tm) * (cl + cd * tm);
}

/* forces.cascade_deflection: d = (W_t1 - W_t2) / V_x of one fin station (Illinois) */
static double cascade_deflection(const double* P, const int* I, double t1, double hs,
                                 double kw) {
  const double span = t1 - P[P_FIN_TAN_PITCH];
  if (span == 0.0) return 0.0;
  const double sgn = span > 0.0 ? 1.0 : -1.0;
  const double top = fabs(span);
  const int st = fabs(atan(t1) - P[P_FIN_PITCH]) > P[P_FIN_STALL]; /* incidence */
  double f_hi = top - sgn * hs * fin_tangential(P, t1 - 0.5 * sgn * top, kw, st);
  if (f_hi <= 0.0) return sgn * top;
  double f_lo = -sgn * hs * fin_tangential(P, t1, kw, st);
  if (f_lo >= 0.0) return 0.0;
  /* first point: the small-angle solution top g / (1 + g/2); then Illinois */
  const double g = hs * (kw * (st ? P[P_FLAT_PLATE_CN] : P[P_FIN_LIFT_SLOPE]) + P[P_FIN_CD0]);
  double e = top * g / (1.0 + 0.5 * g);
  if (!(e < top)) e = 0.5 * top;
  double lo = 0.0, hi = top;
  int side = 0;
  const int n_it = I[I_CASCADE_ITERATIONS];
  const double tol = P[P_CASCADE_TOL];
  for (int it = 0; it < n_it; it++) {
    const double fe = e - sgn * hs * fin_tangential(P, t1 - 0.5 * sgn * e, kw, st);
    if (fe > 0.0) {
      hi = e;
      f_hi = fe;
      if (side == 1) f_lo *= 0.5;
      side = 1;
    } else if (fe < 0.0) {
      lo = e;
      f_lo = fe;
      if (side == -1) f_hi *= 0.5;
      side = -1;
    }
    if (fabs(fe) <= tol * top) break;
    e = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
  }
  return sgn * e;
}

static double duct_fin_torque(const double* P, const int* I, double screw_torque,
                              double axial_flow, double spin) {
  const double rho = P[P_RHO];
  const double vx = pymax(axial_flow, P[P_VX_MIN]);
  const double kvort = screw_torque / (rho * vx * AUV_PI * P[P_ANNULUS]);
  const int n = I[I_N_FINS];
  const double* rs = P + I[I_OFF_FIN_R];
  const double* drs = P + I[I_OFF_FIN_DR];
  const double* hss = P + I[I_OFF_FIN_HALF_SIGMA];
  const double* kws = P + I[I_OFF_FIN_KW];
  double q = 0.0;
  for (int i = 0; i < n; i++) {
    const double r = rs[i];
    const double t1 = (kvort / r - spin * r) / vx;
    q += r * r * cascade_deflection(P, I, t1, hss[i], kws[i]) * drs[i];
  }
  q *= TWO_PI * rho * vx * vx;
  const double vs = pymax(axial_flow, 0.0);
  const double omega_r = spin * P[P_DUCT_RADIUS];
  q -= P[P_SKIN_K_OVER_R] * sqrt(vs * vs + omega_r * omega_r) * omega_r;
  return q;
}

static void ring_wing_force(const double* P, const double n[3], const double vel[3],
                            double out[3]) {
  const double a = vel[0] * n[0] + vel[1] * n[1] + vel[2] * n[2];
  const double k_lift =
      -0.5 * P[P_RHO] * P[P_DUCT_REF_AREA] * P[P_DUCT_LIFT_SLOPE] * fabs(a);
  const double k_drag =
      -P[P_DUCT_DRAG_K] * sqrt(vel[0] * vel[0] + vel[1] * vel[1] + vel[2] * vel[2]);
  for (int i = 0; i < 3; i++) out[i] = k_lift * (vel[i] - a * n[i]) + k_drag * vel[i];
}

/* HydroHook._propulsion */
static void propulsion(const mjModel* m, mjData* d, const double* P, const int* I,
                       const double vc[3], double* terms) {
  const int sw_prop = I[I_SW_PROPELLER], sw_qd = I[I_SW_DUCT_TORQUE],
            sw_fd = I[I_SW_DUCT_FORCES];
  if (!I[I_HAS_PROPULSOR] || !(sw_prop || sw_qd || sw_fd)) return;
  const int screw = I[I_SCREW], duct = I[I_DUCT];
  const int screw_site = I[I_SCREW_SITE], duct_site = I[I_DUCT_SITE];
  const double rho = P[P_RHO];
  const double* xm = d->xmat + 9 * duct;
  const double n[3] = {xm[2], xm[5], xm[8]}; /* duct axis (world) */
  double res[6];
  mj_objectVelocity(m, d, mjOBJ_SITE, screw_site, res, 0);
  const double* wv = d->cvel + 6 * screw;
  const double spin = wv[0] * n[0] + wv[1] * n[1] + wv[2] * n[2]; /* absolute, about n */
  const double ua = (res[3] - vc[0]) * n[0] + (res[4] - vc[1]) * n[1] + (res[5] - vc[2]) * n[2];
  const double va = P[P_ONE_MINUS_W] * ua;
  double thrust, torque;
  thrust_torque(P, I, spin / TWO_PI, va, rho, &thrust, &torque);
  if (terms) {
    terms[T_SCREW_THRUST] = thrust;
    terms[T_SCREW_TORQUE] = torque;
  }
  if (sw_prop) {
    /* the whole thrust along the duct axis; the deduction t T on the hull, along its
     * own axis, ahead only */
    const double mt = -torque;
    double force[3] = {thrust * n[0], thrust * n[1], thrust * n[2]};
    double trq[3] = {mt * n[0], mt * n[1], mt * n[2]};
    mj_applyFT(m, d, force, trq, d->site_xpos + 3 * screw_site, screw, d->qfrc_passive);
    if (thrust > 0.0) {
      const int hull = I[I_HULL];
      const double* hx = d->xmat + 9 * hull;
      const double k = -P[P_THRUST_DEDUCTION] * thrust;
      double fh[3] = {k * hx[0], k * hx[3], k * hx[6]};
      double zero[3] = {0.0, 0.0, 0.0};
      mj_applyFT(m, d, fh, zero, d->xpos + 3 * hull, hull, d->qfrc_passive);
    }
  }
  if (!(sw_qd || sw_fd)) return;
  mj_objectVelocity(m, d, mjOBJ_SITE, duct_site, res, 0);
  double q_duct = 0.0;
  if (sw_qd) {
    const double thrust_in = sw_prop ? thrust : 0.0;
    const double vx = disk_axial_flow(thrust_in, va, rho, P[P_DISK_AREA]);
    q_duct = duct_fin_torque(P, I, sw_prop ? torque : 0.0, vx,
                             res[0] * n[0] + res[1] * n[1] + res[2] * n[2]);
  }
  double f_duct[3] = {0.0, 0.0, 0.0};
  if (sw_fd) {
    const double vel[3] = {res[3] - vc[0], res[4] - vc[1], res[5] - vc[2]};
    ring_wing_force(P, n, vel, f_duct);
  }
  double trq[3] = {q_duct * n[0], q_duct * n[1], q_duct * n[2]};
  mj_applyFT(m, d, f_duct, trq, d->site_xpos + 3 * duct_site, duct, d->qfrc_passive);
  if (terms) {
    terms[T_DUCT_TORQUE] = q_duct;
    terms[T_DUCT_FORCE] = f_duct[0];
    terms[T_DUCT_FORCE + 1] = f_duct[1];
    terms[T_DUCT_FORCE + 2] = f_duct[2];
  }
}

/* HydroHook.__call__ */
AUV_EXPORT void auv_hydro(const mjModel* m, mjData* d, const double* prm, const int* iprm,
                          double* terms) {
  double vc[3], dvc[3];
  current_at(prm, iprm, d, vc, dvc);
  if (!iprm[I_CLAMPED]) hull(m, d, prm, iprm, vc, dvc, terms);
  if (iprm[I_SW_RESTORING]) {
    /* HydroHook.__call__: each appendage's buoyancy at the centroid of its displacement */
    const int n_app = iprm[I_N_APP];
    const double* ids = prm + iprm[I_OFF_APP_ID];
    const double* bs = prm + iprm[I_OFF_APP_B];
    const double* cs = prm + iprm[I_OFF_APP_C];
    for (int i = 0; i < n_app; i++) {
      const int b = (int)ids[i];
      const double* R = d->xmat + 9 * b;
      const double* x = d->xpos + 3 * b;
      const double c0 = cs[3 * i], c1 = cs[3 * i + 1], c2 = cs[3 * i + 2];
      double point[3] = {x[0] + R[0] * c0 + R[1] * c1 + R[2] * c2,
                         x[1] + R[3] * c0 + R[4] * c1 + R[5] * c2,
                         x[2] + R[6] * c0 + R[7] * c1 + R[8] * c2};
      double force[3] = {0.0, 0.0, bs[i]};
      double zero[3] = {0.0, 0.0, 0.0};
      mj_applyFT(m, d, force, zero, point, b, d->qfrc_passive);
    }
  }
  if (!iprm[I_STILL] && iprm[I_HAS_PROPULSOR]) {
    /* Current.at at the screw's own depth (a sheared current differs from the hull's) */
    const double depth = -d->site_xpos[3 * iprm[I_SCREW_SITE] + 2];
    const double* vel = prm + P_CUR_VEL;
    const double* shear = prm + P_CUR_SHEAR;
    const double k = 1.0 + prm[P_CUR_AMP] * sin(2.0 * AUV_PI * d->time / prm[P_CUR_PERIOD]);
    for (int i = 0; i < 3; i++) vc[i] = (vel[i] + shear[i] * depth) * k;
  }
  propulsion(m, d, prm, iprm, vc, terms);
  if (terms) terms[T_CALLS] += 1.0;
}

/* The same with the model and arrays bound once (hydro_native.bind): two arguments
 * instead of five make the ctypes call from the Python hook about 0.4 us cheaper. */
typedef struct {
  const mjModel* m;
  const double* prm;
  const int* iprm;
  double* terms;
} auv_hydro_bound_t;

AUV_EXPORT void auv_hydro_bound(mjData* d, const auv_hydro_bound_t* b) {
  auv_hydro(b->m, d, b->prm, b->iprm, b->terms);
}

/* ------------------------------------------------------------------------------------
 * The force model's kernels for the compiled control loop (hydro_kernels.h): the
 * controllers' belief of the plant (the trim's duct torque model, the S_m load
 * feed-forward) evaluates the very functions the hook uses, on the hook's packed
 * coefficients.
 * ------------------------------------------------------------------------------------ */
AUV_EXPORT void auv_k_thrust_torque(const double* P, const int* I, double n, double va,
                                    double rho, double* T, double* Q) {
  thrust_torque(P, I, n, va, rho, T, Q);
}

AUV_EXPORT double auv_k_disk_axial_flow(double thrust, double va, double rho, double area) {
  return disk_axial_flow(thrust, va, rho, area);
}

AUV_EXPORT double auv_k_duct_fin_torque(const double* P, const int* I, double screw_torque,
                                        double axial_flow, double spin) {
  return duct_fin_torque(P, I, screw_torque, axial_flow, spin);
}

AUV_EXPORT void auv_k_ring_wing_force(const double* P, const double n[3], const double vel[3],
                                      double out[3]) {
  ring_wing_force(P, n, vel, out);
}

/* Current.at(t, depth): (v + s depth) (1 + amplitude sin(2 pi t / period)); zero when
 * the water is still. */
AUV_EXPORT void auv_k_current(const double* P, const int* I, double t, double depth,
                              double out[3]) {
  if (I[I_STILL]) {
    out[0] = out[1] = out[2] = 0.0;
    return;
  }
  const double* vel = P + P_CUR_VEL;
  const double* shear = P + P_CUR_SHEAR;
  const double k = 1.0 + P[P_CUR_AMP] * sin(2.0 * AUV_PI * t / P[P_CUR_PERIOD]);
  for (int i = 0; i < 3; i++) out[i] = (vel[i] + shear[i] * depth) * k;
}
