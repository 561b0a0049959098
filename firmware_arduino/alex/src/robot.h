// The robot: the command table over the brain, the link watchdog, telemetry.
// A port, operation for operation, of shared/drive/robot.py on top of the
// protocol endpoint (endpoint.h): the same reply bytes for the same command
// bytes, the same telemetry frames at the same ticks.
//
// The endpoint hands each decoded command to handle_command(), which checks it
// (range, session, state: robot.py's handle_command and _refusal) and then
// runs one case of a stateless switch from msg id to a call on the brain and a
// reply, in the style of Pybricks' pbsys_command(): bytes are decoded elsewhere.
// Rules (docs/protocol.md §6-7): an out-of-range field is NACKed with its
// index; gains or parameters the integer path cannot hold with detail 255;
// motion commands are refused while DISCONNECTED; motion and SET_* commands
// are refused with *no session* until a HELLO since boot; the link watchdog,
// armed by the first motion command or HEARTBEAT since boot and never
// disarmed, stops a motion (STOPPED) after HEARTBEAT's timeout, or
// WATCHDOG_DEFAULT_MS, without a valid command frame; CLEAR zeroes the
// encoder counts; a HELLO of another protocol version gets VERSION but takes
// no session;
// SAVE writes the gains and parameters as set to the EEPROM (settings_store.h
// over storage.h, which the hardware layer implements), refused while a
// motion runs, and power_on loads a valid stored image instead of the defaults;
// power_on counts the boot, the first HELLO a blank EEPROM sees draws the
// robot id, GET_IDENTITY reports both (identity_store.h); a HEARTBEAT of a
// session another host's HELLO replaced gets *session taken*.
//
// The sketch calls receive() with the UART's bytes and tick() every loop pass;
// the brain runs when its 10 ms period is due. No heap; times are uint32 ms
// (they wrap after 49.7 days, where shared/'s ints go on).
#ifndef ALEX_ROBOT_H
#define ALEX_ROBOT_H
#include <stdint.h>
#include "drive_brain.h"
#include "drive_config.h"
#include "endpoint.h"
#include "frame.h"
#include "identity_store.h"
#include "protocol_table.h"
#include "settings_store.h"

#ifndef ALEX_BUILD_ID
#define ALEX_BUILD_ID 0
#endif

namespace alex_uno {

static inline uint16_t saturate_u16(uint32_t value) { return value < 0xFFFF ? (uint16_t)value : 0xFFFF; }

// STATUS's counters: saturate_u16(value), little-endian. One called copy
// (command time): six inline saturations were a compare and select each.
static __attribute__((noinline)) void put_le16_saturated(uint8_t *p, uint32_t value) {
    put_le16(p, saturate_u16(value));
}

class Robot {
public:
    explicit Robot(uint32_t boot_ms = 0, const DriveSettings &settings = default_settings())
        : build_id((uint32_t)ALEX_BUILD_ID), capabilities(DEFAULT_CAPABILITIES), brain(settings, BLANK),
          endpoint(*this, BLANK) {
        start(boot_ms);  // the brain built blank is powered on already
    }

    // Everything a reset forgets: the encoder counters restart at 0; gains and
    // parameters are the stored ones if the EEPROM holds a valid image, else
    // the boot ones (the compiled-in defaults).
    void power_on(uint32_t now_ms) {
        brain.power_on();
        start(now_ms);
    }

    // Bytes from the UART; replies go to sink.write(const uint8_t *data, uint8_t n).
    template <class Sink>
    void receive(const uint8_t *data, uint16_t n, uint32_t now_ms, Sink &sink) {
        endpoint.receive(data, n, now_ms, sink);
    }

    // Every loop pass: control() then telemetry() (robot.py's tick). The
    // sketch makes the two calls itself, with the motors' write between them:
    // the timed control tick ends there, and telemetry's framing and UART
    // queuing run after it (alex.ino).
    template <class Sink>
    void tick(uint32_t now_ms, int32_t left_ticks, int32_t right_ticks, uint8_t tx_room, Sink &sink) {
        control(now_ms, left_ticks, right_ticks);
        after_control();
        telemetry(now_ms, tx_room, sink);
    }

    // What robot.py's tick also does before its telemetry, deferred by the
    // brain's control() to after the motors' write (drive_brain.h
    // finish_tick: the pose, a GOTO_SETPOINT's straight leg's set-up).
    void after_control() {
        if (ticked_) brain.finish_tick();  // in a pass that ran it
    }

    // Whether control() at now_ms runs the brain.
    bool control_due(uint32_t now_ms) const { return wrap_diff(now_ms, next_control_ms) >= 0; }

    // robot.py commands_open: whether received bytes are handled at now_ms,
    // after control(): not while the next control tick is COMMAND_GUARD_MS
    // or less away (the longest command then ends before its millisecond).
    bool commands_open(uint32_t now_ms) const {
        return wrap_diff(next_control_ms, now_ms) > (int32_t)COMMAND_GUARD_MS;
    }

    // The brain when its period is due, the link watchdog. left/right_ticks
    // are the raw encoder counts (their zero is taken at the first call).
    void control(uint32_t now_ms, int32_t left_ticks, int32_t right_ticks) {
        if (!encoders_zeroed) {
            left_offset = left_ticks;
            right_offset = right_ticks;
            encoders_zeroed = true;
        }
        ticked_ = control_due(now_ms);
        if (ticked_) {
            next_control_ms += CONTROL_PERIOD_MS;
            if (wrap_diff(now_ms, next_control_ms) >= 0)  // fell behind: resynchronise, never burst
                next_control_ms = now_ms + CONTROL_PERIOD_MS;
            brain.control(now_ms, wrap_diff(left_ticks, left_offset), wrap_diff(right_ticks, right_offset));
        }
        if (watchdog_armed && is_motion_state(brain.state)
                && now_ms - endpoint.last_rx_ms >= (uint32_t)watchdog_timeout_ms()) {
            brain.stop();
            ++watchdog_stops;
        }
    }

    int16_t left_pwm() const { return brain.left_pwm; }    // signed, -255..255: sign = direction
    int16_t right_pwm() const { return brain.right_pwm; }
    uint8_t state() const { return brain.state; }          // STATE_* of protocol_table.h
    bool ticked() const { return ticked_; }                // whether the last tick() ran the brain
    // How long a motion runs without a valid command frame.
    uint16_t watchdog_timeout_ms() const { return watchdog_ms ? watchdog_ms : WATCHDOG_DEFAULT_MS; }

    // -- the endpoint's handler --------------------------------------------------
    // The checks every command passes, then its case of the command switch.
    template <class E>
    void handle_command(E &ep, const Command &c, uint32_t now_ms) {
        const int8_t bad_field = first_out_of_range(c.msg_id, c.payload);
        if (bad_field >= 0) {
            ep.nack(c.seq, c.msg_id, ERR_OUT_OF_RANGE, (uint8_t)bad_field);
        } else if (session_id == 0 && in_mask(SESSION_COMMAND_MASK, c.msg_id)) {
            // No HELLO since this board booted: no host has armed the
            // watchdog, and the host that sent this may not know we reset.
            ep.nack(c.seq, c.msg_id, ERR_NO_SESSION);
        } else {
            const uint8_t error = refusal(c);
            if (error != ERR_NONE)
                ep.nack(c.seq, c.msg_id, error);
            else
                run_command(ep, c, now_ms);
        }
    }

    uint32_t build_id;          // VERSION.build_id: ALEX_BUILD_ID
    uint16_t capabilities;
    DriveBrain brain;
    Endpoint<Robot> endpoint;
    // From here to the end, what power_on() zeroes (with a byte loop).
    uint16_t session_id;
    uint32_t boot_ms;
    uint16_t watchdog_ms;       // HEARTBEAT's timeout; 0: WATCHDOG_DEFAULT_MS
    bool watchdog_armed;
    uint32_t watchdog_stops;
    uint16_t telemetry_rate_hz;
    uint32_t telemetry_skipped;
    uint8_t settings;  // STATUS.settings: SETTINGS_* of this boot
    uint8_t identity[IDENTITY_BYTES];  // identity_store.h's record: read (the boot counted) at power-on

private:
    // power_on() but the brain's (robot.py's power_on, whose brain.power_on()
    // touches nothing of the rest, so it may come first).
    void start(uint32_t now_ms) {
        // The robot's own state, every field from session_id to the object's
        // end (declared last, in this order, for it), is 0 after a reset but
        // for the times below: one byte loop, not a store per field.
        for (uint8_t *b = (uint8_t *)&session_id; b != (uint8_t *)(this + 1); ++b) *b = 0;
        endpoint.power_on(now_ms);
        settings = load_settings();
        identity_power_on(identity);
        // The three times are now_ms; zeroed above, so only a later time
        // stores them (the sketch's robot boots at 0: its constructor has no
        // stores left here, where it had 12 four-byte ones of 0).
        if (now_ms != 0) {
            boot_ms = now_ms;
            telemetry_base_ms = now_ms;  // restart_telemetry(): its count and next time are 0 (above)
            next_control_ms = now_ms;
        }
    }

    // robot.py _load_settings: the brain from the stored image, as SET_PARAMS
    // and SET_GAINS would take it, or from the defaults (an image in range on
    // the wire that this build's integer path refuses counts as rejected).
    uint8_t load_settings() {
        uint8_t image[IMAGE_BYTES];
        const uint8_t check = settings_load_image(image);
        const bool applied = check == IMAGE_OK
                             && brain.configure(params_from_wire(image + IMAGE_PARAMS_OFFSET))
                             && brain.set_gains(gains_from_wire(image + IMAGE_GAINS_OFFSET));
        if (!applied) {
            brain.configure(default_params());
            brain.set_gains(default_gains());
        }
        return settings_status(check, applied);
    }

    static bool in_mask(uint32_t mask, uint8_t msg_id) { return msg_id < 32 && ((mask >> msg_id) & 1); }

    // robot.py _refusal: ERR_NONE, or why the command is refused in this state.
    uint8_t refusal(const Command &c) const {
        const uint8_t s = brain.state;
        if (in_mask(MOTION_COMMAND_MASK, c.msg_id)) {
            if (s == STATE_DISCONNECTED) return ERR_DISCONNECTED;
            if (s == STATE_TURNING || s == STATE_MOVING
                    || (s == STATE_DRIVING && c.msg_id != ID_DRIVE_OPEN_LOOP))
                return ERR_BUSY;
        } else if (c.msg_id == ID_SET_PARAMS || c.msg_id == ID_CLEAR || c.msg_id == ID_SAVE) {
            if (is_motion_state(s)) return ERR_NOT_ALLOWED;
        } else if (c.msg_id == ID_HEARTBEAT && get_le16(c.payload) != session_id) {
            // No HELLO since this board booted, or another host's since.
            return session_id == 0 ? ERR_NO_SESSION : ERR_SESSION_TAKEN;
        }
        return ERR_NONE;
    }

    // The command table: one case per command, a call on the brain and a reply.
    // Not inlined: LTO inlines it into loop() once it grows, +1 KB of flash.
    template <class E>
    __attribute__((noinline)) void run_command(E &ep, const Command &c, uint32_t now_ms) {
        const uint8_t *v = c.payload;
        switch (c.msg_id) {
        case ID_HELLO: {
            // A host of another version learns ours from VERSION, and that
            // is all: it takes no session from the host that can command us.
            if (ep.decoder.version == PROTOCOL_VERSION) {
                session_id = get_le16(v);
                ep.forget_history();
                identity_draw(identity, now_ms);  // a blank EEPROM's first HELLO: the id for good
            }
            uint8_t p[SIZE_VERSION];
            p[0] = PROTOCOL_VERSION;
            put_le32(p + 1, build_id);
            put_le16(p + 5, capabilities);
            p[7] = MAX_FRAME_BYTES;
            put_le16(p + 8, session_id);
            ep.reply(c.seq, ID_VERSION, p, SIZE_VERSION);
            return;
        }
        case ID_PING:
            break;
        case ID_STOP:
            brain.stop();
            break;
        case ID_DRIVE_OPEN_LOOP:
            watchdog_armed = true;
            brain.start_open_loop((int16_t)get_le16(v), (int16_t)get_le16(v + 2), get_le16(v + 4),
                                  now_ms);
            break;
        case ID_MOVE:
            watchdog_armed = true;
            brain.start_move((int16_t)get_le16(v), get_le16(v + 2));
            break;
        case ID_TURN:
            watchdog_armed = true;
            brain.start_turn((int16_t)get_le16(v), get_le16(v + 2));
            break;
        case ID_GOTO_SETPOINT:
            watchdog_armed = true;
            brain.start_setpoint(v[0], get_le16(v + 1));
            break;
        case ID_SET_GAINS:
            if (!brain.set_gains(gains_from_wire(v))) {
                ep.nack(c.seq, c.msg_id, ERR_OUT_OF_RANGE);
                return;
            }
            break;
        case ID_GET_GAINS: {
            uint8_t p[SIZE_GAINS];
            gains_to_wire(brain.applied_gains(), p);
            ep.reply(c.seq, ID_GAINS, p, SIZE_GAINS);
            return;
        }
        case ID_SET_PARAMS:
            if (!brain.configure(params_from_wire(v))) {
                ep.nack(c.seq, c.msg_id, ERR_OUT_OF_RANGE);
                return;
            }
            break;
        case ID_GET_PARAMS: {
            uint8_t p[SIZE_PARAMS];
            params_to_wire(brain.params, p);
            ep.reply(c.seq, ID_PARAMS, p, SIZE_PARAMS);
            return;
        }
        case ID_GET_STATUS:
            status(ep, c.seq, now_ms);
            return;
        case ID_GET_IDENTITY: {
            uint8_t p[SIZE_IDENTITY];
            for (uint8_t i = 0; i < 6; ++i) p[i] = identity[i];  // robot_id, boot_count
            put_le32(p + 6, now_ms - boot_ms);
            put_le32(p + 10, build_id);
            ep.reply(c.seq, ID_IDENTITY, p, SIZE_IDENTITY);
            return;
        }
        case ID_CLEAR:
            // The counts restart at 0 here: the encoders' zero moves to where
            // the wheels are now, and the brain counts from 0 with the odometry.
            left_offset += brain.last_left;
            right_offset += brain.last_right;
            brain.clear();
            brain.zero_counts();
            ep.clear_counters();
            ep.last_error = ERR_NONE;
            watchdog_stops = 0;
            break;
        case ID_HEARTBEAT:
            watchdog_ms = get_le16(v + 2);
            watchdog_armed = true;
            break;
        case ID_SET_TELEMETRY:
            telemetry_rate_hz = get_le16(v);
            restart_telemetry(now_ms);
            break;
        case ID_SAVE: {
            // The values as set (what SET_GAINS carried), not as applied:
            // loading them at power-on rebuilds exactly these controllers.
            // Into the slot power-on would not load, sealed last (settings_store.h).
            uint8_t image[IMAGE_BYTES];  // the payloads written in place
            const SettingsFound newest = settings_find(image);
            gains_to_wire(brain.gains, image + IMAGE_GAINS_OFFSET);
            params_to_wire(brain.params, image + IMAGE_PARAMS_OFFSET);
            if (settings_save_image(image, newest) != IMAGE_OK) {  // only compiled-in values can be out of range
                ep.nack(c.seq, c.msg_id, ERR_OUT_OF_RANGE);
                return;
            }
            break;
        }
        default:
            return;  // unreachable: the decoder passes command ids of the table only
        }
        ep.ack(c.seq, c.msg_id);
    }

    template <class E>
    void status(E &ep, uint8_t seq, uint32_t now_ms) {
        const FrameDecoder &d = ep.decoder;
        const uint32_t crc_errors = d.counts[REJECT_CRC];
        uint8_t p[SIZE_STATUS];
        p[0] = brain.state;
        p[1] = brain.stalled ? ERR_STALLED : ep.last_error;  // robot.py status_values
        put_le32(p + 2, (uint32_t)brain.last_left);
        put_le32(p + 6, (uint32_t)brain.last_right);
        put_le32(p + 10, (uint32_t)brain.x_mm());
        put_le32(p + 14, (uint32_t)brain.y_mm());
        put_le32(p + 18, (uint32_t)brain.heading_mdeg());
        put_le32(p + 22, now_ms - boot_ms);
        put_le16_saturated(p + 26, d.counts[RESULT_FRAME]);
        put_le16_saturated(p + 28, crc_errors);
        put_le16_saturated(p + 30, d.rejects() - crc_errors);
        put_le16_saturated(p + 32, ep.nacks_sent);
        put_le16_saturated(p + 34, ep.duplicates);
        put_le16(p + 36, telemetry_rate_hz);
        put_le16_saturated(p + 38, watchdog_stops);
        p[40] = settings;
        ep.reply(seq, ID_STATUS, p, SIZE_STATUS);
    }

    // -- telemetry ---------------------------------------------------------------
    // robot.py: due = (now - base) * rate // 1000 frames by now; one is sent
    // when due reaches the count (and the count jumps ahead if it fell
    // behind: skip, never burst). Instead of two 32-bit divisions every loop
    // pass, the elapsed time at which due next reaches the count is kept, and
    // due itself is computed only then: the same frames at the same calls.
    void restart_telemetry(uint32_t now_ms) {
        telemetry_base_ms = now_ms;
        telemetry_count = 0;
        telemetry_next_ms = 0;
    }

    // floor(elapsed * rate / 1000) without overflow.
    static uint32_t frames_due(uint32_t elapsed_ms, uint16_t rate) {
        return (elapsed_ms / 1000) * rate + (elapsed_ms % 1000) * rate / 1000;
    }

    // The least elapsed time at which frames_due() >= count: ceil(count * 1000 / rate).
    static uint32_t due_at_ms(uint32_t count, uint16_t rate) {
        const uint32_t whole = count / rate, part = count % rate;
        if (whole > 0xFFFFFFFFu / 1000u - 1) return 0xFFFFFFFFu;  // beyond uint32 time
        return whole * 1000 + (part * 1000 + rate - 1) / rate;
    }

public:
    // A frame when one is due (robot.py's telemetry). tx_room is the free
    // bytes in the TX buffer: a frame that does not fit is skipped (and
    // counted) without using a sequence number.
    template <class Sink>
    void telemetry(uint32_t now_ms, uint8_t tx_room, Sink &sink) {
        const uint16_t rate = telemetry_rate_hz;
        if (!rate) return;
        const uint32_t elapsed = now_ms - telemetry_base_ms;
        if (elapsed < telemetry_next_ms) return;  // due < count
        const uint32_t due = frames_due(elapsed, rate);
        if (due > telemetry_count + 1) telemetry_count = due;  // fell behind: skip, never burst
        ++telemetry_count;
        telemetry_next_ms = due_at_ms(telemetry_count, rate);
        if (tx_room < TELEMETRY_FRAME_BYTES) {
            ++telemetry_skipped;
            return;
        }
        uint8_t p[SIZE_TELEMETRY];
        put_le32(p, now_ms - boot_ms);
        p[4] = brain.state;
        put_le32(p + 5, (uint32_t)brain.last_left);
        put_le32(p + 9, (uint32_t)brain.last_right);
        put_le16(p + 13, (uint16_t)brain.left_speed_tps);
        put_le16(p + 15, (uint16_t)brain.right_speed_tps);
        put_le16(p + 17, (uint16_t)brain.left_pwm);
        put_le16(p + 19, (uint16_t)brain.right_pwm);
        for (uint8_t g = 0; g < 3; ++g)  // in use, after fuzzy tuning
            put_le32(p + 21 + 4 * g, (uint32_t)brain.left_gain_q16(g));
        endpoint.telemetry(p, SIZE_TELEMETRY, sink);
    }

public:
    // The rest of what power_on() zeroes: public as the fields above are, so
    // that every data member has one access control. Robot is then
    // standard-layout: its members lie in declaration order (the byte loop of
    // start() relies on it) and the co-simulation's offsetof is defined.
    // Only this class's methods write them.
    uint32_t telemetry_base_ms;
    uint32_t telemetry_count;
    uint32_t telemetry_next_ms;  // elapsed since base at which the next frame is due
    uint32_t next_control_ms;
    bool ticked_;
    bool encoders_zeroed;
    int32_t left_offset, right_offset;
};

// start()'s byte loop and the co-simulation's offsetof need declaration order
// and a defined layout (GCC's builtin: the AVR has no <type_traits>).
static_assert(__is_standard_layout(Robot), "Robot must stay standard-layout");

}  // namespace alex_uno
#endif
