/* One row of the time series in C (row.h): auv_mj/run/telemetry.py's _Sampler.row,
 * operation for operation.
 *
 * Each block below names the Python it repeats. The Python reference forms its 3x3
 * and 3-vector products in scalar arithmetic, left to right in index order (numpy's
 * matmul, dot and norm would go through BLAS, whose rounding depends on the build and
 * the CPU), and so does this file (compiled with -ffp-contract=off: one rounding per
 * operation). math.degrees(x) is CPython's x * (180 / pi); math.hypot is CPython's
 * own (planner.c's py_hypot, through its exported test hook); Python's float %,
 * min() and max() have their helpers here or in common.h.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "hydro_kernels.h"
#include "row.h"

/* planner.c's exported pieces (its test hooks, in this same library). */
AUV_EXPORT void auv_planner_constraint_matrices(const auv_planner_t* p, const double theta[3],
                                                const double R[9], double A[9], double b[3]);
AUV_EXPORT double auv_planner_kappa(const double A[9], const double b[3]);
AUV_EXPORT double auv_planner_hypot(double x, double y);

/* math.degrees's factor (CPython: radToDeg = 180.0 / Py_MATH_PI) and units.RPM. */
static const double RAD_TO_DEG = 180.0 / AUV_CTL_PI;
static const double RPM = 2.0 * AUV_CTL_PI / 60.0;

struct auv_row {
  auv_row_cfg_t cfg;
  const auv_loop_state_t* st;
  const auv_planner_t* planner;
  const double* P;
  const int* I;
  const double* terms;
  /* AxisPlaneError.normal (None while has_normal is 0) */
  double normal[3];
  int has_normal;
};

AUV_EXPORT auv_row_t* auv_row_new(const auv_row_cfg_t* cfg, const auv_loop_state_t* st,
                                  const auv_planner_t* planner, const double* P,
                                  const int* I, const double* terms) {
  if (!cfg || !st || !planner) return NULL;
  if (cfg->n_force < 0 || cfg->n_force > AUV_ROW_MAX_FORCES) return NULL;
  if (cfg->n_force > 0 && !terms) return NULL;
  if (cfg->current_on && (!P || !I)) return NULL;
  if (cfg->ncols < AUV_ROW_BASE + cfg->n_force || cfg->tow_col >= cfg->ncols) return NULL;
  auv_row_t* r = (auv_row_t*)calloc(1, sizeof(auv_row_t));
  if (!r) return NULL;
  r->cfg = *cfg;
  r->st = st;
  r->planner = planner;
  r->P = P;
  r->I = I;
  r->terms = terms;
  return r;
}

AUV_EXPORT void auv_row_free(auv_row_t* r) { free(r); }

/* sizeof(auv_row_cfg_t), for the ctypes mirror's check. */
AUV_EXPORT long auv_row_sizes(long out[1]) {
  out[0] = (long)sizeof(auv_row_cfg_t);
  return 1;
}

AUV_EXPORT void auv_row_plane(auv_row_t* r, int set, double normal[3], int* has) {
  if (set) {
    r->has_normal = *has != 0;
    for (int i = 0; i < 3; i++) r->normal[i] = normal[i];
  } else {
    *has = r->has_normal;
    for (int i = 0; i < 3; i++) normal[i] = r->normal[i];
  }
}

static double degrees(double x) { return x * RAD_TO_DEG; }

/* planner._dot */
static double dot3(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}



/* frames.angle_deg(a, b) */
static double angle_deg(const double a[3], const double b[3]) {
  double c[3];
  auv_cross3(a, b, c);
  return degrees(atan2(sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]),
                       a[0] * b[0] + a[1] * b[1] + a[2] * b[2]));
}

/* telemetry._platform_in_w: R_BODY_WRIST^T hull^T platform (Simulator.platform_rotation) */
static void platform_in_w(const double* B, const double* h, const double* p, double Rp[9]) {
  double M[9];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      M[3 * i + j] = h[i] * p[j] + h[3 + i] * p[3 + j] + h[6 + i] * p[6 + j];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      Rp[3 * i + j] = B[i] * M[j] + B[3 + i] * M[3 + j] + B[6 + i] * M[6 + j];
}

/* telemetry._thrust_angles: frames.thrust_angles_body(B R B^T), B R B^T in scalar sums */
static void thrust_angles(const double* B, const double* R, double out[3]) {
  double X[9], Rb[9];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      X[3 * i + j] = B[3 * i] * R[j] + B[3 * i + 1] * R[3 + j] + B[3 * i + 2] * R[6 + j];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      Rb[3 * i + j] = X[3 * i] * B[3 * j] + X[3 * i + 1] * B[3 * j + 1] +
                      X[3 * i + 2] * B[3 * j + 2];
  const double dx = Rb[0], b0 = Rb[1], dy = Rb[3], b1 = Rb[4], dz = Rb[6], b2 = Rb[7];
  const double delta_r = atan2(dy, dx);
  const double delta_d = atan2(dz, auv_planner_hypot(dx, dy));
  const double c = cos(delta_r), s = sin(delta_r);
  const double v0 = c * b0 + s * b1, v1 = -s * b0 + c * b1;
  out[0] = delta_r;
  out[1] = delta_d;
  out[2] = atan2(-sin(delta_d) * v0 + cos(delta_d) * b2, v1);
}

/* AxisPlaneError.__call__(n_ref, n_ref_rate, n): (e_perp, e_along) in deg */
static void plane_error(auv_row_t* R, const double r[3], const double w[3], const double n[3],
                        double out[2]) {
  const double along_r = dot3(w, r);
  double tangent[3];
  for (int i = 0; i < 3; i++) tangent[i] = w[i] - along_r * r[i];
  const double speed = sqrt(dot3(tangent, tangent));
  if (speed > R->cfg.rest_rate) {
    const double u[3] = {tangent[0] / speed, tangent[1] / speed, tangent[2] / speed};
    double m[3];
    auv_cross3(r, u, m);
    if (R->has_normal && dot3(m, R->normal) < 0.0)
      for (int i = 0; i < 3; i++) m[i] = -m[i];
    for (int i = 0; i < 3; i++) R->normal[i] = m[i];
    R->has_normal = 1;
  }
  if (!R->has_normal) {
    const double c = auv_pymin(auv_pymax(dot3(n, r), -1.0), 1.0);
    double k[3];
    auv_cross3(r, n, k);
    out[0] = degrees(atan2(sqrt(dot3(k, k)), c));
    out[1] = 0.0;
    return;
  }
  double t[3];
  auv_cross3(R->normal, r, t);
  out[0] = degrees(asin(auv_pymin(auv_pymax(dot3(n, R->normal), -1.0), 1.0)));
  out[1] = degrees(atan2(dot3(n, t), dot3(n, r)));
}

/* simulator._small_angle(a, b): the angle between two unit vectors */
static double small_angle(const double a[3], const double b[3]) {
  double c[3];
  auv_cross3(a, b, c);
  return atan2(sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]), dot3(a, b));
}

/* R @ v for a row-major 3x3 R */
static void mat_vec(const double* R, const double v[3], double out[3]) {
  for (int i = 0; i < 3; i++) out[i] = R[3 * i] * v[0] + R[3 * i + 1] * v[1] + R[3 * i + 2] * v[2];
}

/* Simulator.shaft_speed */
static double shaft_speed(const auv_row_cfg_t* c, const mjData* d) {
  if (!c->fast) return d->qvel[c->shaft_dof];
  const int i = c->screw_motor, a = d->moment_rowadr[i];
  double w = 0.0;
  for (int k = a; k < a + d->moment_rownnz[i]; k++)
    w += d->actuator_moment[k] * d->qvel[d->moment_colind[k]];
  return w;
}

AUV_EXPORT int auv_row_fill(auv_row_t* R, const mjData* d, double* out) {
  const auv_row_cfg_t* c = &R->cfg;
  const auv_loop_state_t* st = R->st;
  const double* B = c->body_wrist;
  const double t = d->time;
  const double* pos = d->xpos + 3 * c->hull_body;
  const double* h = d->xmat + 9 * c->hull_body;
  const double* p = d->xmat + 9 * c->platform_body;
  double v[3] = {0.0, 0.0, 0.0}, w[3] = {0.0, 0.0, 0.0};
  if (c->free_dof >= 0) {
    for (int i = 0; i < 3; i++) {
      v[i] = d->qvel[c->free_dof + i];
      w[i] = d->qvel[c->free_dof + 3 + i];
    }
  }
  double* o = out;
  /* time, pose (frames.hull_angles), velocity */
  const double depth = -pos[2];
  *o++ = t;
  *o++ = pos[0];
  *o++ = pos[1];
  *o++ = pos[2];
  *o++ = depth;
  *o++ = degrees(atan2(h[7], h[8]));
  *o++ = degrees(asin(auv_pymax(-1.0, auv_pymin(1.0, h[6]))));
  *o++ = degrees(atan2(h[3], h[0]));
  for (int i = 0; i < 3; i++) *o++ = h[i] * v[0] + h[3 + i] * v[1] + h[6 + i] * v[2];
  for (int i = 0; i < 3; i++) *o++ = w[i];
  *o++ = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  /* the thrust: commands, set-point, achieved */
  double Rp[9], meas[3], ref[3];
  platform_in_w(B, h, p, Rp);
  thrust_angles(B, Rp, meas);
  const double n[3] = {Rp[2], Rp[5], Rp[8]};
  const auv_setpoint_t* sp = st->has_setpoint ? &st->setpoint : NULL;
  double n_ref[3], rate[3], n_des[3], flags[7], theta[3], theta_ref[3];
  for (int i = 0; i < 3; i++) theta[i] = d->qpos[c->wrist_qpos[i]] + c->home[i];
  if (sp) {
    const double dt_ax = t - sp->t;
    double x[3];
    for (int i = 0; i < 3; i++) {
      rate[i] = sp->axis_rate[i];
      x[i] = sp->R[3 * i + 2] + rate[i] * dt_ax;
    }
    const double norm = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    for (int i = 0; i < 3; i++) {
      n_ref[i] = x[i] / norm;
      n_des[i] = sp->R_desired[3 * i + 2];
    }
    thrust_angles(B, sp->R, ref);
    double A[9], b[3];
    auv_planner_constraint_matrices(R->planner, theta, Rp, A, b);
    flags[0] = sp->condition;
    flags[1] = auv_planner_kappa(A, b);
    flags[2] = sp->tilt_limited ? 1.0 : 0.0;
    flags[3] = sp->dexterity_limited ? 1.0 : 0.0;
    flags[4] = sp->rate_limited ? 1.0 : 0.0;
    flags[5] = sp->t - sp->mission_time;
    flags[6] = sp->speed;
    const double dt = t - sp->t;
    for (int i = 0; i < 3; i++)
      theta_ref[i] = sp->theta[i] + sp->rate[i] * dt + 0.5 * sp->accel[i] * dt * dt;
  } else {
    for (int i = 0; i < 3; i++) {
      n_ref[i] = n_des[i] = c->R_ref[3 * i + 2];
      rate[i] = 0.0;
      ref[i] = c->ref_angles[i];
      theta_ref[i] = c->theta_ref[i];
    }
    flags[0] = flags[1] = NAN;
    flags[2] = flags[3] = flags[4] = flags[5] = 0.0;
    flags[6] = 1.0;
  }
  double plane[2];
  const double err = angle_deg(n_ref, n);
  plane_error(R, n_ref, rate, n, plane);
  for (int k = 0; k < 3; k++) *o++ = st->cmd[k];
  *o++ = auv_py_mod(degrees(st->spin) + 180.0, 360.0) - 180.0; /* frames.wrap_deg */
  *o++ = degrees(ref[0]);
  *o++ = degrees(ref[1]);
  *o++ = (sp && (sp->tilt_limited || sp->dexterity_limited)) ? 1.0 : 0.0;
  *o++ = degrees(meas[0]);
  *o++ = degrees(meas[1]);
  *o++ = degrees(meas[2]);
  *o++ = err;
  *o++ = plane[0];
  *o++ = plane[1];
  *o++ = angle_deg(n_des, n);
  *o++ = p[2]; /* Simulator.thrust_axis_world */
  *o++ = p[5];
  *o++ = p[8];
  for (int k = 0; k < 7; k++) *o++ = flags[k];
  /* the wrist */
  for (int i = 0; i < 3; i++) *o++ = theta[i];
  for (int i = 0; i < 3; i++) *o++ = theta_ref[i];
  for (int i = 0; i < 3; i++) *o++ = d->qvel[c->wrist_dof[i]];
  for (int i = 0; i < 3; i++) *o++ = theta_ref[i] - theta[i];
  /* WristDrive.signals */
  for (int i = 0; i < 3; i++) *o++ = d->ctrl[c->wrist_motor[i]];
  for (int i = 0; i < 3; i++) *o++ = d->act[c->wrist_act[i]];
  for (int i = 0; i < 3; i++) *o++ = d->actuator_force[c->wrist_motor[i]] * c->gear;
  *o++ = (double)st->drive_sat;
  /* the trim, the duct's spin rate (_Loop.duct_rate) */
  if (st->has_trim_out) {
    *o++ = st->trim_out.spin_rate / RPM;
    *o++ = st->trim_out.feedforward / RPM;
    *o++ = st->trim_out.feedback / RPM;
  } else {
    *o++ = 0.0;
    *o++ = 0.0;
    *o++ = 0.0;
  }
  {
    const double* wp = d->cvel + 6 * c->platform_body;
    const double* wh = d->cvel + 6 * c->hull_body;
    *o++ = ((wp[0] - wh[0]) * p[2] + (wp[1] - wh[1]) * p[5] + (wp[2] - wh[2]) * p[8]) / RPM;
  }
  /* the screw */
  const double shaft = shaft_speed(c, d);
  *o++ = st->cmd[3];
  *o++ = st->cmd[3] * RPM;
  *o++ = shaft;
  *o++ = d->qvel[c->screw_dof];
  *o++ = c->fast ? c->screw_kv * (d->act[c->screw_actadr] - shaft)
                 : d->actuator_force[c->screw_motor];
  /* Simulator.closure_angles */
  double closure[3];
  for (int k = 0; k < 2; k++) {
    const double* Rd = d->xmat + 9 * c->distal[k];
    double a[3], b[3];
    mat_vec(Rd, c->v0 + 3 * k, a);
    mat_vec(p, c->v0 + 3 * k, b);
    closure[k] = small_angle(a, b);
  }
  if (c->yoke_body >= 0) {
    const double* Y = d->xmat + 9 * c->yoke_body;
    const double* S = d->xmat + 9 * c->screw_body;
    const double a[3] = {Y[2], Y[5], Y[8]}, b[3] = {S[2], S[5], S[8]};
    closure[2] = small_angle(a, b);
  } else {
    closure[2] = 0.0;
  }
  *o++ = closure[0];
  *o++ = closure[1];
  *o++ = auv_pymax(closure[0], closure[1]);
  *o++ = closure[2];
  /* the current (_Sampler.current) */
  if (c->current_on) {
    double cur[3];
    auv_k_current(R->P, R->I, t, depth, cur);
    for (int i = 0; i < 3; i++) *o++ = cur[i];
  } else {
    for (int i = 0; i < 3; i++) *o++ = 0.0;
  }
  int bad = 0;
  for (int k = 0; k < AUV_ROW_BASE; k++) bad += !isfinite(out[k]);
  /* the hook's force terms (HydroHook.terms: none before its first call) */
  const int called = c->n_force > 0 && R->terms[c->calls_slot] != 0.0;
  for (int k = 0; k < c->n_force; k++) *o++ = called ? R->terms[c->force_slot[k]] : NAN;
  if (c->tow_col >= 0) {
    out[c->tow_col] = st->tow_force;
    bad += !isfinite(st->tow_force);
  }
  return bad;
}
