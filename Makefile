# SPDX-License-Identifier: Apache-2.0
# divebuddy top-level build.  GNU make, pkg-config for every library, out-of-tree output in
# build/<target>/.  `make help` lists the targets.
#
#   make                  build everything for the host           -> build/host/
#   make SAN=1 test       ASan/UBSan build and tests               -> build/host-san/
#   make CROSS_COMPILE=i686-linux-gnu- all                         -> build/i686-linux-gnu/
#
# Sources are found by wildcard: a new .c/.cpp file in a module folder, or a new *_test.cpp in a
# test folder, is built and run without being listed anywhere.

SHELL := /bin/bash
.DEFAULT_GOAL := all
.SUFFIXES:
.SECONDARY:

# ---- configuration -------------------------------------------------------------------------
CROSS_COMPILE ?=
SAN           ?=
PREFIX        ?= /usr/local
DESTDIR       ?=
SCENARIO      ?= config/scenarios/first-dive.ini
SPEED         ?= 1
NPROC         := $(shell nproc 2>/dev/null || echo 2)

TRIPLET := $(if $(CROSS_COMPILE),$(patsubst %-,%,$(CROSS_COMPILE)),host)
TARGET  := $(TRIPLET)$(if $(SAN),-san)
# BUILD_DIR: a private output folder (e.g. for parallel work trees); default build/<target>.
BUILD   := $(or $(BUILD_DIR),build/$(TARGET))
GEN     := $(BUILD)/gen
VENV    := build/venv
VENV_CANOPEN := build/venv-canopen

CC         := $(CROSS_COMPILE)gcc
CXX        := $(CROSS_COMPILE)g++
AR         := $(CROSS_COMPILE)ar
PKG_CONFIG := $(if $(CROSS_COMPILE),$(CROSS_COMPILE)pkg-config,pkg-config)

# pkg-config for every library; a missing one is an error here, not a confusing link failure.
define pkg
$(or $(shell $(PKG_CONFIG) $(2) $(1) 2>/dev/null),$(if $(filter deps clean distclean help,$(MAKECMDGOALS)),,$(error $(PKG_CONFIG) cannot find '$(1)': run 'make deps' (a cross build needs the target architecture's -dev packages and $(PKG_CONFIG)))))
endef
PKGS_C    := inih cairo libsocketcan libgpiod libgps
PKGS_SIM  := ode opencv4 apriltag eigen3
PKGS_VISION := opencv4 apriltag cairo eigen3
PKGS_TEST := gtest gmock
PKGS_BENCH := benchmark

WARN      := -Wall -Wextra -Wpedantic -Werror
SANFLAGS  := -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all
OPT       := $(if $(SAN),-O1 $(SANFLAGS),-O2)
DEPFLAGS   = -MMD -MP
INCLUDES  := -Icommon/include -Ihal/include -isystem $(GEN)/mavlink
CPPFLAGS  := -D_GNU_SOURCE $(INCLUDES)
CFLAGS    := -std=c11 -g $(OPT) $(WARN)
CXXFLAGS  := -std=c++17 -g $(OPT) $(WARN)
LDFLAGS   := $(if $(SAN),$(SANFLAGS))
LIBS_C     = $(call pkg,$(PKGS_C),--libs) -lm -lpthread

# ---- MAVLink headers, generated from the pinned pymavlink (never committed) -----------------
MAVGEN_STAMP := $(GEN)/mavlink/.stamp
DIALECT_XML  := common/mav/divebuddy.xml
$(MAVGEN_STAMP): $(DIALECT_XML) tools/mavgen.sh
	@echo "  MAVGEN  $(DIALECT_XML) -> $(GEN)/mavlink"
	@tools/mavgen.sh $(VENV) $(DIALECT_XML) $(GEN)/mavlink
	@touch $@

# ---- modules -------------------------------------------------------------------------------
# name, sources, language.  Each becomes build/<target>/lib<name>.a.
COMMON_SRC   := $(wildcard common/*.c common/mav/*.c)
HAL_SRC      := $(wildcard hal/*.c hal/fake/*.c hal/sim/*.c hal/linux/*.c)
FW_SRC       := $(filter-out firmware/main.c,$(wildcard firmware/*.c))
SIM_SRC      := $(filter-out sim/main.cpp,$(wildcard sim/*.cpp))
VISION_SRC   := $(filter-out vision/main.cpp,$(wildcard vision/*.cpp))

obj = $(patsubst %,$(BUILD)/obj/%.o,$(1))

LIB_COMMON   := $(BUILD)/lib/libdbcommon.a
LIB_HAL      := $(BUILD)/lib/libdbhal.a
LIB_FW       := $(BUILD)/lib/libdbfirmware.a
LIB_SIM      := $(BUILD)/lib/libdbsim.a
LIB_VISION   := $(BUILD)/lib/libdbvision.a

$(LIB_COMMON): $(call obj,$(COMMON_SRC))
$(LIB_HAL):    $(call obj,$(HAL_SRC))
$(LIB_FW):     $(call obj,$(FW_SRC))
$(LIB_SIM):    $(call obj,$(SIM_SRC))
$(LIB_VISION): $(call obj,$(VISION_SRC))
$(BUILD)/lib/%.a:
	@mkdir -p $(@D)
	@echo "  AR      $@"
	@rm -f $@ && $(AR) rcs $@ $^

# Per-folder extra flags (C++ modules that use OpenCV / ODE).
$(BUILD)/obj/sim/%.o: EXTRA_CXXFLAGS = $(call pkg,$(PKGS_SIM),--cflags)
$(BUILD)/obj/test/%.o: EXTRA_CXXFLAGS = $(call pkg,$(PKGS_SIM) $(PKGS_TEST),--cflags) -Itest/include
$(BUILD)/obj/hal/fake/%.o $(BUILD)/obj/tools/%.o: EXTRA_CFLAGS = $(call pkg,cairo,--cflags)
$(BUILD)/obj/vision/%.o: EXTRA_CXXFLAGS = $(call pkg,$(PKGS_VISION),--cflags)

# The generated MAVLink headers come in through -isystem, which -MMD does not track: a dialect
# change rebuilds every object (the stamp is a normal prerequisite, not order-only).
$(BUILD)/obj/%.c.o: %.c $(MAVGEN_STAMP)
	@mkdir -p $(@D)
	@echo "  CC      $<"
	@$(CC) $(CPPFLAGS) $(CFLAGS) $(EXTRA_CFLAGS) $(DEPFLAGS) -c $< -o $@

$(BUILD)/obj/%.cpp.o: %.cpp $(MAVGEN_STAMP)
	@mkdir -p $(@D)
	@echo "  CXX     $<"
	@$(CXX) $(CPPFLAGS) $(CXXFLAGS) $(EXTRA_CXXFLAGS) $(DEPFLAGS) -c $< -o $@

# ---- programs ------------------------------------------------------------------------------
BIN := $(BUILD)/bin
CONTROL := $(BIN)/divebuddy-control
SIMBIN  := $(BIN)/divebuddy-sim
VISION  := $(BIN)/divebuddy-vision
TOOL_SRC := $(wildcard tools/*.c)
TOOLS    := $(patsubst tools/%.c,$(BIN)/divebuddy-%,$(TOOL_SRC))

$(CONTROL): $(call obj,firmware/main.c) $(LIB_FW) $(LIB_HAL) $(LIB_COMMON)
	@mkdir -p $(@D)
	@echo "  LD      $@"
	@$(CC) $(LDFLAGS) $^ $(LIBS_C) -o $@

$(BIN)/divebuddy-%: $(BUILD)/obj/tools/%.c.o $(LIB_HAL) $(LIB_COMMON)
	@mkdir -p $(@D)
	@echo "  LD      $@"
	@$(CC) $(LDFLAGS) $^ $(LIBS_C) -o $@

$(SIMBIN): $(call obj,sim/main.cpp) $(LIB_SIM) $(LIB_HAL) $(LIB_COMMON)
	@mkdir -p $(@D)
	@echo "  LD      $@"
	@$(CXX) $(LDFLAGS) $^ $(call pkg,$(PKGS_SIM),--libs) $(LIBS_C) -o $@

$(VISION): $(call obj,vision/main.cpp) $(LIB_VISION) $(LIB_COMMON)
	@mkdir -p $(@D)
	@echo "  LD      $@"
	@$(CXX) $(LDFLAGS) $^ $(call pkg,$(PKGS_VISION),--libs) $(LIBS_C) -o $@

# divebuddy-tags (vision/tags/tags_main.cpp): print the RoboChat cards, detect and decode markers.
TAGS := $(BIN)/divebuddy-tags
$(BIN)/divebuddy-tags: $(call obj,vision/tags/tags_main.cpp) $(LIB_VISION) $(LIB_COMMON)
	@mkdir -p $(@D)
	@echo "  LD      $@"
	@$(CXX) $(LDFLAGS) $^ $(call pkg,$(PKGS_VISION),--libs) $(LIBS_C) -o $@

# divebuddy-study (vision/study/study_main.cpp): the simulated user study of thesis §8.2.
STUDY := $(BIN)/divebuddy-study
$(BIN)/divebuddy-study: $(call obj,vision/study/study_main.cpp) $(LIB_VISION) $(LIB_COMMON)
	@mkdir -p $(@D)
	@echo "  LD      $@"
	@$(CXX) $(LDFLAGS) $^ $(call pkg,$(PKGS_VISION),--libs) $(LIBS_C) -o $@

# divebuddy-train (vision/train/train_main.cpp): trains the boosted tracker (docs/boosted-tracker.md).
TRAIN := $(BIN)/divebuddy-train
$(TRAIN): $(call obj,vision/train/train_main.cpp) $(LIB_VISION) $(LIB_COMMON)
	@mkdir -p $(@D)
	@echo "  LD      $@"
	@$(CXX) $(LDFLAGS) $^ $(call pkg,$(PKGS_VISION),--libs) $(LIBS_C) -o $@

# divebuddy-eval (vision/eval/eval_main.cpp): the tracker evaluation (docs/evaluation.md); it
# renders its sequences with the simulator's renderer, so it links libdbsim too.
EVALBIN := $(BIN)/divebuddy-eval
$(EVALBIN): $(call obj,vision/eval/eval_main.cpp) $(LIB_SIM) $(LIB_VISION) $(LIB_COMMON)
	@mkdir -p $(@D)
	@echo "  LD      $@"
	@$(CXX) $(LDFLAGS) $^ $(call pkg,$(PKGS_SIM) $(PKGS_VISION),--libs) $(LIBS_C) -o $@

PROGRAMS := $(CONTROL) $(SIMBIN) $(VISION) $(TAGS) $(STUDY) $(TRAIN) $(EVALBIN) $(TOOLS)

# ---- tests: one GoogleTest binary per folder of test/, every *_test.cpp in it ----------------
TEST_DIRS := $(sort $(notdir $(patsubst %/,%,$(dir $(wildcard test/*/*_test.cpp)))))
TEST_BINS := $(foreach d,$(TEST_DIRS),$(BUILD)/test/$(d)_tests)
define test_rule
$(BUILD)/test/$(1)_tests: $(call obj,$(wildcard test/$(1)/*.cpp)) $(LIB_FW) $(LIB_SIM) $(LIB_VISION) $(LIB_HAL) $(LIB_COMMON)
	@mkdir -p $$(@D)
	@echo "  LD      $$@"
	@$(CXX) $(LDFLAGS) $$^ $$(call pkg,gtest_main $(PKGS_TEST) $(PKGS_SIM),--libs) $$(LIBS_C) -o $$@
endef
$(foreach d,$(TEST_DIRS),$(eval $(call test_rule,$(d))))

# ---- benchmarks: test/bench/*.cpp, each a program printing JSON lines (tools/run-bench.sh) -----
BENCH_SRC  := $(wildcard test/bench/*.cpp)
BENCH_BINS := $(patsubst test/bench/%.cpp,$(BUILD)/bench/%,$(BENCH_SRC))
$(BUILD)/bench/%: $(BUILD)/obj/test/bench/%.cpp.o $(LIB_FW) $(LIB_SIM) $(LIB_VISION) $(LIB_HAL) $(LIB_COMMON)
	@mkdir -p $(@D)
	@echo "  LD      $@"
	@$(CXX) $(LDFLAGS) $^ $(call pkg,$(PKGS_SIM) $(PKGS_BENCH),--libs) $(LIBS_C) -o $@

# ---- HIL helpers: test/hil/*.c and *.cpp, each a small program the HIL tests run (docs/hil.md) ---
HIL_BIN_SRC := $(wildcard test/hil/*.c)
HIL_BIN_CXX := $(wildcard test/hil/*.cpp)
HIL_BINS    := $(patsubst test/hil/%.c,$(BUILD)/hil-bin/%,$(HIL_BIN_SRC)) \
               $(patsubst test/hil/%.cpp,$(BUILD)/hil-bin/%,$(HIL_BIN_CXX))
$(BUILD)/hil-bin/%: test/hil/%.c $(LIB_HAL) $(LIB_COMMON)
	@mkdir -p $(@D)
	@echo "  CC      $@"
	@$(CC) $(CPPFLAGS) $(CFLAGS) $(LDFLAGS) $< $(LIB_HAL) $(LIB_COMMON) $(LIBS_C) -o $@
$(BUILD)/hil-bin/%: $(BUILD)/obj/test/hil/%.cpp.o $(LIB_VISION) $(LIB_COMMON)
	@mkdir -p $(@D)
	@echo "  LD      $@"
	@$(CXX) $(LDFLAGS) $^ $(call pkg,$(PKGS_VISION),--libs) $(LIBS_C) -o $@

# ---- user-facing targets -------------------------------------------------------------------
.PHONY: all build-all deps test sim hil bench eval fuzz cross install clean distclean help

all: deps
	@$(MAKE) --no-print-directory -j$(NPROC) build-all

build-all: $(PROGRAMS) $(TEST_BINS) $(BENCH_BINS) $(HIL_BINS)

deps:
	@tools/deps.sh $(VENV) $(VENV_CANOPEN)

test: deps
	@$(MAKE) --no-print-directory -j$(NPROC) build-all
	@tools/run-tests.sh $(BUILD) $(if $(filter 0,$(HIL)),,--hil)

sim: deps
	@$(MAKE) --no-print-directory -j$(NPROC) $(PROGRAMS)
	@$(SIMBIN) --launch --scenario $(SCENARIO) --speed $(SPEED) --run-dir build/run/sim

bench: deps
	@$(MAKE) --no-print-directory -j$(NPROC) build-all
	@tools/run-bench.sh $(BUILD) build/bench/results.jsonl

# The trackers on the rendered sequences of config/eval (docs/evaluation.md): build/eval/.
eval: deps
	@$(MAKE) --no-print-directory -j$(NPROC) build-all
	@tools/run-eval.sh $(BUILD) build/eval

# Natively when this kernel has vcan, else in Debian's kernel under QEMU (TCG): tools/hil/run.
hil: deps
	@$(MAKE) --no-print-directory -j$(NPROC) build-all
	@tools/hil/run --build $(BUILD) $(HIL_FLAGS)

fuzz:
	@echo "make fuzz: libFuzzer targets arrive with issue 10 (reliability and security); nothing to run yet." >&2
	@exit 1

cross:
	@echo "make cross: the i686 PC104 deployment build arrives with issue 9; 'make CROSS_COMPILE=i686-linux-gnu- all' is the raw build." >&2
	@exit 1

install: all
	install -d $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(PREFIX)/share/divebuddy/config/scenarios
	install -m 0755 $(PROGRAMS) $(DESTDIR)$(PREFIX)/bin/
	install -d $(DESTDIR)$(PREFIX)/share/divebuddy/config/missions
	install -m 0644 config/*.ini config/*.eds config/*.txt $(DESTDIR)$(PREFIX)/share/divebuddy/config/
	install -m 0644 config/missions/*.mission $(DESTDIR)$(PREFIX)/share/divebuddy/config/missions/
	install -m 0644 config/scenarios/*.ini $(DESTDIR)$(PREFIX)/share/divebuddy/config/scenarios/
	install -d $(DESTDIR)$(PREFIX)/share/divebuddy/config/trackers
	install -m 0644 config/trackers/* $(DESTDIR)$(PREFIX)/share/divebuddy/config/trackers/

clean:
	rm -rf build/host build/host-san build/i686-linux-gnu build/run build/bench build/eval

distclean:
	rm -rf build

help:
	@echo "targets: all test sim hil bench eval fuzz cross install deps clean distclean"
	@echo "options: SAN=1 (ASan/UBSan)  CROSS_COMPILE=prefix-  PREFIX=  DESTDIR=  SCENARIO=file  SPEED=N (0 = as fast as possible)"
	@echo "         HIL=0 (make test without the HIL suite)  HIL_FLAGS='--shell' or 'test/hil/x.sh' (tools/hil/run --help)"

-include $(shell find $(BUILD)/obj -name '*.d' 2>/dev/null)
