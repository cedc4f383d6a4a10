/*
 * memscal_cmd: a reference parser of memscal's serial command set, for firmware authors.
 *
 * The unit keeps both triads' full 12-parameter calibration (corrected = T * raw + c) and
 * answers one line per command line (docs/device.md, "The memscal command set"):
 *
 *   MC INFO                 -> MC INFO memscal-cmd 1 <serial>
 *   MC GET A|G              -> MC CAL A|G k_x k_y k_z m_xy m_xz m_yx m_yz m_zx m_zy c_x c_y c_z
 *   MC SET A|G <12 numbers> -> MC CAL A|G <the 12 now held>  or  MC ERR range <i>
 *   MC SAVE                 -> MC OK SAVE
 *
 * Plain C99, no allocation, no global state: the firmware owns an mc_state, feeds it each
 * received line, sends the reply it writes, applies mc_correct() to every sample, and stores
 * `saved` in its flash when mc_handle() reports a save (MC_SAVED).
 */
#ifndef MEMSCAL_CMD_H
#define MEMSCAL_CMD_H

#include <stddef.h>

#define MC_PARAMS 12
#define MC_ACCEL 0
#define MC_GYRO 1

/* Returned by mc_handle(). */
#define MC_NOT_A_COMMAND 0 /* not a line of the set (a sample line, other text): no reply */
#define MC_REPLIED 1       /* the reply is in `out` */
#define MC_SAVED 2         /* replied, and `saved` was updated: write it to flash now */

typedef struct {
    /* Parameters held now, per triad, in the calibration file's order:
     * k_x k_y k_z, m_xy m_xz m_yx m_yz m_zx m_zy, c_x c_y c_z (SI units). */
    double held[2][MC_PARAMS];
    /* What MC SAVE stored (what the unit comes back with after a restart). */
    double saved[2][MC_PARAMS];
    /* The serial MC INFO gives (at most 63 characters, no spaces). */
    char serial[64];
} mc_state;

/* Both triads at the identity (the unit streams its raw readings). */
void mc_init(mc_state *s, const char *serial);

/* Answer one line (NUL-terminated, newline stripped or not). Writes the reply, without a
 * newline, into `out` of `n` bytes (at least 400). */
int mc_handle(mc_state *s, const char *line, char *out, size_t n);

/* The first parameter out of the set's limits (0-based), or -1: a scale outside 0.5 ... 2,
 * |misalignment| >= 0.5, |offset| >= 1000, or not finite. */
int mc_out_of_range(const double p[MC_PARAMS]);

/* corrected = T * raw + c for triad MC_ACCEL or MC_GYRO. */
void mc_correct(const mc_state *s, int triad, const double raw[3], double corrected[3]);

#endif
