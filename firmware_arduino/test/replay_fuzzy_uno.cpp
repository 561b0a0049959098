// Host replay of tests/vectors/fuzzy_pid_uno.json (as text lines made by
// tests/test_firmware_fuzzy_uno.py) through the C++ port; prints mismatches.
//   C ye yec o0 o1 o2                  a centroid row
//   K axis pwm_limit                   a new case (axis 0 forward, 1 steering)
//   U sp meas | G kp ki kd bumpless | M held | A sp meas | R meas, each followed
//   by the expected output integral_q12 kp_m ki_m kd_m
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "../alex/src/fuzzy_pid_uno.h"

using namespace alex_uno;

template <class Axis>
static void apply(FuzzyPidUnoState &s, char op, const long *v) {
    switch (op) {
    case 'U': fuzzy_pid_update<Axis>(s, v[0], v[1]); break;
    case 'G': fuzzy_pid_set_gain_mantissas<Axis>(s, (int16_t)v[0], (int16_t)v[1],
                                                 (int16_t)v[2], v[3] != 0); break;
    case 'M': fuzzy_pid_set_manual<Axis>(s, (int16_t)v[0]); break;
    case 'A': fuzzy_pid_set_auto<Axis>(s, v[0], v[1]); break;
    case 'R': fuzzy_pid_reset<Axis>(s, v[0]); break;
    }
}

int main() {
    char line[512];
    long checked = 0, mismatches = 0;
    FuzzyPidUnoState state;
    int axis = 0;
    while (fgets(line, sizeof line, stdin)) {
        char op = line[0];
        long v[12] = {0};
        int n = 0;
        char *p = line + 1;
        while (n < 12) {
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
            axis = (int)v[0];
            if (axis == 0) fuzzy_pid_init<AxisForward>(state, (int16_t)-v[1], (int16_t)v[1]);
            else fuzzy_pid_init<AxisSteering>(state, (int16_t)-v[1], (int16_t)v[1]);
            continue;
        }
        int args = op == 'U' || op == 'A' ? 2 : op == 'G' ? 4 : 1;
        if (axis == 0) apply<AxisForward>(state, op, v);
        else apply<AxisSteering>(state, op, v);
        const long *e = v + args;
        ++checked;
        if (state.output != e[0] || state.integral_q12 != e[1] || state.gains[0] != e[2]
            || state.gains[1] != e[3] || state.gains[2] != e[4]) {
            ++mismatches;
            if (mismatches < 20)
                printf("MISMATCH %c %s  got %d %ld %d %d %d\n", op, line, state.output,
                       (long)state.integral_q12, state.gains[0], state.gains[1], state.gains[2]);
        }
    }
    printf("CHECKED %ld MISMATCHES %ld\n", checked, mismatches);
    return mismatches ? 1 : 0;
}
