/* The wrist servo in C (issue 13: the compiled closed loop). The C twin of
 * auv_mj/control/servo.py (ServoController.reset and .step, the due rule of
 * WristServo.apply) and auv_mj/control/drive.py (JointPD.apply); those are the readable
 * reference, tests/test_compiled_servo.py holds this file to them bit for bit.
 *
 * Every operation below is the Python one, in the same order and with the same
 * rounding (compiled with -ffp-contract=off -fno-fast-math; tanh is libm's, the one
 * math.tanh calls), so the voltages, the saturation flags and the state are
 * bit-identical to ServoController's. The derived constants of
 * ServoController.__init__ (the lead coefficients, the feed-forward gains, ...) are
 * computed in Python (auv_mj/run/compiled/servo.py, servo_config) and passed in, so
 * that they too are the Python values to the bit.
 *
 * cfg of auv_servo_new (AUV_SERVO_NCFG doubles; ServoController attribute, unit):
 *   0  b0        _b0, lead section coefficient of e (-)
 *   1  b1        _b1, lead section coefficient of e in the state update (-)
 *   2  a1        _a1, lead section coefficient of y in the state update (-)
 *   3  G         _G, feedback gain: i_r ("motor") or 1 ("joint") (rad per joint rad)
 *   4  Ka        _Ka, amplifier gain K_a (V/rad of feedback error)
 *   5  kv        _kv, velocity feed-forward (V per joint rad/s)
 *   6  ka        _ka, acceleration feed-forward (A per joint rad/s^2)
 *   7  kload     _kload, load feed-forward (A per joint N m)
 *   8  R         _R, armature resistance R_a (ohm)
 *   9  kL        _kL, inductance feed-forward f_L L / dt (V per A of change)
 *   10 kfric     _kfric, dry-friction compensation amplitude (V); 0: off
 *   11 inv_weps  _inv_weps, i_r / w_eps of the smooth sign (s/rad at the joint)
 *   12 kemf      _kemf, back EMF K_w i_r (V per joint rad/s)
 *   13 ri        _ri, R_a i_max (V; inf: no current limit)
 *   14 vs        _vs, supply voltage (V)
 *   15 use_i     _use_i, integral action on (1) or off (0)
 *   16 ki        _ki, K_a dt / T_i (V per rad of feedback error per period)
 *   17 kt        _kt, dt / T_t of the back-calculation (-); 0: no anti-windup
 *   18 by_ref    gains.friction_source == "reference" (1) or "measured" (0)
 *   19 dt        gains.dt, the control period of WristServo.apply's due rule (s)
 */
#include "servo.h"

#include <math.h>
#include <stdlib.h>

#define AUV_SERVO_NCFG 20
#define AUV_SERVO_N 3

struct auv_servo {
    double b0, b1, a1, G, Ka, kv, ka, kload, R, kL, kfric, inv_weps, kemf, ri, vs;
    int use_i;
    double ki, kt;
    int by_ref;
    double dt;
    /* ServoController state: lead section (rad of error), integral term (V), last
     * feed-forward current (A), last voltage (V) and saturation flags. */
    double lead[AUV_SERVO_N], xi[AUV_SERVO_N], iff[AUV_SERVO_N];
    double voltage[AUV_SERVO_N];
    int saturated[AUV_SERVO_N];
    double last; /* WristServo._last: time of the last update (s); inf: none */
};

AUV_EXPORT auv_servo_t* auv_servo_new(const double* cfg, int ncfg) {
    if (cfg == NULL || ncfg != AUV_SERVO_NCFG) return NULL;
    auv_servo_t* s = calloc(1, sizeof *s);
    if (s == NULL) return NULL;
    s->b0 = cfg[0];
    s->b1 = cfg[1];
    s->a1 = cfg[2];
    s->G = cfg[3];
    s->Ka = cfg[4];
    s->kv = cfg[5];
    s->ka = cfg[6];
    s->kload = cfg[7];
    s->R = cfg[8];
    s->kL = cfg[9];
    s->kfric = cfg[10];
    s->inv_weps = cfg[11];
    s->kemf = cfg[12];
    s->ri = cfg[13];
    s->vs = cfg[14];
    s->use_i = cfg[15] != 0.0;
    s->ki = cfg[16];
    s->kt = cfg[17];
    s->by_ref = cfg[18] != 0.0;
    s->dt = cfg[19];
    auv_servo_reset(s);
    return s;
}

AUV_EXPORT void auv_servo_free(auv_servo_t* s) { free(s); }

/* ServoController.reset + WristServo.reset (_last = inf). */
AUV_EXPORT void auv_servo_reset(auv_servo_t* s) {
    for (int k = 0; k < AUV_SERVO_N; k++) {
        s->lead[k] = 0.0;
        s->xi[k] = 0.0;
        s->iff[k] = 0.0;
        s->voltage[k] = 0.0;
        s->saturated[k] = 0;
    }
    s->last = INFINITY;
}

/* WristServo.apply: `not (0.0 <= t - last < dt - 1e-9)`. With last = inf, t - last is
 * -inf (or NaN for t = inf): due; a NaN t is due too (every comparison false). */
AUV_EXPORT int auv_servo_due(auv_servo_t* s, double t) {
    double since = t - s->last;
    int due = !(0.0 <= since && since < s->dt - 1e-9);
    if (due) s->last = t;
    return due;
}

/* ServoController.step, one axis after the other as its loop over k. */
AUV_EXPORT int auv_servo_step(auv_servo_t* s, const double ref[3], const double rate_ref[3],
                              const double meas[3], const double omega[3],
                              const double* acc, const double* load, double out[3]) {
    int nsat = 0;
    for (int k = 0; k < AUV_SERVO_N; k++) {
        double e = s->G * (ref[k] - meas[k]);
        /* Lead section (transposed direct form II): y = b0 e + s; s <- b1 e - a1 y. */
        double y = s->b0 * e + s->lead[k];
        s->lead[k] = s->b1 * e - s->a1 * y;
        double v = s->Ka * y + s->kv * rate_ref[k];
        if (s->use_i) v += s->xi[k];
        /* iff starts at +0.0 and is added to, as in Python (0.0 + -0.0 is +0.0). */
        double iff = 0.0;
        if (acc != NULL) iff += s->ka * acc[k];
        if (load != NULL) iff += s->kload * load[k];
        v += s->R * iff + s->kL * (iff - s->iff[k]);
        s->iff[k] = iff;
        /* Python's `if self._kfric:` (NaN is true there as here) */
        if (s->kfric != 0.0) {
            double w = s->by_ref ? rate_ref[k] : omega[k];
            v += s->kfric * tanh(w * s->inv_weps);
        }
        /* Current limit through the voltage (steady current within +/- i_max), then
         * the supply; Python's min/max (auv_pymin/auv_pymax: same NaN behaviour). */
        double emf = s->kemf * omega[k];
        double hi = auv_pymin(emf + s->ri, s->vs);
        double lo = auv_pymin(auv_pymax(emf - s->ri, -s->vs), hi);
        double u = v > hi ? hi : (v < lo ? lo : v);
        int sat = u != v;
        s->saturated[k] = sat;
        nsat += sat;
        if (s->use_i) {
            double x = s->xi[k] + s->ki * e + s->kt * (u - v);
            s->xi[k] = auv_pymin(auv_pymax(x, -s->vs), s->vs);
        }
        s->voltage[k] = u;
        out[k] = u;
    }
    return nsat;
}

AUV_EXPORT void auv_servo_state(const auv_servo_t* s, double out[16]) {
    for (int k = 0; k < AUV_SERVO_N; k++) {
        out[k] = s->lead[k];
        out[3 + k] = s->xi[k];
        out[6 + k] = s->iff[k];
        out[9 + k] = s->voltage[k];
        out[12 + k] = s->saturated[k] ? 1.0 : 0.0;
    }
    out[15] = s->last;
}

/* numpy's clip of one float64 (np.clip = minimum(maximum(x, lo), hi), numpy's float
 * maximum/minimum propagating NaN). */
static double np_clip(double x, double lo, double hi) {
    double m = isnan(x) ? x : (x > lo ? x : lo);
    return isnan(m) ? m : (m < hi ? m : hi);
}

/* JointPD.apply, element by element (numpy's element-wise float64 operations round
 * once each, as here): tau = kp err + kd (rate_ref - rate), i = clip(tau a, -i_max,
 * i_max), v = clip(R i + emf rate, -vs, vs). */
AUV_EXPORT void auv_joint_pd(const double cfg[7], const double theta_ref[3],
                             const double rate_ref[3], const double theta[3],
                             const double rate[3], double v_out[3]) {
    double kp = cfg[0], kd = cfg[1], amps_per_nm = cfg[2], i_max = cfg[3];
    double resistance = cfg[4], emf = cfg[5], vs = cfg[6];
    for (int k = 0; k < 3; k++) {
        double err = theta_ref[k] - theta[k];
        double tau = kp * err + kd * (rate_ref[k] - rate[k]); /* N m at the joint */
        double i = np_clip(tau * amps_per_nm, -i_max, i_max);
        double v = resistance * i + emf * rate[k];
        v_out[k] = np_clip(v, -vs, vs);
    }
}
