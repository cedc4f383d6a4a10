/*
 * The reference parser's tests. `test_main` runs them and exits 0 when all pass;
 * `test_main --serve SERIAL` answers lines from standard input on standard output, as a unit
 * would (memscal's own tests compare it with the simulated unit, line by line).
 */
#include "memscal_cmd.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static int failures = 0;

static void expect(int ok, const char *what)
{
    if (!ok) {
        fprintf(stderr, "FAIL: %s\n", what);
        failures++;
    }
}

static void self_test(void)
{
    mc_state s;
    char out[512];
    double raw[3] = {1.0, 2.0, 3.0}, c[3];
    mc_init(&s, "SN42");
    expect(mc_handle(&s, "0.01,0.02,9.81,0,0,0", out, sizeof out) == MC_NOT_A_COMMAND, "a sample line is no command");
    expect(mc_handle(&s, "MC INFO", out, sizeof out) == MC_REPLIED && strcmp(out, "MC INFO memscal-cmd 1 SN42") == 0, "INFO");
    mc_handle(&s, "MC GET A", out, sizeof out);
    expect(strcmp(out, "MC CAL A 1 1 1 0 0 0 0 0 0 0 0 0") == 0, "GET of the identity");
    mc_handle(&s, "MC SET G 1.01 0.99 1.02 0.001 -0.002 0.003 0 0 0 0.1 -0.2 0.3\r\n", out, sizeof out);
    expect(strcmp(out, "MC CAL G 1.01 0.98999999999999999 1.02 0.001 -0.002 0.0030000000000000001 0 0 0 0.10000000000000001 -0.20000000000000001 0.29999999999999999") == 0, "SET echoes what is held");
    mc_correct(&s, MC_GYRO, raw, c);
    expect(fabs(c[0] - (1.01 * 1 + 0.001 * 2 - 0.002 * 3 + 0.1)) < 1e-12, "corrected x");
    expect(fabs(c[1] - (0.003 * 1 + 0.99 * 2 + 0.0 * 3 - 0.2)) < 1e-12, "corrected y");
    expect(fabs(c[2] - (1.02 * 3 + 0.3)) < 1e-12, "corrected z");
    mc_handle(&s, "MC SET A 1 1 3 0 0 0 0 0 0 0 0 0", out, sizeof out);
    expect(strcmp(out, "MC ERR range 2") == 0, "a scale of 3 is refused, naming it");
    expect(s.held[MC_ACCEL][2] == 1.0, "nothing taken from a refused SET");
    mc_handle(&s, "MC SET A 1 1 1", out, sizeof out);
    expect(strncmp(out, "MC ERR", 6) == 0, "too few numbers");
    mc_handle(&s, "MC SET A 1 1 1 0 0 0 0 0 0 0 0 0 7", out, sizeof out);
    expect(strncmp(out, "MC ERR", 6) == 0, "too many numbers");
    mc_handle(&s, "MC SET A 1 1 x 0 0 0 0 0 0 0 0 0", out, sizeof out);
    expect(strncmp(out, "MC ERR", 6) == 0, "not a number");
    mc_handle(&s, "MC JUMP", out, sizeof out);
    expect(strncmp(out, "MC ERR unknown verb", 19) == 0, "unknown verb");
    expect(s.saved[MC_GYRO][0] == 1.0, "not saved yet");
    expect(mc_handle(&s, "MC SAVE", out, sizeof out) == MC_SAVED && strcmp(out, "MC OK SAVE") == 0, "SAVE");
    expect(s.saved[MC_GYRO][0] == 1.01, "saved");
}

int main(int argc, char **argv)
{
    if (argc == 3 && strcmp(argv[1], "--serve") == 0) {
        mc_state s;
        char line[1024], out[512];
        mc_init(&s, argv[2]);
        while (fgets(line, sizeof line, stdin)) {
            if (mc_handle(&s, line, out, sizeof out) != MC_NOT_A_COMMAND) {
                printf("%s\n", out);
            } else {
                printf("-\n");
            }
            fflush(stdout);
        }
        return 0;
    }
    self_test();
    if (failures) {
        fprintf(stderr, "%d failure(s)\n", failures);
        return 1;
    }
    printf("memscal_cmd: all tests passed\n");
    return 0;
}
