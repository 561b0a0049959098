// A trapezoidal motion profile in encoder ticks, integer only: a port,
// operation for operation, of shared/drive/profile.py.
//
// One step per control tick. The reference starts at 0, accelerates at a
// constant rate to the cruise speed, and brakes so that it arrives on the
// target exactly, never past it (seed §2.3). Position and speed in _q10 ticks,
// speed per control tick, acceleration per control tick squared. The one
// division is in start(), once per motion; step() has none, and the braking
// test is skipped beyond brake_window_q10, where it cannot hold yet, so every
// product stays within +-2**30.
#ifndef ALEX_PROFILE_H
#define ALEX_PROFILE_H
#include <stdint.h>
#include "drive_config.h"
#include "drive_fixed.h"
#include "fixed_uno.h"

namespace alex_uno {

class TrapezoidProfile {
public:
    int32_t target_q10;
    int32_t position_q10;
    int32_t speed_q10;
    int32_t cruise_q10;
    int32_t accel_q10;
    int32_t brake_window_q10;
    bool done;

    TrapezoidProfile()
        : target_q10(0), position_q10(0), speed_q10(0), cruise_q10(0), accel_q10(1),
          brake_window_q10(0), done(true) {}
    explicit TrapezoidProfile(Blank) {}  // the owner sets the fields (DriveBrain::blank)

    // distance_ticks >= 0 (saturated); cruise and accel in _q10 ticks per tick (per tick**2).
    void start(int32_t distance_ticks, int32_t cruise, int32_t accel) {
        distance_ticks = clamp32(distance_ticks, 0, DISTANCE_LIMIT_TICKS);
        target_q10 = distance_ticks * ((int32_t)1 << PROFILE_FRACTION_BITS);
        position_q10 = 0;
        speed_q10 = 0;
        cruise_q10 = clamp32(cruise, 1, SPEED_LIMIT_Q10);
        accel_q10 = clamp32(accel, 1, cruise_q10);
        // speed**2 < 2**30, so braking cannot be due while 2*accel*remaining >= 2**30.
        brake_window_q10 = (int32_t)(((uint32_t)1 << 30) / (uint32_t)(2 * accel_q10)) - 1;
        done = distance_ticks == 0;
    }

    void stop() {
        speed_q10 = 0;
        done = true;
    }

    // 2 * accel * remaining for 0 < remaining, with the product < 2**32.
    static inline uint32_t braking_q10(int32_t remaining, uint16_t twice_accel) {
        const uint16_t high = (uint16_t)((uint16_t)((uint32_t)remaining >> 16) * twice_accel);
        return mul16u((uint16_t)remaining, twice_accel) + ((uint32_t)high << 16);
    }

    // Advances one control tick; returns the reference position in _q10 ticks.
    int32_t step() {
        if (done) return position_q10;
        const int32_t remaining = target_q10 - position_q10;
        int32_t speed = speed_q10;
        const int32_t accel = accel_q10;
        // 0 <= speed <= SPEED_LIMIT_Q10: its square on the 16 x 16 path. Within
        // the window, 0 < remaining and 2 * accel * remaining < 2**30 with
        // 2 * accel < 2**16: that product as 16 x 16 parts (its high part's
        // low word is all of it), not libgcc's 32 x 32 multiply.
        if (remaining <= brake_window_q10
                && (int32_t)mul16u((uint16_t)speed, (uint16_t)speed)
                       >= (int32_t)braking_q10(remaining, (uint16_t)(2 * accel))) {
            speed = speed - accel;
            if (speed < accel) speed = accel;  // crawl the last fraction rather than stop short
        } else if (speed < cruise_q10) {
            speed = speed + accel;
            if (speed > cruise_q10) speed = cruise_q10;
        }
        if (speed >= remaining) {
            position_q10 = target_q10;
            speed_q10 = 0;
            done = true;
        } else {
            position_q10 = position_q10 + speed;
            speed_q10 = speed;
        }
        return position_q10;
    }
};

}  // namespace alex_uno
#endif
