/* The scenario's control period in C (loop.h): auv_mj/run/loop.py's _Loop.control,
 * operation for operation, over the compiled planner, servo, trim and channels.
 *
 * Each function below names the Python method it repeats. The arithmetic follows the
 * Python source's order (this file is compiled with -ffp-contract=off); where Python
 * goes through numpy for a 3-vector or a 3x3 product (measure's u, _pull's R @ cob,
 * _spin_lead's matrix products, duct_rate's dot product) the C sum is in index order,
 * which may differ from numpy's (BLAS) rounding in the last bit: the test holds whole
 * runs to 1e-9, not to the bit.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "hydro_kernels.h"
#include "layout.h"
#include "loop.h"

enum {
#define X(name, n) P_##name, P_##name##_LAST = P_##name + (n) - 1,
  AUV_PRM_LAYOUT(X)
#undef X
  P_COUNT
};

/* auv_mj.base.units.RPM and math.radians's factor, as CPython computes them. */
static const double RPM = 2.0 * AUV_CTL_PI / 60.0;
static const double DEG = AUV_CTL_PI / 180.0;

struct auv_loop {
  auv_loop_cfg_t cfg;
  auv_planner_t* planner;
  auv_servo_t* servo;
  auv_trim_t* trim;
  auv_channels_t* channels;
  const double* P;
  const int* I;
  auv_loop_state_t st;
  int fault; /* 1: the load feed-forward met a singular Jacobian (Python raises there) */
  /* _command's snapshot (the closure's captured values) */
  double c_t, c_spin0, c_rate0, c_trim, c_trim_acc, c_here[3];
};


/* row-major 3x3: out = A^T B (at) or A B */
static void mat_tmul(const double* A, const double* B, double* out) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      out[3 * i + j] = A[i] * B[j] + A[3 + i] * B[3 + j] + A[6 + i] * B[6 + j];
}

static void mat_mul(const double* A, const double* B, double* out) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      out[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
}

AUV_EXPORT auv_loop_t* auv_loop_new(const auv_loop_cfg_t* cfg, auv_planner_t* planner,
                                    auv_servo_t* servo, auv_trim_t* trim,
                                    auv_channels_t* channels, const double* P,
                                    const int* I) {
  if (!cfg || !planner || !channels || !P || !I) return NULL;
  if (cfg->servo_kind && !servo) return NULL;
  if (cfg->trim_on && !trim) return NULL;
  if (cfg->n_group < 0 || cfg->n_group > AUV_LOOP_MAX_GROUP || cfg->k_ctrl < 1) return NULL;
  if (cfg->n_buoy < 0 || cfg->n_buoy > AUV_LOOP_MAX_GROUP) return NULL;
  auv_loop_t* L = (auv_loop_t*)calloc(1, sizeof(auv_loop_t));
  if (!L) return NULL;
  L->cfg = *cfg;
  L->planner = planner;
  L->servo = servo;
  L->trim = trim;
  L->channels = channels;
  L->P = P;
  L->I = I;
  return L;
}

AUV_EXPORT void auv_loop_free(auv_loop_t* L) { free(L); }

AUV_EXPORT auv_loop_state_t* auv_loop_state(auv_loop_t* L) { return &L->st; }

/* The structs' sizes, so that the Python mirrors can check their layout. */
AUV_EXPORT long auv_loop_sizes(long out[2]) {
  out[0] = (long)sizeof(auv_loop_cfg_t);
  out[1] = (long)sizeof(auv_loop_state_t);
  return 2;
}

/* Simulator.shaft_speed: the screw motor's speed (rad/s); in the fast model the
 * motor's sparse moment row times qvel, summed in the row's order. */
static double shaft_speed(const auv_loop_t* L, const mjData* d) {
  const auv_loop_cfg_t* c = &L->cfg;
  if (!c->shaft_moment) return d->qvel[c->shaft_dof];
  const int i = c->screw_ctrl, a = d->moment_rowadr[i];
  double w = 0.0;
  for (int k = a; k < a + d->moment_rownnz[i]; k++)
    w += d->actuator_moment[k] * d->qvel[d->moment_colind[k]];
  return w;
}

/* _Loop.measure: (roll, roll rate, screw speed rev/s, surge through the water). */
static void measure(const auv_loop_t* L, const mjData* d, double out[4]) {
  const auv_loop_cfg_t* c = &L->cfg;
  const double* R = d->xmat + 9 * c->hull_body;
  const double roll = atan2(R[7], R[8]); /* frames.hull_euler */
  double v[3] = {0.0, 0.0, 0.0}, p = 0.0;
  if (c->free_dof >= 0) {
    for (int i = 0; i < 3; i++) v[i] = d->qvel[c->free_dof + i];
    p = d->qvel[c->free_dof + 3];
  }
  if (c->current_on) {
    const double depth = -d->xpos[3 * c->hull_body + 2];
    double cur[3];
    auv_k_current(L->P, L->I, d->time, depth, cur);
    for (int i = 0; i < 3; i++) v[i] = v[i] - cur[i];
  }
  out[0] = roll;
  out[1] = p;
  out[2] = shaft_speed(L, d) / (2.0 * AUV_CTL_PI);
  out[3] = R[0] * v[0] + R[3] * v[1] + R[6] * v[2]; /* R[:, 0] @ v */
}

/* _Loop._pull: the towing carriage's PI force along the heading, at the centre of
 * buoyancy, held for the period. */
static void pull(auv_loop_t* L, mjData* d, double u) {
  const auv_loop_cfg_t* c = &L->cfg;
  const double T = c->period, tau_c = c->tow_tau, M = c->tow_mass;
  const double e = c->tow_speed - u;
  L->st.tow_integral += e * T;
  const double F = 2.0 * M / tau_c * e + M / (tau_c * tau_c) * L->st.tow_integral;
  L->st.tow_force = F;
  const int h = c->hull_body;
  const double* R = d->xmat + 9 * h;
  const double hx = R[0], hy = R[3];
  double norm = hypot(hx, hy);
  if (norm == 0.0) norm = 1.0; /* Python's `or 1.0` */
  const double f[3] = {F * hx / norm, F * hy / norm, 0.0};
  double cb[3];
  for (int i = 0; i < 3; i++) {
    const double Rc = R[3 * i] * c->cob[0] + R[3 * i + 1] * c->cob[1] + R[3 * i + 2] * c->cob[2];
    cb[i] = d->xpos[3 * h + i] + Rc - d->xipos[3 * h + i];
  }
  double t[3];
  auv_cross3(cb, f, t);
  for (int i = 0; i < 3; i++) {
    d->xfrc_applied[6 * h + i] = f[i];
    d->xfrc_applied[6 * h + 3 + i] = t[i];
  }
}

/* frames.thrust_angles_body(R_b)[2]: the spin angle of the platform. */
static double thrust_spin_body(const double* Rb) {
  const double dx = Rb[0], b0 = Rb[1], dy = Rb[3], b1 = Rb[4], dz = Rb[6], b2 = Rb[7];
  const double delta_r = atan2(dy, dx);
  const double delta_d = atan2(dz, hypot(dx, dy));
  const double cr = cos(delta_r), sr = sin(delta_r);
  const double v0 = cr * b0 + sr * b1, v1 = -sr * b0 + cr * b1;
  return atan2(-sin(delta_d) * v0 + cos(delta_d) * b2, v1);
}

/* _Loop._spin_lead: keep the commanded spin within max_lead of the measured one;
 * returns the sign of the lead when it acted (0 otherwise). */
static double spin_lead(auv_loop_t* L, const mjData* d) {
  const auv_loop_cfg_t* c = &L->cfg;
  if (!c->spin_axis) return 0.0;
  double Rb[9], M[9], WB[9];
  mat_tmul(d->xmat + 9 * c->hull_body, d->xmat + 9 * c->platform_body, Rb);
  for (int i = 0; i < 3; i++) /* _WRIST_BODY = R_BODY_WRIST^T */
    for (int j = 0; j < 3; j++) WB[3 * i + j] = c->body_wrist[3 * j + i];
  mat_mul(Rb, WB, M);
  const double measured = thrust_spin_body(M);
  const double e = remainder(L->st.spin - measured, 2.0 * AUV_CTL_PI);
  const double bound = c->max_lead;
  if (fabs(e) <= bound) return 0.0;
  const double excess = e - copysign(bound, e);
  L->st.trim_angle -= excess;
  L->st.spin -= excess;
  return copysign(1.0, e);
}

/* _Loop.duct_rate: the duct's spin rate relative to the hull about its axis (rad/s). */
static double duct_rate(const auv_loop_t* L, const mjData* d) {
  const auv_loop_cfg_t* c = &L->cfg;
  const double* wp = d->cvel + 6 * c->platform_body;
  const double* wh = d->cvel + 6 * c->hull_body;
  const double* X = d->xmat + 9 * c->platform_body;
  return (wp[0] - wh[0]) * X[2] + (wp[1] - wh[1]) * X[5] + (wp[2] - wh[2]) * X[8];
}

/* WristDrive.current_fraction */
static double current_fraction(const auv_loop_t* L, const mjData* d) {
  const auv_loop_cfg_t* c = &L->cfg;
  if (!c->servo_kind) return 0.0;
  double top = fabs(d->act[c->wrist_act[0]]);
  for (int i = 1; i < 3; i++) top = auv_pymax(top, fabs(d->act[c->wrist_act[i]]));
  return top / c->current_limit;
}

/* _Loop._angles */
static void angles(const auv_loop_t* L, double t, double spin, double out[3]) {
  out[0] = auv_channels_value(L->channels, 0, t) * DEG;
  out[1] = auv_channels_value(L->channels, 1, t) * DEG;
  out[2] = spin;
}

/* _Loop._command's closure: command(tau) for the planner. */
static void command_fn(void* ctx, double tau, double out[3]) {
  const auv_loop_t* L = (const auv_loop_t*)ctx;
  if (tau == L->c_t) {
    out[0] = L->c_here[0];
    out[1] = L->c_here[1];
    out[2] = L->c_here[2];
    return;
  }
  const double tc = auv_pymax(tau, 0.0);
  const double dt = tau - L->c_t;
  const double T = L->cfg.period;
  const double rate1 = auv_channels_value(L->channels, 2, tc) * RPM;
  double trim_part;
  if (fabs(dt) <= T)
    trim_part = L->c_trim + 0.5 * L->c_trim_acc * dt;
  else
    trim_part = L->c_trim + L->c_trim_acc * copysign(T, dt) * (1.0 - 0.5 * T / fabs(dt));
  angles(L, tc, L->c_spin0 + dt * (0.5 * (L->c_rate0 + rate1) + trim_part), out);
}

/* _Loop._preview */
static void preview_fn(void* ctx, double tau, double out[3]) {
  const auv_loop_t* L = (const auv_loop_t*)ctx;
  const double tc = auv_pymax(tau, 0.0);
  angles(L, tc, 0.0, out);
  out[2] = auv_channels_value(L->channels, 2, tc) * RPM + L->st.trim_rate;
}

/* _Loop._load_torque: the joint torques that hold the wrist's static loads (the
 * paper's S_m feed-forward). Returns 1 at a singular Jacobian (Python raises). */
static int load_torque(const auv_loop_t* L, const mjModel* m, const mjData* d,
                       const auv_setpoint_t* sp, double n_rev, double u, double joint[3]) {
  const auv_loop_cfg_t* c = &L->cfg;
  const double* O = d->site_xpos + 3 * c->centre_site;
  const double* g = c->gravity;
  double mx = 0.0, my = 0.0, mz = 0.0;
  for (int k = 0; k < c->n_group; k++) {
    const double* x = d->xipos + 3 * c->group[k];
    const double mi = c->group_mass[k];
    mx += mi * x[0];
    my += mi * x[1];
    mz += mi * x[2];
  }
  const double M = c->group_total;
  double r[3] = {mx - M * O[0], my - M * O[1], mz - M * O[2]};
  if (c->n_buoy > 0) {
    /* less the water's: (c_i - O) x (rho V_i g), c_i = body position + R centroid */
    double bx = 0.0, by = 0.0, bz = 0.0;
    for (int k = 0; k < c->n_buoy; k++) {
      const int b = c->buoy_body[k];
      const double* R = d->xmat + 9 * b;
      const double* x = d->xpos + 3 * b;
      const double* cc = c->buoy_centroid + 3 * k;
      const double bm = c->buoy_mass[k];
      bx += bm * (x[0] + R[0] * cc[0] + R[1] * cc[1] + R[2] * cc[2]);
      by += bm * (x[1] + R[3] * cc[0] + R[4] * cc[1] + R[5] * cc[2]);
      bz += bm * (x[2] + R[6] * cc[0] + R[7] * cc[1] + R[8] * cc[2]);
    }
    const double B = c->buoy_total;
    r[0] = r[0] - (bx - B * O[0]);
    r[1] = r[1] - (by - B * O[1]);
    r[2] = r[2] - (bz - B * O[2]);
  }
  double tau[3];
  auv_cross3(r, g, tau);
  const double* xm = d->xmat + 9 * c->platform_body;
  const double n[3] = {xm[2], xm[5], xm[8]};
  if (c->duct_forces) {
    double res[6];
    mj_objectVelocity(m, d, mjOBJ_SITE, c->duct_site, res, 0);
    double v[3] = {res[3], res[4], res[5]};
    if (c->current_on) {
      double cur[3];
      auv_k_current(L->P, L->I, d->time, -O[2], cur);
      for (int i = 0; i < 3; i++) v[i] = v[i] - cur[i];
    }
    double F[3], t_f[3];
    auv_k_ring_wing_force(L->P, n, v, F);
    const double* p = d->site_xpos + 3 * c->duct_site;
    const double arm[3] = {p[0] - O[0], p[1] - O[1], p[2] - O[2]};
    auv_cross3(arm, F, t_f);
    for (int i = 0; i < 3; i++) tau[i] = tau[i] + t_f[i];
  }
  if (c->duct_torque) {
    /* DuctTorqueModel.operating_point(n_rev, u) */
    const double rho = L->P[P_RHO];
    const double va = L->P[P_ONE_MINUS_W] * u;
    double T, Q;
    auv_k_thrust_torque(L->P, L->I, n_rev, va, rho, &T, &Q);
    const double vx = auv_k_disk_axial_flow(T, va, rho, L->P[P_DISK_AREA]);
    const double* w = d->cvel + 6 * c->platform_body;
    const double q = auv_k_duct_fin_torque(L->P, L->I, Q, vx,
                                           w[0] * n[0] + w[1] * n[1] + w[2] * n[2]);
    for (int i = 0; i < 3; i++) tau[i] = tau[i] + q * n[i];
  }
  const double* h = d->xmat + 9 * c->hull_body;
  const double tb[3] = {h[0] * tau[0] + h[3] * tau[1] + h[6] * tau[2],
                        h[1] * tau[0] + h[4] * tau[1] + h[7] * tau[2],
                        h[2] * tau[0] + h[5] * tau[1] + h[8] * tau[2]};
  const double* B = c->body_wrist;
  double tw[3];
  for (int k = 0; k < 3; k++) tw[k] = B[k] * tb[0] + B[3 + k] * tb[1] + B[6 + k] * tb[2];
  double J[9];
  if (auv_planner_jacobian(L->planner, sp->theta, sp->R, J)) return 1;
  const double ua[3] = {h[0] * B[2] + h[1] * B[5] + h[2] * B[8],
                        h[3] * B[2] + h[4] * B[5] + h[5] * B[8],
                        h[6] * B[2] + h[7] * B[5] + h[8] * B[8]};
  for (int i = 0; i < 3; i++) {
    const double* x = d->xipos + 3 * c->prox[i];
    const double arm[3] = {x[0] - O[0], x[1] - O[1], x[2] - O[2]};
    double t_i[3];
    auv_cross3(arm, g, t_i);
    double q = -(J[i] * tw[0] + J[3 + i] * tw[1] + J[6 + i] * tw[2]) -
               c->prox_mass[i] * (t_i[0] * ua[0] + t_i[1] * ua[1] + t_i[2] * ua[2]);
    if (c->prox_buoy[i]) {
      const int b = c->prox[i];
      const double* R = d->xmat + 9 * b;
      const double* xb = d->xpos + 3 * b;
      const double* cc = c->prox_buoy_centroid + 3 * i;
      const double pc[3] = {xb[0] + R[0] * cc[0] + R[1] * cc[1] + R[2] * cc[2] - O[0],
                            xb[1] + R[3] * cc[0] + R[4] * cc[1] + R[5] * cc[2] - O[1],
                            xb[2] + R[6] * cc[0] + R[7] * cc[1] + R[8] * cc[2] - O[2]};
      double t_c[3];
      auv_cross3(pc, g, t_c);
      q = q + c->prox_buoy_mass[i] * (t_c[0] * ua[0] + t_c[1] * ua[1] + t_c[2] * ua[2]);
    }
    joint[i] = q;
  }
  return 0;
}

/* WristDrive.update for a Setpoint (the servo's WristServo.apply, or JointPD). */
static int drive_update(auv_loop_t* L, const mjModel* m, mjData* d, const auv_setpoint_t* sp,
                        double n_rev, double u) {
  const auv_loop_cfg_t* c = &L->cfg;
  double theta[3], rates[3];
  for (int i = 0; i < 3; i++) {
    theta[i] = d->qpos[c->wrist_qpos[i]] + c->home[i];
    rates[i] = d->qvel[c->wrist_dof[i]];
  }
  if (c->servo_kind) {
    double load[3];
    const double* lp = NULL;
    if (c->load_ff) {
      if (load_torque(L, m, d, sp, n_rev, u, load)) return 1;
      lp = load;
    }
    if (auv_servo_due(L->servo, d->time)) {
      double v[3];
      L->st.drive_sat = auv_servo_step(L->servo, sp->theta, sp->rate, theta, rates, sp->accel,
                                       lp, v);
      for (int i = 0; i < 3; i++) d->ctrl[c->wrist_ctrl[i]] = v[i];
    }
  } else {
    double ref[3], v[3];
    for (int i = 0; i < 3; i++) ref[i] = sp->theta[i] + sp->rate[i] * c->period;
    auv_joint_pd(c->pd, ref, sp->rate, theta, rates, v);
    int sat = 0;
    for (int i = 0; i < 3; i++) {
      d->ctrl[c->wrist_ctrl[i]] = v[i];
      sat += fabs(v[i]) >= c->supply_voltage * (1 - 1e-12);
    }
    L->st.drive_sat = sat;
  }
  return 0;
}

AUV_EXPORT void auv_loop_control(auv_loop_t* L, const mjModel* m, mjData* d) {
  const auv_loop_cfg_t* c = &L->cfg;
  auv_loop_state_t* st = &L->st;
  const double t = d->time;
  const double tm = auv_planner_mission_time(L->planner, t);
  const double pace = auv_planner_speed(L->planner);
  for (int k = 0; k < 3; k++) st->cmd[k] = auv_channels_value(L->channels, k, tm);
  st->cmd[3] = auv_channels_value(L->channels, 3, t);
  if (st->ticks) {
    const double T = pace == 1.0 ? c->period : c->period * pace;
    st->trim_angle += st->trim_rate * T + 0.5 * st->trim_accel * T * T;
  }
  st->spin = auv_channels_advance_spin(L->channels, tm) + st->trim_angle;
  double ms[4];
  measure(L, d, ms);
  const double roll = ms[0], p = ms[1], n_rev = ms[2], u = ms[3];
  if (c->tow_on) pull(L, d, u);
  st->reading[0] = roll;
  st->reading[1] = p;
  st->reading[2] = u;
  if (c->trim_on) {
    const double lead = spin_lead(L, d);
    const int busy = c->yield_to_steering &&
                     (current_fraction(L, d) > c->yield_current ||
                      (st->has_setpoint && st->setpoint.rate_limited));
    auv_trim_update(L->trim, roll, p, n_rev, u, busy, pace < 1.0, &st->trim_out);
    if (lead != 0.0 && lead * st->trim_out.spin_rate > 0.0) {
      const double duct = pace == 1.0 ? duct_rate(L, d) : duct_rate(L, d) / pace;
      auv_trim_track(L->trim, duct - st->cmd[2] * RPM, &st->trim_out);
    }
    st->has_trim_out = 1;
    st->trim_rate = st->trim_out.spin_rate;
    st->trim_accel = st->trim_out.spin_accel;
  }
  /* _Loop._command(tm): the closure's snapshot */
  L->c_t = tm;
  L->c_spin0 = st->spin;
  L->c_rate0 = auv_channels_value(L->channels, 2, tm) * RPM;
  L->c_trim = st->trim_rate;
  L->c_trim_acc = st->trim_accel;
  angles(L, tm, st->spin, L->c_here);
  auv_setpoint_t sp;
  auv_planner_plan(L->planner, t, command_fn, L, preview_fn, L, &sp);
  st->setpoint = sp;
  st->has_setpoint = 1;
  if (drive_update(L, m, d, &sp, n_rev, u)) {
    L->fault = 1;
    return;
  }
  d->ctrl[c->screw_ctrl] = st->cmd[3] * RPM;
  st->ticks += 1;
  st->saturated_ticks += sp.tilt_limited || sp.dexterity_limited;
}

static long unstable_count(const mjData* d) {
  return (long)d->warning[mjWARN_BADQPOS].number + (long)d->warning[mjWARN_BADQVEL].number +
         (long)d->warning[mjWARN_BADQACC].number;
}

AUV_EXPORT int auv_loop_fault(const auv_loop_t* L) { return L->fault; }

AUV_EXPORT long auv_loop_run(auv_loop_t* L, const mjModel* m, mjData* d, long k, long stop) {
  const long kc = L->cfg.k_ctrl;
  const long bad = unstable_count(d);
  for (long j = k; j < stop; j++) {
    if (j != k && j % kc == 0) {
      auv_loop_control(L, m, d);
      if (L->fault) return j;
    }
    mj_step(m, d);
    if (d->nefc > 0 && d->solver_niter[0] == 0)
      L->st.frozen_steps += 1;
    else
      L->st.frozen_steps = 0;
    if (unstable_count(d) != bad) return j + 1;
  }
  return stop;
}

