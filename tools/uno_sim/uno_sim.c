// uno_sim: an ATmega328P at 16 MHz in libsimavr, as a shared library that the
// host drives step by step (host/sim/avr/uno_sim.py, by ctypes). Built for a
// lockstep co-simulation where the caller owns time:
//   - uno_sim_run() runs until an absolute cycle target and returns; simavr's
//     sleep callback, which waits in wall-clock time, is replaced by one that
//     does not wait, so an idle firmware runs as fast as a busy one;
//   - input pin changes are queued at given cycles and applied inside the run;
//   - UART0 goes through this instance's own byte queues (no pty, no /tmp
//     name), so any number of instances can live in one process;
//   - marker pins log the cycle of each edge, so the caller gets cycles per
//     marked interval;
//   - the RAM between the end of .bss/.noinit and RAMEND is painted at load and
//     at every reset, so the deepest stack use can be read back;
//   - the EEPROM can be read and written from outside, every byte write the
//     firmware makes is logged (cycle, address, old and new value), and a
//     write can be made to last as on the part (EEPE set for that many cycles;
//     simavr 1.6 completes it at once), so a reset can land inside one.
// No instance shares state with another; the simavr logger is process-wide,
// so it routes each message to the instance it names.
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim_avr.h"
#include "sim_elf.h"
#include "avr_eeprom.h"
#include "avr_ioport.h"
#include "avr_uart.h"

#define UNO_SIM_FREQUENCY_HZ 16000000u
#define UNO_SIM_MCU "atmega328p"
// Data-space address where the 328P's SRAM starts (below it: registers, I/O).
#define SRAM_START 0x100u
#define PORTS 3                         // B, C, D
#define UART_QUEUE_BYTES (1u << 17)     // each way; a power of two
#define PIN_EVENTS 4096
#define MARKERS 8
#define MARKER_EDGES (1u << 16)         // a power of two
#define LOG_BYTES 4096
#define EEPROM_WRITES 4096              // the write log; a power of two

enum { STOP_DONE = 0, STOP_CRASHED = 1, STOP_SLEEPING = 2 };

typedef struct uno_sim uno_sim_t;

typedef struct {
    uint64_t cycle;
    uint8_t port;       // 0..2 for B..D
    uint8_t pin;
    uint8_t level;
} pin_event_t;

typedef struct {
    uint64_t cycle;
    uint8_t marker;
    uint8_t level;
} marker_edge_t;

typedef struct {
    uno_sim_t *sim;
    uint8_t index;
    uint8_t level;
} marker_t;

typedef struct {
    uint64_t cycle;     // when the firmware set EEPE
    uint16_t address;
    uint8_t old_value;
    uint8_t new_value;
} eeprom_write_t;

typedef struct {
    uint8_t data[UART_QUEUE_BYTES];
    uint64_t cycle[UART_QUEUE_BYTES];   // from the AVR: when the firmware wrote UDR0
    uint32_t head, tail;    // free-running; head - tail bytes queued
} byte_queue_t;

struct uno_sim {
    avr_t *avr;
    elf_firmware_t firmware;
    void (*core_reset)(avr_t *avr);

    uint64_t target_cycle;      // where the current (or last) run stops
    int running;
    int stop_flag;

    byte_queue_t to_avr;
    byte_queue_t from_avr;
    uint32_t from_avr_dropped;
    int rx_blocked;             // the UART cannot take a byte now (XOFF, or RX disabled)
    avr_irq_t *uart_input;

    avr_irq_t *pin_irq[PORTS][8];
    uint8_t driven_mask[PORTS];     // pins the host drives, and their levels
    uint8_t driven_level[PORTS];
    pin_event_t events[PIN_EVENTS];
    uint32_t n_events;

    marker_t markers[MARKERS];
    uint8_t n_markers;
    marker_edge_t edges[MARKER_EDGES];
    uint32_t edge_head, edge_tail;
    uint32_t edges_dropped;

    uint16_t paint_from;        // first painted address (the end of static RAM)
    uint8_t paint_pattern;
    uint16_t stack_low_before;  // deepest stack of earlier boots (ramend + 1 if none)

    uint32_t resets;            // every reset after the first (watchdog, harness)
    uint32_t harness_resets;

    avr_uart_t *uart;
    struct {
        avr_io_write_t c;
        void *param;
    } uart_writers[5];          // simavr's own writers of the registers that set the frame

    struct {
        avr_io_write_t c;
        void *param;
    } eecr_writer;              // simavr's EEPROM control register writer
    uint32_t eeprom_write_cycles;   // 0: simavr's instant writes
    int eeprom_busy;            // a timed write is in progress (EEPE held set)
    eeprom_write_t eeprom_writes[EEPROM_WRITES];
    uint32_t eeprom_head, eeprom_tail;
    uint32_t eeprom_writes_dropped;

    char log[LOG_BYTES];
    uint32_t log_len;
};

// ATmega328P UART0 registers (data space) and bits that set a frame's length.
#define R_UCSR0A 0xC0u
#define R_UCSR0B 0xC1u
#define R_UCSR0C 0xC2u
#define R_UBRR0L 0xC4u
#define R_UBRR0H 0xC5u
static const uint16_t FRAME_REGISTERS[5] = {R_UCSR0A, R_UCSR0B, R_UCSR0C, R_UBRR0L, R_UBRR0H};

// Messages simavr logs without an instance (the ELF reader).
static char loader_log[LOG_BYTES];
static uint32_t loader_log_len;

static void append_log(char *buffer, uint32_t *len, const char *format, va_list ap) {
    if (*len >= LOG_BYTES - 1) return;
    int n = vsnprintf(buffer + *len, LOG_BYTES - *len, format, ap);
    if (n > 0) *len += (uint32_t)n < LOG_BYTES - *len ? (uint32_t)n : LOG_BYTES - 1 - *len;
}

static void logger(avr_t *avr, const int level, const char *format, va_list ap) {
    if (!avr) {
        append_log(loader_log, &loader_log_len, format, ap);
        return;
    }
    uno_sim_t *sim = (uno_sim_t *)avr->custom.data;
    if (sim && level <= LOG_WARNING) append_log(sim->log, &sim->log_len, format, ap);
}

// simavr times a UART byte as if every frame had a parity bit (11 bits for 8N1),
// which makes the line 10 % slower than the Uno's. This recomputes the byte time
// from the registers, parity counted only when enabled (UPM01), after each
// write to any register that sets it (simavr reads them only at UBRR0L writes).
static void uart_frame_write(avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param) {
    uno_sim_t *sim = (uno_sim_t *)param;
    for (int i = 0; i < 5; ++i) {
        if (FRAME_REGISTERS[i] != addr) continue;
        if (sim->uart_writers[i].c) sim->uart_writers[i].c(avr, addr, v, sim->uart_writers[i].param);
        else avr_core_watch_write(avr, addr, v);
    }
    const uint8_t *d = avr->data;
    static const uint8_t data_bits[8] = {5, 6, 7, 8, 8, 8, 8, 9};
    uint32_t ubrr = d[R_UBRR0L] | ((uint32_t)(d[R_UBRR0H] & 0x0Fu) << 8);
    uint32_t bit = (ubrr + 1u) * 8u * ((d[R_UCSR0A] & 0x02u) ? 1u : 2u);        // U2X0
    uint32_t bits = 1u + data_bits[((d[R_UCSR0C] >> 1) & 3u) | (d[R_UCSR0B] & 0x04u)]
                    + ((d[R_UCSR0C] & 0x20u) ? 1u : 0u)                          // UPM01
                    + ((d[R_UCSR0C] & 0x08u) ? 2u : 1u);                         // USBS0
    sim->uart->cycles_per_byte = bit * bits;
}

static void hook_uart_frame(uno_sim_t *sim) {
    avr_t *avr = sim->avr;
    for (avr_io_t *io = avr->io_port; io; io = io->next)
        if (!strcmp(io->kind, "uart") && ((avr_uart_t *)io)->name == '0') sim->uart = (avr_uart_t *)io;
    if (!sim->uart) return;
    for (int i = 0; i < 5; ++i) {
        avr_io_addr_t a = AVR_DATA_TO_IO(FRAME_REGISTERS[i]);
        sim->uart_writers[i].c = avr->io[a].w.c;
        sim->uart_writers[i].param = avr->io[a].w.param;
        avr->io[a].w.c = uart_frame_write;
        avr->io[a].w.param = sim;
    }
}

// ATmega328P EEPROM registers (data space) and EECR bits.
#define R_EECR 0x3Fu
#define R_EEDR 0x40u
#define R_EEARL 0x41u
#define R_EEARH 0x42u
#define EECR_EEPE 0x02u
#define EECR_EEMPE 0x04u

static uint8_t *eeprom_cells(uno_sim_t *sim, uint16_t *size) {
    avr_eeprom_desc_t desc;
    memset(&desc, 0, sizeof desc);
    // simavr 1.6's GET returns -1 even when it succeeds: desc.ee says.
    avr_ioctl(sim->avr, AVR_IOCTL_EEPROM_GET, &desc);
    if (!desc.ee) return NULL;
    *size = (uint16_t)(sim->avr->e2end + 1u);
    return desc.ee;
}

static avr_cycle_count_t on_eeprom_done(avr_t *avr, avr_cycle_count_t when, void *param) {
    (void)when;
    uno_sim_t *sim = (uno_sim_t *)param;
    sim->eeprom_busy = 0;
    avr->data[R_EECR] &= (uint8_t)~EECR_EEPE;
    return 0;
}

// Every write of EECR: a byte write starts when EEPE is written with EEMPE
// set (simavr stores the byte at once). It is logged, and with
// eeprom_write_cycles EEPE stays set that long, as on the part, so the
// firmware's busy-wait lasts a real write's time.
static void eecr_write(avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param) {
    uno_sim_t *sim = (uno_sim_t *)param;
    const uint8_t *d = avr->data;
    int starts = !sim->eeprom_busy && (d[R_EECR] & EECR_EEMPE) && (v & EECR_EEPE);
    uint16_t size = 0;
    uint8_t *cells = eeprom_cells(sim, &size);
    uint16_t address = (uint16_t)((d[R_EEARL] | (d[R_EEARH] << 8)) & (size ? size - 1u : 0u));
    uint8_t old_value = cells ? cells[address] : 0xFF;
    if (sim->eeprom_busy) v &= (uint8_t)~(EECR_EEPE | EECR_EEMPE);   // ignored while programming
    if (sim->eecr_writer.c) sim->eecr_writer.c(avr, addr, v, sim->eecr_writer.param);
    else avr_core_watch_write(avr, addr, v);
    if (sim->eeprom_busy) {
        avr->data[R_EECR] |= EECR_EEPE;
        return;
    }
    if (!starts || !cells) return;
    if (sim->eeprom_head - sim->eeprom_tail >= EEPROM_WRITES) {
        sim->eeprom_writes_dropped++;
    } else {
        eeprom_write_t *w = &sim->eeprom_writes[sim->eeprom_head++ & (EEPROM_WRITES - 1)];
        w->cycle = avr->cycle;
        w->address = address;
        w->old_value = old_value;
        w->new_value = cells[address];
    }
    if (sim->eeprom_write_cycles) {
        sim->eeprom_busy = 1;
        avr->data[R_EECR] |= EECR_EEPE;
        avr_cycle_timer_register(avr, sim->eeprom_write_cycles, on_eeprom_done, sim);
    }
}

static void hook_eeprom(uno_sim_t *sim) {
    avr_t *avr = sim->avr;
    avr_io_addr_t a = AVR_DATA_TO_IO(R_EECR);
    sim->eecr_writer.c = avr->io[a].w.c;
    sim->eecr_writer.param = avr->io[a].w.param;
    avr->io[a].w.c = eecr_write;
    avr->io[a].w.param = sim;
}

// The default sleep callback waits in wall-clock time; time here is the caller's.
// simavr then advances the clock by 1 + how_long, one cycle past the timer that
// ends the sleep. Taking that cycle back lands every sleep exactly on its timer,
// so whether a run boundary (our stop timer) splits a sleep or not makes no
// difference to when the AVR wakes: the caller's step size cannot change what
// the firmware does. how_long is at least 1 (the next timer is in the future).
static void sleep_without_waiting(avr_t *avr, avr_cycle_count_t how_long) {
    (void)how_long;
    avr->cycle -= 1;
}

static uint32_t queue_count(const byte_queue_t *q) { return q->head - q->tail; }

static int queue_put(byte_queue_t *q, uint8_t byte, uint64_t cycle) {
    if (queue_count(q) >= UART_QUEUE_BYTES) return 0;
    q->cycle[q->head & (UART_QUEUE_BYTES - 1)] = cycle;
    q->data[q->head++ & (UART_QUEUE_BYTES - 1)] = byte;
    return 1;
}

// Hands queued bytes to simavr's UART until it signals XOFF; it then paces
// them into RXC at the programmed baud rate.
static void feed_uart(uno_sim_t *sim) {
    while (!sim->rx_blocked && queue_count(&sim->to_avr)) {
        uint8_t byte = sim->to_avr.data[sim->to_avr.tail++ & (UART_QUEUE_BYTES - 1)];
        avr_raise_irq(sim->uart_input, byte);
    }
}

static void on_uart_output(avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    uno_sim_t *sim = (uno_sim_t *)param;
    if (!queue_put(&sim->from_avr, (uint8_t)value, sim->avr->cycle)) sim->from_avr_dropped++;
}

static void on_uart_xon(avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    (void)value;
    uno_sim_t *sim = (uno_sim_t *)param;
    sim->rx_blocked = 0;
    feed_uart(sim);
}

static void on_uart_xoff(avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    uno_sim_t *sim = (uno_sim_t *)param;
    sim->rx_blocked = value != 0;
}

static void on_marker(avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    marker_t *m = (marker_t *)param;
    uno_sim_t *sim = m->sim;
    uint8_t level = value ? 1 : 0;
    if (level == m->level) return;
    m->level = level;
    if (sim->edge_head - sim->edge_tail >= MARKER_EDGES) {
        sim->edges_dropped++;
        return;
    }
    marker_edge_t *e = &sim->edges[sim->edge_head++ & (MARKER_EDGES - 1)];
    e->cycle = sim->avr->cycle;
    e->marker = m->index;
    e->level = level;
}

// Drives a pin from outside. The level is also set as the port's "external"
// value: simavr re-asserts a pulled-up input pin whenever the AVR writes its
// port, which would otherwise overwrite what the host drives.
static void drive_pin(uno_sim_t *sim, uint8_t port, uint8_t pin, uint8_t level) {
    uint8_t bit = (uint8_t)(1u << pin);
    sim->driven_mask[port] |= bit;
    if (level) sim->driven_level[port] |= bit;
    else sim->driven_level[port] &= (uint8_t)~bit;
    avr_ioport_external_t external;
    memset(&external, 0, sizeof external);
    external.name = (unsigned)('B' + port);
    external.mask = sim->driven_mask[port];
    external.value = sim->driven_level[port];
    avr_ioctl(sim->avr, AVR_IOCTL_IOPORT_SET_EXTERNAL('B' + port), &external);
    avr_raise_irq(sim->pin_irq[port][pin], level);
}

static avr_cycle_count_t on_pin_events(avr_t *avr, avr_cycle_count_t when, void *param) {
    (void)when;
    uno_sim_t *sim = (uno_sim_t *)param;
    uint32_t done = 0;
    while (done < sim->n_events && sim->events[done].cycle <= avr->cycle) {
        const pin_event_t *e = &sim->events[done++];
        drive_pin(sim, e->port, e->pin, e->level);
    }
    memmove(sim->events, sim->events + done, (sim->n_events - done) * sizeof sim->events[0]);
    sim->n_events -= done;
    return sim->n_events ? sim->events[0].cycle : 0;
}

static avr_cycle_count_t on_stop(avr_t *avr, avr_cycle_count_t when, void *param) {
    (void)avr;
    (void)when;
    ((uno_sim_t *)param)->stop_flag = 1;
    return 0;
}

static void arm_timers(uno_sim_t *sim) {
    avr_t *avr = sim->avr;
    if (sim->n_events) {
        uint64_t at = sim->events[0].cycle;
        avr_cycle_timer_register(avr, at > avr->cycle ? at - avr->cycle : 0, on_pin_events, sim);
    }
    if (sim->running) {
        uint64_t at = sim->target_cycle;
        avr_cycle_timer_register(avr, at > avr->cycle ? at - avr->cycle : 0, on_stop, sim);
    }
}

static void paint(uno_sim_t *sim) {
    avr_t *avr = sim->avr;
    if (sim->paint_from <= avr->ramend)
        memset(avr->data + sim->paint_from, sim->paint_pattern, avr->ramend + 1u - sim->paint_from);
}

static uint16_t stack_low_now(const uno_sim_t *sim) {
    const avr_t *avr = sim->avr;
    uint32_t a = sim->paint_from;
    while (a <= avr->ramend && avr->data[a] == sim->paint_pattern) a++;
    return (uint16_t)a;
}

// Every reset (the harness's, the watchdog's) clears simavr's cycle timers and
// the I/O registers; this puts back what the harness owns.
static void on_core_reset(avr_t *avr) {
    uno_sim_t *sim = (uno_sim_t *)avr->custom.data;
    if (sim->core_reset) sim->core_reset(avr);
    uint16_t low = stack_low_now(sim);
    if (low < sim->stack_low_before) sim->stack_low_before = low;
    paint(sim);
    sim->resets++;
    sim->eeprom_busy = 0;        // EECR is cleared; a write in flight ends here
    sim->rx_blocked = 1;         // until the firmware enables its receiver
    for (uint8_t p = 0; p < PORTS; ++p) {
        // The PIN registers were cleared; the host still drives its pins.
        uint16_t pin_register = (uint16_t)(0x23u + 3u * p);
        avr->data[pin_register] = (uint8_t)((avr->data[pin_register] & ~sim->driven_mask[p])
                                            | (sim->driven_level[p] & sim->driven_mask[p]));
    }
    for (uint8_t i = 0; i < sim->n_markers; ++i) sim->markers[i].level = 0;
    arm_timers(sim);
}

// --- the API (host/sim/avr/uno_sim.py) ---------------------------------------

const char *uno_sim_loader_log(void) { return loader_log; }

void uno_sim_free(uno_sim_t *sim) {
    if (!sim) return;
    if (sim->avr) {
        avr_terminate(sim->avr);
        free(sim->avr);
    }
    for (uint32_t i = 0; i < sim->firmware.symbolcount; ++i) free(sim->firmware.symbol[i]);
    free(sim->firmware.symbol);
    free(sim->firmware.flash);
    free(sim->firmware.eeprom);
    free(sim->firmware.fuse);
    free(sim->firmware.lockbits);
    free(sim);
}

// The ELF must already be checked as an AVR ELF (the caller does). paint_from
// 0 takes the ELF's _end, else its .data + .bss size above SRAM_START.
// Returns NULL and a message in error[] on failure.
uno_sim_t *uno_sim_new(const char *elf_path, uint16_t paint_from, uint8_t paint_pattern,
                       char *error, uint32_t error_len) {
    avr_global_logger_set(logger);
    uno_sim_t *sim = (uno_sim_t *)calloc(1, sizeof *sim);
    if (!sim) {
        snprintf(error, error_len, "out of memory");
        return NULL;
    }
    loader_log_len = 0;
    loader_log[0] = 0;
    if (elf_read_firmware(elf_path, &sim->firmware) != 0) {
        snprintf(error, error_len, "simavr cannot read %s: %s", elf_path, loader_log);
        uno_sim_free(sim);
        return NULL;
    }
    sim->avr = avr_make_mcu_by_name(UNO_SIM_MCU);
    if (!sim->avr) {
        snprintf(error, error_len, "this libsimavr has no %s", UNO_SIM_MCU);
        uno_sim_free(sim);
        return NULL;
    }
    avr_t *avr = sim->avr;
    avr->custom.data = sim;     // custom.init/deinit stay NULL: data is ours
    avr_init(avr);
    avr->log = LOG_WARNING;
    if ((uint64_t)sim->firmware.flashbase + sim->firmware.flashsize > (uint64_t)avr->flashend + 1) {
        snprintf(error, error_len, "%s has %u B of flash image; an ATmega328P holds %u B",
                 elf_path, (unsigned)(sim->firmware.flashbase + sim->firmware.flashsize),
                 (unsigned)(avr->flashend + 1));
        uno_sim_free(sim);
        return NULL;
    }
    if (SRAM_START + sim->firmware.datasize + sim->firmware.bsssize > (uint32_t)avr->ramend + 1) {
        snprintf(error, error_len, "%s needs %u B of static RAM; an ATmega328P has %u B",
                 elf_path, (unsigned)(sim->firmware.datasize + sim->firmware.bsssize),
                 (unsigned)(avr->ramend + 1 - SRAM_START));
        uno_sim_free(sim);
        return NULL;
    }
    avr_load_firmware(avr, &sim->firmware);
    avr->frequency = UNO_SIM_FREQUENCY_HZ;
    avr->sleep = sleep_without_waiting;

    if (!paint_from) {
        for (uint32_t i = 0; i < sim->firmware.symbolcount; ++i)
            if (!strcmp(sim->firmware.symbol[i]->symbol, "_end"))
                paint_from = (uint16_t)(sim->firmware.symbol[i]->addr & 0xFFFFu);
    }
    if (!paint_from)
        paint_from = (uint16_t)(SRAM_START + sim->firmware.datasize + sim->firmware.bsssize);
    sim->paint_from = paint_from;
    sim->paint_pattern = paint_pattern;
    sim->stack_low_before = (uint16_t)(avr->ramend + 1u);

    // The UART talks to our queues only: no polling usleep, no console echo.
    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    sim->uart_input = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    hook_uart_frame(sim);
    hook_eeprom(sim);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            on_uart_output, sim);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                            on_uart_xon, sim);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                            on_uart_xoff, sim);
    for (uint8_t p = 0; p < PORTS; ++p)
        for (uint8_t pin = 0; pin < 8; ++pin)
            sim->pin_irq[p][pin] = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B' + p), pin);

    sim->core_reset = avr->reset;
    avr->reset = on_core_reset;
    avr_reset(avr);
    sim->resets = 0;
    sim->stack_low_before = (uint16_t)(avr->ramend + 1u);   // the first scan saw no stack
    sim->target_cycle = avr->cycle;
    return sim;
}

void uno_sim_reset(uno_sim_t *sim) {
    sim->harness_resets++;
    avr_reset(sim->avr);
}

// Runs until the cycle counter reaches target (absolute). Returns STOP_DONE,
// STOP_CRASHED, or STOP_SLEEPING (asleep with interrupts off: nothing can
// wake it, so it stays there until a reset).
int uno_sim_run_until(uno_sim_t *sim, uint64_t target) {
    avr_t *avr = sim->avr;
    if (target > sim->target_cycle) sim->target_cycle = target;
    if (avr->state == cpu_Done) return STOP_SLEEPING;
    if (avr->state == cpu_Crashed || avr->state == cpu_Stopped) return STOP_CRASHED;
    if (avr->cycle >= target) return STOP_DONE;
    sim->stop_flag = 0;
    sim->running = 1;
    arm_timers(sim);
    feed_uart(sim);
    int reason = STOP_DONE;
    for (;;) {
        int state = avr_run(avr);
        if (state == cpu_Done) { reason = STOP_SLEEPING; break; }
        if (state == cpu_Crashed || state == cpu_Stopped) { reason = STOP_CRASHED; break; }
        if (sim->stop_flag || avr->cycle >= target) break;
    }
    sim->running = 0;
    avr_cycle_timer_cancel(avr, on_stop, sim);
    return reason;
}

uint64_t uno_sim_cycle(const uno_sim_t *sim) { return sim->avr->cycle; }
uint64_t uno_sim_target_cycle(const uno_sim_t *sim) { return sim->target_cycle; }
uint16_t uno_sim_ramend(const uno_sim_t *sim) { return sim->avr->ramend; }
int uno_sim_state(const uno_sim_t *sim) { return sim->avr->state; }
uint32_t uno_sim_pc(const uno_sim_t *sim) { return sim->avr->pc; }
uint32_t uno_sim_resets(const uno_sim_t *sim) { return sim->resets; }
uint32_t uno_sim_harness_resets(const uno_sim_t *sim) { return sim->harness_resets; }

// Copies n bytes of the data space (registers, I/O, SRAM) from addr.
int uno_sim_read(const uno_sim_t *sim, uint16_t addr, uint8_t *out, uint16_t n) {
    if ((uint32_t)addr + n > (uint32_t)sim->avr->ramend + 1) return -1;
    memcpy(out, sim->avr->data + addr, n);
    return 0;
}

// Writes SRAM only (not registers or I/O, which have side effects in simavr).
int uno_sim_write(uno_sim_t *sim, uint16_t addr, const uint8_t *data, uint16_t n) {
    if (addr < SRAM_START || (uint32_t)addr + n > (uint32_t)sim->avr->ramend + 1) return -1;
    memcpy(sim->avr->data + addr, data, n);
    return 0;
}

// The pins' levels: outputs as the AVR drives them, inputs as the PIN register.
uint8_t uno_sim_port_levels(const uno_sim_t *sim, uint8_t port) {
    const uint8_t *d = sim->avr->data;
    uint16_t pin = (uint16_t)(0x23u + 3u * port);
    uint8_t ddr = d[pin + 1];
    return (uint8_t)((d[pin + 2] & ddr) | (d[pin] & ~ddr));
}

// A pin change at an absolute cycle; at or before now it is applied at once.
// Returns -1 when the queue is full, -2 for a bad pin.
int uno_sim_pin_at(uno_sim_t *sim, uint8_t port, uint8_t pin, uint8_t level, uint64_t cycle) {
    if (port >= PORTS || pin > 7) return -2;
    level = level ? 1 : 0;
    if (cycle <= sim->avr->cycle) {
        drive_pin(sim, port, pin, level);
        return 0;
    }
    if (sim->n_events >= PIN_EVENTS) return -1;
    uint32_t at = sim->n_events;
    while (at > 0 && sim->events[at - 1].cycle > cycle) at--;      // stable for equal cycles
    memmove(sim->events + at + 1, sim->events + at, (sim->n_events - at) * sizeof sim->events[0]);
    sim->events[at].cycle = cycle;
    sim->events[at].port = port;
    sim->events[at].pin = pin;
    sim->events[at].level = level;
    sim->n_events++;
    if (at == 0) arm_timers(sim);
    return 0;
}

uint32_t uno_sim_pending_pin_events(const uno_sim_t *sim) { return sim->n_events; }

// Queues bytes for the AVR's RX; returns how many fit.
uint32_t uno_sim_uart_send(uno_sim_t *sim, const uint8_t *data, uint32_t n) {
    uint32_t i = 0;
    while (i < n && queue_put(&sim->to_avr, data[i], 0)) i++;
    feed_uart(sim);
    return i;
}

uint32_t uno_sim_uart_pending(const uno_sim_t *sim) { return queue_count(&sim->to_avr); }

// Drops the bytes not yet handed to the AVR (what a line would lose while the
// receiver is off, e.g. during a reset); returns how many.
uint32_t uno_sim_uart_discard(uno_sim_t *sim) {
    uint32_t n = queue_count(&sim->to_avr);
    sim->to_avr.tail = sim->to_avr.head;
    return n;
}

// Takes up to max bytes the AVR sent, and (if cycles is not NULL) the cycle at
// which the firmware wrote each to UDR0: the byte is on the wire for the next
// 10 bit times after it. Returns how many.
uint32_t uno_sim_uart_receive(uno_sim_t *sim, uint8_t *out, uint64_t *cycles, uint32_t max) {
    uint32_t i = 0;
    while (i < max && queue_count(&sim->from_avr)) {
        uint32_t at = sim->from_avr.tail++ & (UART_QUEUE_BYTES - 1);
        if (cycles) cycles[i] = sim->from_avr.cycle[at];
        out[i++] = sim->from_avr.data[at];
    }
    return i;
}

uint32_t uno_sim_uart_dropped(const uno_sim_t *sim) { return sim->from_avr_dropped; }

// Logs the edges of a pin; returns the marker's index, or -1 (full), -2 (bad pin).
int uno_sim_marker_add(uno_sim_t *sim, uint8_t port, uint8_t pin) {
    if (port >= PORTS || pin > 7) return -2;
    if (sim->n_markers >= MARKERS) return -1;
    marker_t *m = &sim->markers[sim->n_markers];
    m->sim = sim;
    m->index = sim->n_markers;
    m->level = (uint8_t)((uno_sim_port_levels(sim, port) >> pin) & 1u);
    avr_irq_register_notify(sim->pin_irq[port][pin], on_marker, m);
    return sim->n_markers++;
}

// Takes up to max logged edges (cycle, marker index, level); returns how many.
uint32_t uno_sim_marker_edges(uno_sim_t *sim, uint64_t *cycles, uint8_t *markers, uint8_t *levels,
                              uint32_t max) {
    uint32_t i = 0;
    while (i < max && sim->edge_head != sim->edge_tail) {
        const marker_edge_t *e = &sim->edges[sim->edge_tail++ & (MARKER_EDGES - 1)];
        cycles[i] = e->cycle;
        markers[i] = e->marker;
        levels[i] = e->level;
        i++;
    }
    return i;
}

uint32_t uno_sim_marker_dropped(const uno_sim_t *sim) { return sim->edges_dropped; }

uint16_t uno_sim_paint_from(const uno_sim_t *sim) { return sim->paint_from; }

// The lowest address the stack has written since load (ramend + 1 if none):
// the first byte above the static RAM that lost the paint, over every boot.
uint16_t uno_sim_stack_low(const uno_sim_t *sim) {
    uint16_t now = stack_low_now(sim);
    return now < sim->stack_low_before ? now : sim->stack_low_before;
}

const char *uno_sim_log(const uno_sim_t *sim) { return sim->log; }

// The value of an ELF symbol (data symbols carry avr-gcc's 0x800000 offset), or -1.
int64_t uno_sim_symbol(const uno_sim_t *sim, const char *name) {
    for (uint32_t i = 0; i < sim->firmware.symbolcount; ++i)
        if (!strcmp(sim->firmware.symbol[i]->symbol, name)) return sim->firmware.symbol[i]->addr;
    return -1;
}

// The EEPROM from outside (no cycles pass): n bytes at address. -1 if out of range.
int uno_sim_eeprom_read(uno_sim_t *sim, uint16_t address, uint8_t *out, uint16_t n) {
    uint16_t size = 0;
    uint8_t *cells = eeprom_cells(sim, &size);
    if (!cells || (uint32_t)address + n > size) return -1;
    memcpy(out, cells + address, n);
    return 0;
}

int uno_sim_eeprom_write(uno_sim_t *sim, uint16_t address, const uint8_t *data, uint16_t n) {
    uint16_t size = 0;
    uint8_t *cells = eeprom_cells(sim, &size);
    if (!cells || (uint32_t)address + n > size) return -1;
    memcpy(cells + address, data, n);
    return 0;
}

// How many cycles a byte write keeps EEPE set (0: simavr's instant writes).
void uno_sim_eeprom_write_cycles(uno_sim_t *sim, uint32_t cycles) { sim->eeprom_write_cycles = cycles; }

// Takes up to max logged byte writes; returns how many.
uint32_t uno_sim_eeprom_writes(uno_sim_t *sim, uint64_t *cycles, uint16_t *addresses,
                               uint8_t *olds, uint8_t *news, uint32_t max) {
    uint32_t i = 0;
    while (i < max && sim->eeprom_head != sim->eeprom_tail) {
        const eeprom_write_t *w = &sim->eeprom_writes[sim->eeprom_tail++ & (EEPROM_WRITES - 1)];
        cycles[i] = w->cycle;
        addresses[i] = w->address;
        olds[i] = w->old_value;
        news[i] = w->new_value;
        i++;
    }
    return i;
}

uint32_t uno_sim_eeprom_writes_dropped(const uno_sim_t *sim) { return sim->eeprom_writes_dropped; }
