/* The mission's command channels in C: auv_mj/control/commands.py (MissionExecutor:
 * timed rows, hold-last-value, raised-cosine ramps, Sine values; advance_spin) and
 * the ramps of auv_mj/control/guidance/channels.py (GuidedChannels.value, with the
 * guidance itself left in Python, which sets each new ramp). The Python code is the
 * readable reference; tests/test_compiled_channels.py holds them together.
 *
 * Channels by index, as commands.CHANNELS: 0 delta_r_deg, 1 delta_d_deg,
 * 2 duct_spin_rpm, 3 screw_rpm (values in those units). */
#ifndef AUV_CONTROL_CHANNELS_H
#define AUV_CONTROL_CHANNELS_H

#include "common.h"

#define AUV_N_CHANNELS 4

typedef struct auv_channels auv_channels_t;

/* Timed channels from the command rows: nseg segments of 8 doubles each, in row order
 * (commands.Command order, then CHANNELS order within a row):
 *   [channel, t0 (s), ramp_s (s), kind (0 constant, 1 sine), value or amplitude,
 *    frequency_hz, phase_deg, offset]
 * (packed by auv_mj/run/compiled/channels.py from a MissionExecutor). NULL on bad
 * input. */
AUV_EXPORT auv_channels_t* auv_channels_timed(const double* segs, int nseg);
/* Guided channels: every channel ramps linearly over `period` (s) from the value set
 * at the last update to the new one (GuidedChannels.value); 1.0 before any update
 * (no ramp: to = from = 0). */
AUV_EXPORT auv_channels_t* auv_channels_guided(double period);
AUV_EXPORT void auv_channels_free(auv_channels_t* c);
/* GuidedChannels.update's effect on the channels: a new ramp from `from` to `to`
 * starting at t (s); `first` also starts the spin integral at t (GuidedChannels sets
 * _spin_t there on its first update). */
AUV_EXPORT void auv_channels_set_ramp(auv_channels_t* c, double t, const double from[4],
                                      const double to[4], int first);
/* value(channel, t) in the channel's units. */
AUV_EXPORT double auv_channels_value(const auv_channels_t* c, int channel, double t);
/* CommandChannels.advance_spin(t): the duct spin angle (rad), midpoint rule. */
AUV_EXPORT double auv_channels_advance_spin(auv_channels_t* c, double t);

#endif
