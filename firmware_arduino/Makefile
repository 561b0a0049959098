# The Uno firmware on Debian's toolchain (gcc-avr, avr-libc, arduino-core-avr,
# arduino-mk):
#   make -C firmware_arduino         build/alex.elf and build/alex.hex
#   make -C firmware_arduino test    the hardware-free core under the host g++
#                                    with sanitizers: replay and fuzz (below)
#   make -C firmware_arduino clean
# docs/firmware.md also covers the Arduino IDE, arduino-cli and flashing.

ARDUINO_DIR   ?= /usr/share/arduino
ARDMK_DIR     ?= /usr/share/arduino
AVR_TOOLS_DIR ?= /usr
BOARD_TAG      = uno
# No library: the sketch uses avr-libc and the core only. (arduino-mk would
# otherwise scan the sources for #include names.)
ARDUINO_LIBS   =
TARGET         = alex
OBJDIR        ?= build
LOCAL_INO_SRCS = alex/alex.ino
LOCAL_CPP_SRCS = $(wildcard alex/src/hal/*.cpp)
LOCAL_C_SRCS   =
LOCAL_CC_SRCS  =
LOCAL_AS_SRCS  =
LOCAL_PDE_SRCS =

# VERSION's build_id: the commit the firmware was built from (its first 8 hex
# digits), 0 outside a git checkout.
ALEX_BUILD_ID ?= 0x$(or $(shell git rev-parse --short=8 HEAD 2>/dev/null),0)
# gcc-avr 5.4's float.h lacks DECIMAL_DIG, which the core's WString.cpp needs.
CPPFLAGS += -DDECIMAL_DIG=17 -DALEX_BUILD_ID=$(ALEX_BUILD_ID)UL
# Extra preprocessor flags for a measurement build, e.g. the size floor of
# docs/benchmarks.md: make OBJDIR=/tmp/floor ALEX_FLAGS=-DALEX_HOT_AT_BUILD_LEVEL
CPPFLAGS += $(ALEX_FLAGS)
# A phony target per header in the dependency files, so that a header deleted
# or renamed does not stop the next build ("No rule to make target").
CPPFLAGS += -MP

include $(ARDMK_DIR)/Arduino.mk

# Prologues and epilogues as calls to one shared copy: -870 B of flash for
# +64 cycles in a control tick (2.3 %; docs/benchmarks.md). Link time too,
# where LTO generates the code.
CPPFLAGS += -mcall-prologues
LDFLAGS += -mcall-prologues
# Linker relaxation (a call or jump within reach becomes rcall/rjmp: -244 B)
# and X not used as a base register for offsets it cannot take (-66 B); both
# also save cycles (fuzzy_pid_update -10 median, a control tick -54 median;
# docs/benchmarks.md). Link time too, where LTO generates the code.
CPPFLAGS += -mrelax -mstrict-X
LDFLAGS += -mrelax -mstrict-X

# Our files, and only ours (the core has warnings of its own), at -Wextra.
$(LOCAL_OBJS): CPPFLAGS += -Wextra

HOST_CXX     ?= g++
HOST_FLAGS    = -std=c++11 -O1 -g -Wall -Wextra -Werror -fsanitize=address,undefined \
                -fno-sanitize-recover=all
HOST_BUILD    = build/host
# The repository's venv if there is one (python3 -m venv .venv; dev.py makes it),
# else python3 with pytest and hypothesis; `make test PYTHON=...` picks another.
PYTHON       ?= $(firstword $(abspath $(wildcard ../.venv/bin/python)) python3)

# The host drivers in test/ answer requests on stdin; the replay vectors and
# the reference answers come from shared/, so the drivers are run by the
# pytest modules that own them (tests/test_*.py naming a driver). This target
# builds each driver (test/*.cpp but the AVR programs test/*_avr.cpp) here
# first, so a compile error or warning shows without pytest, then runs those
# modules, which compile them again with the same flags.
HOST_DRIVERS  = $(filter-out %_avr.cpp,$(wildcard test/*.cpp))
alex_empty   :=
alex_space   := $(alex_empty) $(alex_empty)
DRIVER_NAMES  = $(subst $(alex_space),|,$(strip $(basename $(notdir $(HOST_DRIVERS)))))
HOST_TESTS    = $(patsubst ../%,%,$(sort $(shell grep -l -E '$(DRIVER_NAMES)' ../tests/test_*.py)))
.PHONY: test host_drivers
host_drivers: $(patsubst test/%.cpp,$(HOST_BUILD)/%,$(HOST_DRIVERS))
$(HOST_BUILD)/%: test/%.cpp $(wildcard alex/src/*.h) $(wildcard test/*.h)
	@mkdir -p $(HOST_BUILD)
	$(HOST_CXX) $(HOST_FLAGS) -o $@ $<
test: host_drivers
	cd .. && $(PYTHON) -m pytest -q $(HOST_TESTS)
