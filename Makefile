# magdrag: every entry point. Fragments in mk/ add their own targets and append
# to TEST_TARGETS; `make test` runs them all after installing what is missing.
SHELL := /bin/bash
.DEFAULT_GOAL := help
.SUFFIXES:

BUILD   := build
VENV    := .venv
PY      := $(VENV)/bin/python
PYTEST  := $(PY) -m pytest
VENV_STAMP := $(VENV)/.requirements.stamp

# The flight code's include path and headers, for every build of it (host, inproc, node, cross,
# fuzz): its own headers and this satellite's hardware (fsw_hw.h: the torquer's hard limit), a
# compile-time fact of the port. Another satellite is another FSW_HW_DIR.
FSW_HW_DIR ?= fsw/port/hw
FSW_INC    := -Ifsw/include -I$(FSW_HW_DIR)
# fsw/src/*.h: private headers shared by the files of one module (e.g. fsw_ekf_internal.h).
FSW_HDR    := $(wildcard fsw/include/*.h fsw/src/*.h $(FSW_HW_DIR)/*.h)

# Each fragment appends its test targets here, in the order it is included.
TEST_TARGETS :=

.PHONY: help setup setup-apt venv test clean
help:
	@echo "make sil      run the paper scenario (12 h, magnetometer-only EKF) in-process, results in out/paper/"
	@echo "make sil-truth the same with the true attitude, results in out/paper-truth/"
	@echo "make sil-real the same pair in the real environment (real.toml, 24 h), results in out/real/"
	@echo "make sil-swarm 12 satellites phased into 5 km along-track slots (swarm12.toml, 6 h; SIL_SWARM_HOURS=120 for all), out/swarm12/"
	@echo "make test     install what is missing, build, run every C and Python test"
	@echo "make cross    cross-compile the flight library and image for Cortex-M4F"
	@echo "make timing   instruction counts, stack and memory on the target -> build/timing.json"
	@echo "make timing-orbit real.toml's FORMATION cycles once the drift observer is valid (M4F, ~15 min)"
	@echo "make sil-vcan the paper scenario over real vcan0 (in a qemu VM when the kernel lacks vcan)"

setup-apt:
	@scripts/setup.sh apt

$(VENV_STAMP): requirements.txt
	@scripts/setup.sh venv

venv: $(VENV_STAMP)
setup: setup-apt venv

# mk/objects.mk first: the object rule template every other fragment calls.
include mk/objects.mk
include $(filter-out mk/objects.mk,$(sort $(wildcard mk/*.mk)))

test: setup
	@set -e; for t in $(TEST_TARGETS); do echo "==> $$t"; $(MAKE) --no-print-directory $$t; done
	@echo "make test: all test targets passed ($(TEST_TARGETS))"

clean:
	rm -rf $(BUILD) out
