/* The mission's command channels in C (contract: channels.h).
 *
 * Mirrors, operation for operation (one IEEE rounding per operation, same order; the
 * library is compiled with -ffp-contract=off -fno-fast-math):
 *   auv_mj/control/commands.py: MissionExecutor.value / _at, ease, Sine.__call__,
 *     CommandChannels.advance_spin;
 *   auv_mj/control/guidance/channels.py: GuidedChannels.value and the ramp that
 *     GuidedChannels.update sets (the guidance itself stays in Python).
 * sin and cos are libm's, as Python's math.sin / math.cos. Results are bit-identical
 * to the Python reference (tests/test_compiled_channels.py).
 *
 * No global mutable state: each auv_channels_t is owned by its creator; the calls on
 * one object are not synchronised (one simulator, one thread at a time). */
#include "channels.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* math.pi / 180.0, as CPython's math.radians: x * degToRad (degToRad = pi / 180). */
#define AUV_DEG_TO_RAD (AUV_CTL_PI / 180.0)
/* auv_mj.base.units.RPM = 2.0 * math.pi / 60.0 (rad/s per rpm); parenthesised so that
 * v * AUV_RPM * dt is (v * RPM) * dt, as in Python. */
#define AUV_RPM (2.0 * AUV_CTL_PI / 60.0)

/* One channel's row: commands.MissionExecutor._segs[channel][k] = (t0, ramp, value). */
typedef struct {
    double t0;     /* s, row start */
    double ramp;   /* s, raised-cosine ramp length (<= 0: none) */
    int sine;      /* 0: constant `a`; 1: Sine */
    double a;      /* constant value, or the sine's amplitude (channel units) */
    double w;      /* rad/s, 2.0 * math.pi * frequency_hz (Sine.__call__'s w) */
    double phase;  /* rad, math.radians(phase_deg) */
    double offset; /* channel units */
} seg_t;

struct auv_channels {
    int guided;
    /* timed (MissionExecutor): channel ch's rows are seg[first[ch] .. first[ch]+n[ch]),
     * their start times start[...] (MissionExecutor._starts), in row order */
    int first[AUV_N_CHANNELS], n[AUV_N_CHANNELS];
    seg_t* seg;
    double* start;
    /* guided (GuidedChannels): the last ramp */
    double period;             /* s */
    double t_last;             /* s, GuidedChannels._t (-inf before any update) */
    double from[AUV_N_CHANNELS], to[AUV_N_CHANNELS];
    /* CommandChannels: spin (rad) integrated up to spin_t (s) */
    double spin, spin_t;
};

/* commands.ease: raised cosine 0 -> 1 on [0, 1]. */
static double ease(double x) {
    if (x >= 1.0) return 1.0;
    if (x <= 0.0) return 0.0;
    return 0.5 - 0.5 * cos(AUV_CTL_PI * x);
}

/* commands._eval: Sine.__call__ (offset + amplitude * sin(w t + radians(phase))) or
 * float(value). */
static double eval_seg(const seg_t* s, double t) {
    if (!s->sine) return s->a;
    return s->offset + s->a * sin(s->w * t + s->phase);
}

/* Python's bisect.bisect_right (the same probes, so also the same answer on an
 * unsorted list, which the loader never gives). */
static int bisect_right(const double* a, int n, double x) {
    int lo = 0, hi = n;
    while (lo < hi) {
        int mid = (int)(((unsigned)lo + (unsigned)hi) / 2u);
        if (x < a[mid]) hi = mid;
        else lo = mid + 1;
    }
    return lo;
}

/* Whether MissionExecutor._at blends row s at t with the row before it. */
static int ramping(const seg_t* s, double t) {
    return s->ramp > 0.0 && t < s->t0 + s->ramp;
}

/* MissionExecutor._at(channel, k, t), its recursion unrolled: go down the rows while
 * they ramp to the first one that does not (or to k < 0: 0.0), then blend back up,
 * each level (1 - s) * below + s * now, as the recursion returns. */
static double timed_at(const seg_t* seg, int k, double t) {
    int j = k;
    while (j >= 0 && ramping(&seg[j], t)) j--;
    double v = j < 0 ? 0.0 : eval_seg(&seg[j], t);
    for (int i = j + 1; i <= k; i++) {
        const seg_t* s = &seg[i];
        double now = eval_seg(s, t);
        double e = ease((t - s->t0) / s->ramp);
        v = (1.0 - e) * v + e * now;
    }
    return v;
}

/* guidance.types._clip */
static double clip(double x, double lo, double hi) {
    return x < lo ? lo : x > hi ? hi : x;
}

auv_channels_t* auv_channels_timed(const double* segs, int nseg) {
    if (nseg < 0 || (nseg > 0 && segs == NULL)) return NULL;
    int count[AUV_N_CHANNELS] = {0};
    for (int i = 0; i < nseg; i++) {
        const double* r = segs + 8 * i;
        double ch = r[0], kind = r[3];
        if (!(ch >= 0.0 && ch < AUV_N_CHANNELS) || ch != (double)(int)ch) return NULL;
        if (kind != 0.0 && kind != 1.0) return NULL;
        count[(int)ch]++;
    }
    size_t m = nseg > 0 ? (size_t)nseg : 1u;
    auv_channels_t* c = calloc(1, sizeof *c);
    if (c == NULL) return NULL;
    c->seg = malloc(m * sizeof *c->seg);
    c->start = malloc(m * sizeof *c->start);
    if (c->seg == NULL || c->start == NULL) {
        auv_channels_free(c);
        return NULL;
    }
    int fill[AUV_N_CHANNELS];
    for (int ch = 0, off = 0; ch < AUV_N_CHANNELS; ch++) {
        c->first[ch] = fill[ch] = off;
        c->n[ch] = count[ch];
        off += count[ch];
    }
    for (int i = 0; i < nseg; i++) { /* stable: row order kept within each channel */
        const double* r = segs + 8 * i;
        int k = fill[(int)r[0]]++;
        seg_t* s = &c->seg[k];
        s->t0 = r[1];
        s->ramp = r[2];
        s->sine = r[3] == 1.0;
        s->a = r[4];
        /* Sine.__call__: w = 2.0 * math.pi * frequency_hz, i.e. (2 pi) * f */
        s->w = 2.0 * AUV_CTL_PI * r[5];
        s->phase = r[6] * AUV_DEG_TO_RAD;
        s->offset = r[7];
        c->start[k] = r[1];
    }
    c->guided = 0;
    c->t_last = -INFINITY;
    return c;
}

auv_channels_t* auv_channels_guided(double period) {
    if (!(period > 0.0)) return NULL; /* GuidedChannels raises ValueError */
    auv_channels_t* c = calloc(1, sizeof *c);
    if (c == NULL) return NULL;
    c->guided = 1;
    c->period = period;
    c->t_last = -INFINITY;
    return c; /* from = to = 0, spin = spin_t = 0 (calloc) */
}

void auv_channels_free(auv_channels_t* c) {
    if (c == NULL) return;
    free(c->seg);
    free(c->start);
    free(c);
}

/* GuidedChannels.update's effect: _from, _to, _t (and _spin_t on the first update).
 * No effect on timed channels. */
void auv_channels_set_ramp(auv_channels_t* c, double t, const double from[4],
                           const double to[4], int first) {
    if (c == NULL || !c->guided) return;
    memcpy(c->from, from, sizeof c->from);
    memcpy(c->to, to, sizeof c->to);
    c->t_last = t;
    if (first) c->spin_t = t;
}

/* MissionExecutor.value or GuidedChannels.value; NaN for a channel out of range. */
double auv_channels_value(const auv_channels_t* c, int channel, double t) {
    if (c == NULL || channel < 0 || channel >= AUV_N_CHANNELS) return NAN;
    if (c->guided) {
        double a = c->from[channel], b = c->to[channel];
        double k = c->t_last > -INFINITY ? clip((t - c->t_last) / c->period, 0.0, 1.0) : 1.0;
        return a + k * (b - a);
    }
    const seg_t* seg = c->seg + c->first[channel];
    int k = bisect_right(c->start + c->first[channel], c->n[channel], t) - 1;
    return timed_at(seg, k, t);
}

/* CommandChannels.advance_spin: midpoint rule on duct_spin_rpm (channel 2). */
double auv_channels_advance_spin(auv_channels_t* c, double t) {
    if (c == NULL) return NAN;
    if (t > c->spin_t) {
        double mid = 0.5 * (t + c->spin_t);
        c->spin += auv_channels_value(c, 2, mid) * AUV_RPM * (t - c->spin_t);
        c->spin_t = t;
    }
    return c->spin;
}
