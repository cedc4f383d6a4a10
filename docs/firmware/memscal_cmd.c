/* memscal_cmd.c: the reference parser (memscal_cmd.h has the command set). */
#include "memscal_cmd.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void identity(double p[MC_PARAMS])
{
    int i;
    for (i = 0; i < MC_PARAMS; i++) {
        p[i] = i < 3 ? 1.0 : 0.0;
    }
}

void mc_init(mc_state *s, const char *serial)
{
    identity(s->held[MC_ACCEL]);
    identity(s->held[MC_GYRO]);
    memcpy(s->saved, s->held, sizeof s->saved);
    strncpy(s->serial, serial, sizeof s->serial - 1);
    s->serial[sizeof s->serial - 1] = '\0';
}

int mc_out_of_range(const double p[MC_PARAMS])
{
    int i;
    for (i = 0; i < MC_PARAMS; i++) {
        double v = p[i];
        int bad;
        if (!isfinite(v)) {
            return i;
        }
        if (i < 3) {
            bad = v < 0.5 || v > 2.0;
        } else if (i < 9) {
            bad = fabs(v) >= 0.5;
        } else {
            bad = fabs(v) >= 1000.0;
        }
        if (bad) {
            return i;
        }
    }
    return -1;
}

/* The next word of *p (spaces and tabs skipped), copied into w; 0 at the end of the line. */
static int word(const char **p, char *w, size_t n)
{
    size_t k = 0;
    while (**p == ' ' || **p == '\t') {
        (*p)++;
    }
    while (**p && **p != ' ' && **p != '\t' && **p != '\r' && **p != '\n') {
        if (k + 1 < n) {
            w[k++] = **p;
        }
        (*p)++;
    }
    w[k] = '\0';
    return k > 0;
}

static int triad_of(const char *w)
{
    if (strcmp(w, "A") == 0 || strcmp(w, "a") == 0) {
        return MC_ACCEL;
    }
    if (strcmp(w, "G") == 0 || strcmp(w, "g") == 0) {
        return MC_GYRO;
    }
    return -1;
}

static void cal_reply(const mc_state *s, int t, char *out, size_t n)
{
    size_t used;
    int i;
    used = (size_t)snprintf(out, n, "MC CAL %s", t == MC_ACCEL ? "A" : "G");
    for (i = 0; i < MC_PARAMS && used < n; i++) {
        used += (size_t)snprintf(out + used, n - used, " %.17g", s->held[t][i]);
    }
}

/* MC SET's 12 numbers from the rest of the line; 1 when there are exactly 12. */
static int twelve(const char **p, double v[MC_PARAMS])
{
    char w[64];
    int k = 0;
    while (word(p, w, sizeof w)) {
        char *end;
        if (k == MC_PARAMS) {
            return 0;
        }
        v[k] = strtod(w, &end);
        if (*end != '\0') {
            return 0;
        }
        k++;
    }
    return k == MC_PARAMS;
}

int mc_handle(mc_state *s, const char *line, char *out, size_t n)
{
    const char *p = line;
    char w[64];
    int t;
    if (!word(&p, w, sizeof w) || strcmp(w, "MC") != 0) {
        return MC_NOT_A_COMMAND;
    }
    word(&p, w, sizeof w);
    if (strcmp(w, "INFO") == 0) {
        snprintf(out, n, "MC INFO memscal-cmd 1 %s", s->serial);
        return MC_REPLIED;
    }
    if (strcmp(w, "SAVE") == 0) {
        memcpy(s->saved, s->held, sizeof s->saved);
        snprintf(out, n, "MC OK SAVE");
        return MC_SAVED;
    }
    if (strcmp(w, "GET") == 0 || strcmp(w, "SET") == 0) {
        int set = w[0] == 'S';
        double v[MC_PARAMS];
        int bad;
        word(&p, w, sizeof w);
        t = triad_of(w);
        if (t < 0) {
            snprintf(out, n, "MC ERR %s needs A or G", set ? "SET" : "GET");
            return MC_REPLIED;
        }
        if (set) {
            if (!twelve(&p, v)) {
                snprintf(out, n, "MC ERR SET needs 12 numbers");
                return MC_REPLIED;
            }
            bad = mc_out_of_range(v);
            if (bad >= 0) {
                snprintf(out, n, "MC ERR range %d", bad);
                return MC_REPLIED;
            }
            memcpy(s->held[t], v, sizeof v);
        }
        cal_reply(s, t, out, n);
        return MC_REPLIED;
    }
    snprintf(out, n, "MC ERR unknown verb '%.32s'", w);
    return MC_REPLIED;
}

void mc_correct(const mc_state *s, int triad, const double raw[3], double corrected[3])
{
    const double *p = s->held[triad];
    /* T = diag(k) + M, M's entries m_xy m_xz m_yx m_yz m_zx m_zy at (0,1) (0,2) (1,0) (1,2) (2,0) (2,1). */
    corrected[0] = p[0] * raw[0] + p[3] * raw[1] + p[4] * raw[2] + p[9];
    corrected[1] = p[5] * raw[0] + p[1] * raw[1] + p[6] * raw[2] + p[10];
    corrected[2] = p[7] * raw[0] + p[8] * raw[1] + p[2] * raw[2] + p[11];
}
