# The uno_sim harness: build/libuno_sim.so over Debian's libsimavr
# (apt-get install simavr libsimavr-dev), loaded by host/sim/avr/uno_sim.py.
#   make -C tools/uno_sim                 the library
#   make -C tools/uno_sim test-programs   the AVR programs of tests/test_uno_sim.py
#                                         and tests/test_firmware_sleep_race.py
#                                         (needs gcc-avr avr-libc)
#   make -C tools/uno_sim bench           build/bench/*.elf, the cycles benchmark of
#                                         `alex firmware cycles` (gcc-avr avr-libc),
#                                         one ELF per group of sections (flash is 32 KB)
#   make -C tools/uno_sim bench-trace     build/bench/tick_trace.elf, the Robot's steps traced
#   make -C tools/uno_sim clean
BUILD := build
SIMAVR_INCLUDE ?= /usr/include/simavr
CC ?= cc
CFLAGS ?= -O2 -g
override CFLAGS += -std=gnu11 -fPIC -Wall -Wextra -Werror -I$(SIMAVR_INCLUDE)
LDLIBS := -lsimavr -lsimavrparts -lpthread

AVR_CC ?= avr-gcc
AVR_CFLAGS := -mmcu=atmega328p -DF_CPU=16000000UL -Os -std=gnu11 -Wall -Wextra -Werror
AVR_CXX ?= avr-g++
PYTHON ?= python3
FIRMWARE_SRC := ../../firmware_arduino/alex/src
VECTORS := ../../tests/vectors
# Each group's flags: the fuzzy-PID path's are tools/bench/avr_fuzzy_uno.py's
# (what it was tuned with), the decoder's tools/bench/avr_protocol.py's, and
# the Robot's the sketch's (Arduino.mk's -Os -flto and firmware_arduino/
# Makefile's -mcall-prologues -mrelax -mstrict-X). BENCH_OPT='...' sets every group's.
BENCH_OPT_fuzzy ?= -O3 -fno-tree-pre -fno-reorder-blocks -mrelax
BENCH_OPT_frame ?= -Os -mrelax
BENCH_OPT_tick ?= -Os -flto -mrelax -mcall-prologues -mstrict-X
BENCH_OPT_tick_trace = $(BENCH_OPT_tick)
ifdef BENCH_OPT
BENCH_OPT_fuzzy := $(BENCH_OPT)
BENCH_OPT_frame := $(BENCH_OPT)
BENCH_OPT_tick := $(BENCH_OPT)
endif
BENCH_CXXFLAGS = -mmcu=atmega328p -DF_CPU=16000000UL $(BENCH_OPT_$*) -std=gnu++11 -Wall -Wextra \
	-Werror -fno-threadsafe-statics -I$(FIRMWARE_SRC) -I$(BUILD)/bench
TEST_PROGRAMS := $(patsubst test/%.c,$(BUILD)/test/%.elf,$(wildcard test/*.c))
# test/sleep_race.cpp over the sketch's own hal/sleep.h and hal/clock.cpp:
# sleep_race.elf the fixed loop; sleep_race_racy.elf (-DSLEEP_RACE_RACY) and
# sleep_race_unguarded.elf (-DSLEEP_RACE_UNGUARDED) the negative controls.
SLEEP_RACE_CXXFLAGS := -mmcu=atmega328p -DF_CPU=16000000UL -Os -std=gnu++11 -Wall -Wextra \
	-Werror -I$(FIRMWARE_SRC)
SLEEP_RACE_SRC := test/sleep_race.cpp $(FIRMWARE_SRC)/hal/clock.cpp
SLEEP_RACE_DEPS := $(SLEEP_RACE_SRC) $(FIRMWARE_SRC)/hal/sleep.h $(FIRMWARE_SRC)/hal/clock.h \
	Makefile
TEST_PROGRAMS += $(addprefix $(BUILD)/test/,sleep_race.elf sleep_race_racy.elf \
	sleep_race_unguarded.elf)

all: $(BUILD)/libuno_sim.so

$(BUILD)/libuno_sim.so: uno_sim.c Makefile | $(BUILD)
	$(CC) $(CFLAGS) -shared -o $@.tmp $< $(LDLIBS)
	mv $@.tmp $@

test-programs: $(TEST_PROGRAMS)

$(BUILD)/test/%.elf: test/%.c Makefile | $(BUILD)/test
	$(AVR_CC) $(AVR_CFLAGS) -o $@ $<

$(BUILD)/test/sleep_race.elf: $(SLEEP_RACE_DEPS) | $(BUILD)/test
	$(AVR_CXX) $(SLEEP_RACE_CXXFLAGS) -o $@ $(SLEEP_RACE_SRC)

$(BUILD)/test/sleep_race_%.elf: $(SLEEP_RACE_DEPS) | $(BUILD)/test
	$(AVR_CXX) $(SLEEP_RACE_CXXFLAGS) -DSLEEP_RACE_$(shell echo $* | tr a-z A-Z) -o $@ \
		$(SLEEP_RACE_SRC)

BENCH_GROUPS := fuzzy frame tick
bench: $(patsubst %,$(BUILD)/bench/%.elf,$(BENCH_GROUPS))

# The tick group's diagnostic build: it also traces each step over UART0.
bench-trace: $(BUILD)/bench/tick_trace.elf

$(BUILD)/bench/bench_data.h: bench/bench_data.py $(VECTORS)/fuzzy_pid_uno.json \
		$(VECTORS)/protocol_frames.json $(VECTORS)/protocol_decoder.json \
		$(VECTORS)/drive_ticks.json $(wildcard ../../shared/*.py ../../shared/*/*.py) | $(BUILD)/bench
	$(PYTHON) bench/bench_data.py $@

# Rebuilt when the flags change too (they are part of what is timed).
$(BUILD)/bench/%.opt: FORCE | $(BUILD)/bench
	@echo '$(BENCH_OPT_$*)' | cmp -s - $@ || echo '$(BENCH_OPT_$*)' > $@

$(BUILD)/bench/%.elf: bench/bench.cpp $(BUILD)/bench/bench_data.h $(BUILD)/bench/%.opt \
		$(wildcard $(FIRMWARE_SRC)/*.h) Makefile
	$(AVR_CXX) $(BENCH_CXXFLAGS) -DBENCH_$(shell echo $* | tr a-z A-Z) -o $@ $<

$(BUILD) $(BUILD)/test $(BUILD)/bench:
	mkdir -p $@

clean:
	rm -rf $(BUILD)

# Kept between runs: a flags file is only rewritten when the flags change.
.PRECIOUS: $(BUILD)/bench/%.opt
.PHONY: all bench bench-trace clean test-programs FORCE
