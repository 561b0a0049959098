// Host replay of tests/vectors/fuzzy_pid_uno.json (as text lines made by
// tests/test_firmware_fuzzy_uno.py) through the C++ port; prints mismatches.
//   C ye yec o0 o1 o2                  a centroid row
//   K pwm_limit kp ki kd ke kec kp_scale ki_scale kd_scale fuzzy   a new case (Q16)
//   U sp meas | G kp ki kd bumpless | F kp ki kd ke kec s0 s1 s2 fuzzy bumpless |
//   M held | A sp meas | R meas, each followed by the expected
//   output integral_q16 kp_m ki_m kd_m
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "../alex/src/fuzzy_pid_uno.h"

using namespace alex_uno;

static void apply(FuzzyPidUno &s, char op, const long *v) {
    int32_t gains[3], scales[3];
    switch (op) {
    case 'U': fuzzy_pid_update(s, v[0], v[1]); break;
    case 'G': fuzzy_pid_set_gain_mantissas(s, (int16_t)v[0], (int16_t)v[1], (int16_t)v[2],
                                           v[3] != 0); break;
    case 'F':
        for (int g = 0; g < 3; ++g) { gains[g] = v[g]; scales[g] = v[5 + g]; }
        if (!fuzzy_pid_configure_q16(s, gains, v[3], v[4], scales, v[8] != 0, v[9] != 0))
            printf("REFUSED %ld %ld %ld\n", v[0], v[1], v[2]);
        break;
    case 'M': fuzzy_pid_set_manual(s, (int16_t)v[0]); break;
    case 'A': fuzzy_pid_set_auto(s, v[0], v[1]); break;
    case 'R': fuzzy_pid_reset(s, v[0]); break;
    }
}

int main() {
    char line[512];
    long checked = 0, mismatches = 0;
    FuzzyPidUno state;
    memset(&state, 0, sizeof state);
    while (fgets(line, sizeof line, stdin)) {
        char op = line[0];
        long v[16] = {0};
        int n = 0;
        char *p = line + 1;
        while (n < 16) {
            char *end;
            long x = strtol(p, &end, 10);
            if (end == p) break;
            v[n++] = x;
            p = end;
        }
        if (op == 'C') {
            int16_t out[3];
            fuzzy_offsets(v[0], v[1], out);
            ++checked;
            if (out[0] != v[2] || out[1] != v[3] || out[2] != v[4]) {
                ++mismatches;
                printf("MISMATCH centroid %ld %ld: %d %d %d\n", v[0], v[1], out[0], out[1], out[2]);
            }
            continue;
        }
        if (op == 'K') {
            const int32_t gains[3] = {(int32_t)v[1], (int32_t)v[2], (int32_t)v[3]};
            const int32_t scales[3] = {(int32_t)v[6], (int32_t)v[7], (int32_t)v[8]};
            if (!fuzzy_pid_init(state, (int16_t)v[0], gains, v[4], v[5], scales, v[9] != 0))
                printf("REFUSED config %s", line);
            continue;
        }
        int args = op == 'U' || op == 'A' ? 2 : op == 'G' ? 4 : op == 'F' ? 10 : 1;
        apply(state, op, v);
        const long *e = v + args;
        ++checked;
        const PidUno &pid = state.pid;
        if (pid.output != e[0] || pid.integral_q16 != e[1] || pid.gains[0] != e[2]
            || pid.gains[1] != e[3] || pid.gains[2] != e[4]) {
            ++mismatches;
            if (mismatches < 20)
                printf("MISMATCH %c %s  got %d %ld %d %d %d\n", op, line, pid.output,
                       (long)pid.integral_q16, pid.gains[0], pid.gains[1], pid.gains[2]);
        }
    }
    printf("CHECKED %ld MISMATCHES %ld\n", checked, mismatches);
    return mismatches ? 1 : 0;
}
