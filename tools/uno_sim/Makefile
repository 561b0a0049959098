# The uno_sim harness: build/libuno_sim.so over Debian's libsimavr
# (apt-get install simavr libsimavr-dev), loaded by host/firmware/uno_sim.py.
#   make -C tools/uno_sim                 the library
#   make -C tools/uno_sim test-programs   the AVR programs of tests/test_uno_sim.py
#                                         (needs gcc-avr avr-libc)
#   make -C tools/uno_sim clean
BUILD := build
SIMAVR_INCLUDE ?= /usr/include/simavr
CC ?= cc
CFLAGS ?= -O2 -g
override CFLAGS += -std=gnu11 -fPIC -Wall -Wextra -Werror -I$(SIMAVR_INCLUDE)
LDLIBS := -lsimavr -lsimavrparts -lpthread

AVR_CC ?= avr-gcc
AVR_CFLAGS := -mmcu=atmega328p -DF_CPU=16000000UL -Os -std=gnu11 -Wall -Wextra -Werror
TEST_PROGRAMS := $(patsubst test/%.c,$(BUILD)/test/%.elf,$(wildcard test/*.c))

all: $(BUILD)/libuno_sim.so

$(BUILD)/libuno_sim.so: uno_sim.c Makefile | $(BUILD)
	$(CC) $(CFLAGS) -shared -o $@.tmp $< $(LDLIBS)
	mv $@.tmp $@

test-programs: $(TEST_PROGRAMS)

$(BUILD)/test/%.elf: test/%.c Makefile | $(BUILD)/test
	$(AVR_CC) $(AVR_CFLAGS) -o $@ $<

$(BUILD) $(BUILD)/test:
	mkdir -p $@

clean:
	rm -rf $(BUILD)

.PHONY: all clean test-programs
