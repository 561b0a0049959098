// Host driver for the drive brain's parts (firmware_arduino/alex/src/
// drive_geometry.h, profile.h, motor_output.h, odometry.h), run by
// tests/test_firmware_drive.py under the host g++ with AddressSanitizer and
// UBSan. One request a line on stdin, one answer line each; the test
// computes the same answers with shared/ and compares.
//   RF numerator denominator   -> "RF m s" | "RF -"  geometry.ratio_factor
//   RA numerator denominator   -> "RA q10"           geometry.acceleration_q10
//   G d_um track_um tpr accel turn_accel
//                              -> "G tpm_m tpm_s tpd_m tpd_s move_m move_s turn_m turn_s
//                                  move_accel turn_accel um_m um_s mdeg_m mdeg_s" | "G -"
//   PS distance cruise accel n -> "PS window target" then n x "p position speed done"
//   MC min boost slew          -> "MC"               a fresh MotorOutput, configured
//   MS command moved | MP pwm | MX -> "M pwm"       shape / pass_through / stop
//   OC um_m um_s mdeg_m mdeg_s -> "OC"              a fresh Odometry, configured
//   OR left right              -> "OR"              reset
//   OU left right              -> "O x y heading wrapped residual"
//   SC mdeg                    -> "SC sin cos"
//   W mdeg                     -> "W wrapped"
//   B s0..s9 p0..p4 g0..g11    -> "B" | "B -"      a fresh DriveBrain: DriveSettings fields
//                                 (drive_types.h order), then configure and set_gains
//   E move d s | E turn a s | E setpoint i s | E open_loop l r duration now
//   | E gains g0..g11 | E stop | E clear | E params p0..p4
//                              -> "E" | "E -"      a command (E -: refused)
//   T now left right           -> "T state left_pwm right_pwm x_mm y_mm heading_mdeg"
//   GG                         -> "GG g0..g11 k0 k1 k2"  applied gains, telemetry's gains
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "../alex/src/drive_brain.h"
#include "../alex/src/drive_geometry.h"
#include "../alex/src/motor_output.h"
#include "../alex/src/odometry.h"
#include "../alex/src/profile.h"

using namespace alex_uno;

static void read_longs(const char *text, long *out, int n) {
    char *end = 0;
    for (int i = 0; i < n; ++i) {
        out[i] = strtol(text, &end, 10);
        text = end;
    }
}

static Gains gains_of(const long *v) {
    Gains g;
    for (int i = 0; i < 6; ++i) g.pid_q16[i] = (int32_t)v[i];
    g.fuzzy = (uint8_t)v[6];
    g.ke_q16 = (int32_t)v[7];
    g.kec_q16 = (int32_t)v[8];
    for (int i = 0; i < 3; ++i) g.scale_q16[i] = (int32_t)v[9 + i];
    return g;
}

static DriveParams params_of(const long *v) {
    DriveParams p;
    p.wheel_diameter_um = (uint32_t)v[0];
    p.track_um = (uint32_t)v[1];
    p.ticks_per_rev = (uint16_t)v[2];
    p.disconnect_limit_ticks = (uint16_t)v[3];
    p.pwm_deadband = (uint8_t)v[4];
    return p;
}

static bool brain_event(DriveBrain &brain, const char *text) {
    char call[16] = {0};
    int used = 0;
    sscanf(text, "%15s%n", call, &used);
    long v[12] = {0};
    read_longs(text + used, v, 12);
    if (!strcmp(call, "move")) brain.start_move((int16_t)v[0], (uint16_t)v[1]);
    else if (!strcmp(call, "turn")) brain.start_turn((int16_t)v[0], (uint16_t)v[1]);
    else if (!strcmp(call, "setpoint")) brain.start_setpoint((uint8_t)v[0], (uint16_t)v[1]);
    else if (!strcmp(call, "open_loop"))
        brain.start_open_loop((int16_t)v[0], (int16_t)v[1], (uint16_t)v[2], (uint32_t)v[3]);
    else if (!strcmp(call, "gains")) return brain.set_gains(gains_of(v));
    else if (!strcmp(call, "params")) return brain.configure(params_of(v));
    else if (!strcmp(call, "stop")) brain.stop();
    else if (!strcmp(call, "clear")) brain.clear();
    else return false;
    return true;
}

int main() {
    static char line[1024];
    MotorOutput *output = new MotorOutput();  // host test only: the core allocates nothing
    DriveBrain *brain = new DriveBrain();
    Odometry *odometry = new Odometry();
    while (fgets(line, sizeof line, stdin)) {
        char op[4] = {0};
        long v[6] = {0};
        if (sscanf(line, "%3s", op) != 1) continue;
        if (!strcmp(op, "RF") || !strcmp(op, "RA")) {
            unsigned long long numerator = 0, denominator = 0;
            sscanf(line + 2, "%llu %llu", &numerator, &denominator);
            const Wide n = numerator, d = denominator;
            Factor f;
            if (op[1] == 'A')
                printf("RA %" PRId32 "\n", acceleration_q10(n, d));
            else if (ratio_factor(n, d, f))
                printf("RF %d %u\n", f.m, f.shift);
            else
                printf("RF -\n");
        } else if (!strcmp(op, "G")) {
            sscanf(line + 1, "%ld %ld %ld %ld %ld", &v[0], &v[1], &v[2], &v[3], &v[4]);
            DriveParams p = default_params();
            p.wheel_diameter_um = (uint32_t)v[0];
            p.track_um = (uint32_t)v[1];
            p.ticks_per_rev = (uint16_t)v[2];
            DriveFactors f;
            if (!compute_factors(p, (int16_t)v[3], (int16_t)v[4], f)) {
                printf("G -\n");
            } else {
                const Factor *g = f.factor;
                printf("G %d %u %d %u %d %u %d %u %" PRId32 " %" PRId32 " %d %u %d %u\n",
                       g[F_TICKS_PER_MM].m, g[F_TICKS_PER_MM].shift, g[F_TICKS_PER_DEG].m,
                       g[F_TICKS_PER_DEG].shift, g[F_MOVE_SPEED].m, g[F_MOVE_SPEED].shift,
                       g[F_TURN_SPEED].m, g[F_TURN_SPEED].shift, f.accel_q10[A_MOVE],
                       f.accel_q10[A_TURN], g[F_UM_PER_TICK].m, g[F_UM_PER_TICK].shift,
                       g[F_MDEG_PER_DIFF].m, g[F_MDEG_PER_DIFF].shift);
            }
        } else if (!strcmp(op, "PS")) {
            sscanf(line + 2, "%ld %ld %ld %ld", &v[0], &v[1], &v[2], &v[3]);
            TrapezoidProfile profile;
            profile.start((int32_t)v[0], (int32_t)v[1], (int32_t)v[2]);
            printf("PS %" PRId32 " %" PRId32 "\n", profile.brake_window_q10, profile.target_q10);
            for (long i = 0; i < v[3]; ++i) {
                const int32_t position = profile.step();
                printf("p %" PRId32 " %" PRId32 " %d\n", position, profile.speed_q10,
                       profile.done ? 1 : 0);
            }
        } else if (!strcmp(op, "MC")) {
            sscanf(line + 2, "%ld %ld %ld", &v[0], &v[1], &v[2]);
            delete output;
            output = new MotorOutput();
            output->configure((int16_t)v[0], (int16_t)v[1], (int16_t)v[2]);
            printf("MC\n");
        } else if (!strcmp(op, "MS")) {
            sscanf(line + 2, "%ld %ld", &v[0], &v[1]);
            printf("M %d\n", output->shape((int32_t)v[0], v[1] != 0));
        } else if (!strcmp(op, "MP")) {
            sscanf(line + 2, "%ld", &v[0]);
            printf("M %d\n", output->pass_through((int16_t)v[0]));
        } else if (!strcmp(op, "MX")) {
            output->stop();
            printf("M %d\n", output->pwm);
        } else if (!strcmp(op, "OC")) {
            sscanf(line + 2, "%ld %ld %ld %ld", &v[0], &v[1], &v[2], &v[3]);
            delete odometry;
            odometry = new Odometry();
            odometry->configure((int16_t)v[0], (uint8_t)v[1], (int16_t)v[2], (uint8_t)v[3]);
            printf("OC\n");
        } else if (!strcmp(op, "OR")) {
            sscanf(line + 2, "%ld %ld", &v[0], &v[1]);
            odometry->reset((int32_t)v[0], (int32_t)v[1]);
            printf("OR\n");
        } else if (!strcmp(op, "OU")) {
            sscanf(line + 2, "%ld %ld", &v[0], &v[1]);
            odometry->update((int32_t)v[0], (int32_t)v[1]);
            printf("O %" PRId32 " %" PRId32 " %" PRId32 " %" PRId32 " %" PRId32 "\n", odometry->x_um,
                   odometry->y_um, odometry->heading_mdeg, odometry->wrapped_mdeg,
                   odometry->heading_residual);
        } else if (!strcmp(op, "SC")) {
            sscanf(line + 2, "%ld", &v[0]);
            printf("SC %" PRId32 " %" PRId32 "\n", sin_q14((int32_t)v[0]), cos_q14((int32_t)v[0]));
        } else if (!strcmp(op, "W")) {
            sscanf(line + 1, "%ld", &v[0]);
            printf("W %" PRId32 "\n", wrap_mdeg((int32_t)v[0]));
        } else if (!strcmp(op, "B")) {
            long w[27];
            read_longs(line + 1, w, 27);
            DriveSettings settings;
            settings.loop_structure = (uint8_t)w[0];
            settings.accel_mm_s2 = (int16_t)w[1];
            settings.turn_accel_deg_s2 = (int16_t)w[2];
            settings.boost_pwm = (int16_t)w[3];
            settings.slew_pwm_per_tick = (int16_t)w[4];
            settings.settle_ticks = (int16_t)w[5];
            settings.settle_ms = (int16_t)w[6];
            settings.settle_timeout_ms = (int16_t)w[7];
            settings.setpoint_turn_speed_deg_s = (int16_t)w[8];
            settings.speed_feedforward_pwm = (int16_t)w[9];
            delete brain;
            brain = new DriveBrain(settings);
            const bool ok = brain->configure(params_of(w + 10)) && brain->set_gains(gains_of(w + 15));
            printf(ok ? "B\n" : "B -\n");
        } else if (!strcmp(op, "E")) {
            printf(brain_event(*brain, line + 1) ? "E\n" : "E -\n");
        } else if (!strcmp(op, "T")) {
            read_longs(line + 1, v, 3);
            brain->tick((uint32_t)v[0], (int32_t)v[1], (int32_t)v[2]);
            printf("T %u %d %d %" PRId32 " %" PRId32 " %" PRId32 "\n", brain->state, brain->left_pwm,
                   brain->right_pwm, brain->x_mm(), brain->y_mm(), brain->heading_mdeg());
        } else if (!strcmp(op, "GG")) {
            const Gains g = brain->applied_gains();
            printf("GG");
            for (int i = 0; i < 6; ++i) printf(" %" PRId32, g.pid_q16[i]);
            printf(" %u %" PRId32 " %" PRId32, g.fuzzy, g.ke_q16, g.kec_q16);
            for (int i = 0; i < 3; ++i) printf(" %" PRId32, g.scale_q16[i]);
            for (uint8_t i = 0; i < 3; ++i) printf(" %" PRId32, brain->left_gain_q16(i));
            printf("\n");
        } else {
            printf("? %s", line);
        }
    }
    delete output;
    delete odometry;
    delete brain;
    return 0;
}
