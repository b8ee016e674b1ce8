# Cross build of the flight library for the on-board computer, the bare-metal
# image, and the timing / stack / memory budgets (docs/timing.md).
#
#   make cross          build/cross/libfsw.a, magdrag.elf (one flight cycle on canned
#                       inputs), bench.elf (step-function benchmarks) + symbol checks
#   make cross TARGET=m0plus|m3|m0plus-fixed
#                       the same for an FPU-less Cortex-M0+ or M3 (soft-float), or the
#                       M0+ with the fixed-point control path (-DFSW_FIXED), in
#                       build/cross/<target>/; TARGET=m4f (the default) is build/cross/
#   make cross-run      run magdrag.elf under qemu-system-arm -M mps2-an386 (semihosting)
#   make cross-variants the library for Cortex-M0+ soft-float and in -DFSW_REAL_DOUBLE
#   make timing         every target: build/timing.json (m4f), build/timing-<target>.json,
#                       and the generated tables in docs/timing.md
#   make test-timing    hold each target's measurement to tests/timing_budgets.json
#
# Another toolchain or CPU is one variable away, e.g.
#   make cross-lib CPU_FLAGS='-mcpu=cortex-m7 -mthumb -mfloat-abi=hard -mfpu=fpv5-sp-d16' CROSS_DIR=build/cross/m7
#   make cross-lib CROSS_COMPILE=riscv64-unknown-elf- CPU_FLAGS='-march=rv32imafc -mabi=ilp32f' \
#        CROSS_FORBID=double CROSS_DIR=build/cross/rv32
# (the image and the benchmarks need the Cortex-M startup in fsw/port/cortexm).
CROSS_COMPILE ?= arm-none-eabi-
# The on-board computers: CPU flags, build folder, symbol check and C defines of
# each TARGET. The M0+ and M3 have no FPU: every float operation is a libgcc call.
CROSS_TARGETS := m4f m3 m0plus m0plus-fixed
TARGET        ?= m4f
ifeq ($(filter $(TARGET),$(CROSS_TARGETS)),)
$(error TARGET=$(TARGET): one of $(CROSS_TARGETS))
endif
cross_cpu_m4f          := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
cross_cpu_m3           := -mcpu=cortex-m3 -mthumb -mfloat-abi=soft
cross_cpu_m0plus       := -mcpu=cortex-m0plus -mthumb -mfloat-abi=soft
cross_cpu_m0plus-fixed := $(cross_cpu_m0plus)
cross_defs_m0plus-fixed := -DFSW_FIXED
# The M4F's FPU has VFMA.F32: -std=c99 alone keeps GCC from fusing a * b + c (ISO mode implies
# -ffp-contract=off), which costs the filter's products a second instruction and a rounding each.
# The flight code holds its tests fused (test-c-fma, mk/fsw.mk); the host and SIL builds stay unfused.
cross_fp_m4f           := -ffp-contract=fast
CROSS_FP      ?= $(cross_fp_$(TARGET))
CPU_FLAGS     ?= $(cross_cpu_$(TARGET))
CROSS_DIR     ?= $(if $(filter m4f,$(TARGET)),$(BUILD)/cross,$(BUILD)/cross/$(TARGET))
CROSS_OPT     ?= -O2
CROSS_DEFS    ?= $(cross_defs_$(TARGET))
# What the symbol check forbids: hard = double AND soft-float helpers (an FPU
# target must do every float operation in hardware), double = double helpers
# only (soft-float CPUs), none (the -DFSW_REAL_DOUBLE build).
CROSS_FORBID  ?= $(if $(filter m4f,$(TARGET)),hard,double)
# Largest single stack frame the compiler may emit (-Wstack-usage, an error
# with -Werror); the whole-path budgets are in tests/timing_budgets.json.
CROSS_FRAME_MAX ?= 2048
# Reserved stack of the images (linker script STACK_BYTES).
CROSS_STACK_BYTES ?= 8192
QEMU_ARM ?= qemu-system-arm

# Short build lines ("  CC  build/cross/obj/x.o", fsw_say of mk/objects.mk); make V=1 prints the
# full commands.
CROSS_CC      = $(CROSS_COMPILE)gcc
CROSS_AR      = $(CROSS_COMPILE)ar
CROSS_NM      = $(CROSS_COMPILE)nm
CROSS_SIZE    = $(CROSS_COMPILE)size
CROSS_OBJDUMP = $(CROSS_COMPILE)objdump

# -fno-math-errno: sqrtf becomes the single VSQRT.F32 instruction instead of a
# libm call that may set errno (checked below). -ffunction-sections +
# --gc-sections keep unused library functions out of the image.
# FSW_WARN (mk/objects.mk) is the flight warning set.
CROSS_CFLAGS = $(FSW_WARN) $(CPU_FLAGS) $(CROSS_FP) $(CROSS_OPT) -g $(CROSS_DEFS) \
    -ffunction-sections -fdata-sections -fno-common -fno-math-errno \
    -fstack-usage -Wstack-usage=$(CROSS_FRAME_MAX) $(FSW_INC)
CROSS_PORT   := fsw/port/cortexm
CROSS_LDS    := $(CROSS_PORT)/mps2_an386.ld
CROSS_LDFLAGS = $(CPU_FLAGS) -nostartfiles --specs=nano.specs -T $(CROSS_LDS) \
    -Wl,--gc-sections -Wl,--defsym=STACK_BYTES=$(CROSS_STACK_BYTES)
CROSS_LIBS   := -Wl,--start-group -lm -lc -lgcc -Wl,--end-group

# CROSS_EXCLUDE drops modules (file names, e.g. fsw_ekf.c) from the cross build.
CROSS_EXCLUDE ?=
CROSS_SRC    := $(filter-out $(addprefix fsw/src/,$(CROSS_EXCLUDE)),$(FSW_SRC))
CROSS_LIB    := $(CROSS_DIR)/libfsw.a
# Modules present now (fsw/src/fsw_X.c with fsw/include/fsw_X.h) -> -DFSW_HAVE_X,
# so the image and the benchmark table pick up each module as it lands.
CROSS_MODULES := $(foreach f,$(CROSS_SRC),$(if $(wildcard fsw/include/$(basename $(notdir $(f))).h),$(basename $(notdir $(f)))))
CROSS_HAVE   := $(foreach m,$(CROSS_MODULES),-D$(shell echo $(m) | tr a-z- A-Z_ | sed 's/^FSW_/FSW_HAVE_/')=1)
CROSS_PORT_CFLAGS = $(CROSS_CFLAGS) $(CROSS_HAVE) -I$(CROSS_PORT) -Ifsw/port

# The image uses the bare-metal CAN port (fsw/port/can_baremetal.c) when it is
# in the tree, with can_capture.c as its driver.
CROSS_BM     := $(wildcard fsw/port/can_baremetal.c)
CROSS_HAVE   += $(if $(CROSS_BM),-DPORT_HAVE_CAN_BAREMETAL=1)
CROSS_IMAGE_OBJ := $(addprefix $(CROSS_DIR)/port/,startup.o port.o canned.o main.o \
    $(if $(CROSS_BM),can_capture.o can_baremetal.o))
CROSS_BENCH_OBJ := $(addprefix $(CROSS_DIR)/port/,startup.o port.o canned.o bench_main.o bench_cases.o)
CROSS_ELF    := $(CROSS_DIR)/magdrag.elf
CROSS_BENCH  := $(CROSS_DIR)/bench.elf
CROSS_CHECK  := scripts/timing/check_syms.sh

.PHONY: cross cross-lib cross-run cross-variants cross-m0plus cross-double cross-toolchain timing test-timing test-cross

cross: $(CROSS_LIB) $(CROSS_ELF) $(CROSS_BENCH) $(CROSS_DIR)/lib.checked $(CROSS_DIR)/magdrag.checked $(CROSS_DIR)/bench.checked
	@$(CROSS_SIZE) $(CROSS_ELF) $(CROSS_BENCH)
cross-lib: $(CROSS_LIB) $(CROSS_DIR)/lib.checked

# With the default toolchain, installs whatever of gcc-arm-none-eabi,
# libnewlib-arm-none-eabi and qemu-system-arm is missing (scripts/setup.sh apt
# is quiet and quick when all is there); another CROSS_COMPILE must be on PATH.
cross-toolchain:
	@if [ "$(CROSS_COMPILE)" = arm-none-eabi- ]; then scripts/setup.sh apt; \
	elif ! command -v $(CROSS_CC) >/dev/null 2>&1; then \
	  echo "cross: $(CROSS_CC) not found on PATH (CROSS_COMPILE=$(CROSS_COMPILE))" >&2; exit 1; fi

# The library's objects: the object rule of mk/objects.mk. Compiler and flags stay variables
# until the rule runs (a command line may set CROSS_COMPILE, CPU_FLAGS, ...).
$(eval $(call fsw_objects,cross,$$(CROSS_CC),$$(CROSS_CFLAGS) -MMD -MP,$(CROSS_DIR)/obj,$(CROSS_SRC),cross-toolchain,CC))
CROSS_OBJ    := $(cross_OBJ)
$(CROSS_DIR)/port/%.o: $(CROSS_PORT)/%.c $(wildcard fsw/include/*.h $(CROSS_PORT)/*.h) mk/cross.mk | cross-toolchain $(CROSS_DIR)/port
	$(call fsw_say,CC)$(CROSS_CC) $(CROSS_PORT_CFLAGS) -MMD -MP -c $< -o $@
$(CROSS_DIR)/port/can_baremetal.o: fsw/port/can_baremetal.c $(wildcard fsw/port/*.h fsw/include/*.h) | cross-toolchain $(CROSS_DIR)/port
	$(call fsw_say,CC)$(CROSS_CC) $(CROSS_PORT_CFLAGS) -DFSW_BM_CAN_HAVE_DRIVER -MMD -MP -c $< -o $@
$(CROSS_LIB): $(CROSS_OBJ)
	$(call fsw_say,AR)rm -f $@ && $(CROSS_AR) rcs $@ $^
$(CROSS_ELF): $(CROSS_IMAGE_OBJ) $(CROSS_LIB) $(CROSS_LDS)
	$(call fsw_say,LD)$(CROSS_CC) $(CROSS_LDFLAGS) -Wl,-Map=$@.map $(CROSS_IMAGE_OBJ) $(CROSS_LIB) $(CROSS_LIBS) -o $@
$(CROSS_BENCH): $(CROSS_BENCH_OBJ) $(CROSS_LIB) $(CROSS_LDS)
	$(call fsw_say,LD)$(CROSS_CC) $(CROSS_LDFLAGS) -Wl,-Map=$@.map $(CROSS_BENCH_OBJ) $(CROSS_LIB) $(CROSS_LIBS) -o $@
$(CROSS_DIR)/port:
	mkdir -p $@

# Build-failing checks (scripts/timing/check_syms.sh says what and why).
$(CROSS_DIR)/lib.checked: $(CROSS_LIB) $(CROSS_CHECK)
	@NM=$(CROSS_NM) $(CROSS_CHECK) lib $(CROSS_FORBID) $< && touch $@
$(CROSS_DIR)/%.checked: $(CROSS_DIR)/%.elf $(CROSS_CHECK)
	@NM=$(CROSS_NM) $(CROSS_CHECK) image $(CROSS_FORBID) $< && touch $@

-include $(wildcard $(CROSS_DIR)/port/*.d)

# The image under QEMU with semihosting: exit status 0 only if the cycle
# outputs passed the image's own checks (fsw/port/cortexm/main.c). Negative
# control: the same image without the CPACR write must die of a UsageFault
# (status 93, startup.c), which shows that the passing run depends on the FPU
# enable and not on an emulator that ignores it.
CROSS_NOFPU := $(CROSS_DIR)/magdrag-nofpu.elf
$(CROSS_DIR)/port/startup-nofpu.o: $(CROSS_PORT)/startup.c $(wildcard $(CROSS_PORT)/*.h) mk/cross.mk | cross-toolchain $(CROSS_DIR)/port
	$(call fsw_say,CC)$(CROSS_CC) $(CROSS_PORT_CFLAGS) -DPORT_NO_FPU_ENABLE -c $< -o $@
$(CROSS_NOFPU): $(CROSS_DIR)/port/startup-nofpu.o $(filter-out %/startup.o,$(CROSS_IMAGE_OBJ)) $(CROSS_LIB) $(CROSS_LDS)
	$(call fsw_say,LD)$(CROSS_CC) $(CROSS_LDFLAGS) $(filter %.o,$^) $(CROSS_LIB) $(CROSS_LIBS) -o $@
cross-run: cross $(CROSS_NOFPU)
	scripts/timing/qemu_run.sh $(QEMU_ARM) $(CROSS_ELF)
	scripts/timing/qemu_run.sh --expect 93 $(QEMU_ARM) $(CROSS_NOFPU)

cross-m0plus:
	$(MAKE) --no-print-directory cross TARGET=m0plus
# Doubles take twice the bytes, so the per-frame limit is doubled too.
cross-double:
	$(MAKE) --no-print-directory cross-lib CROSS_DIR=$(BUILD)/cross/double \
	  CROSS_DEFS=-DFSW_REAL_DOUBLE CROSS_FORBID=none CROSS_FRAME_MAX=$$(( 2 * $(CROSS_FRAME_MAX) ))
cross-variants: cross-m0plus cross-double

# Timing: instruction counts from unicorn's model of the target's CPU, cross-checked
# against QEMU's single-step trace, stack from -fstack-usage over the call graph,
# flash/RAM from size. timing-one / test-timing-one do one TARGET; timing and
# test-timing do every target, then the comparison table across them.
timing_json    = $(BUILD)/timing$(if $(filter m4f,$(1)),,-$(1)).json
TIMING_JSON   := $(call timing_json,$(TARGET))
TIMING_JSONS  := $(foreach t,$(CROSS_TARGETS),$(call timing_json,$(t)))
TIMING_BUDGET := tests/timing_budgets.json
TIMING_PY     := $(wildcard scripts/timing/*.py)
$(TIMING_JSON): $(CROSS_ELF) $(CROSS_BENCH) $(CROSS_DIR)/lib.checked $(CROSS_DIR)/magdrag.checked \
    $(CROSS_DIR)/bench.checked $(TIMING_PY) $(VENV_STAMP) | cross-toolchain
	$(PY) scripts/timing/measure.py --cross-dir $(CROSS_DIR) --target $(TARGET) --qemu $(QEMU_ARM) \
	  --cross-compile $(CROSS_COMPILE) --out $@
.PHONY: timing-one test-timing-one
timing-one: $(TIMING_JSON)
	$(PY) scripts/timing/report.py $(TIMING_JSON) --target $(TARGET) --budgets $(TIMING_BUDGET) --doc docs/timing.md
test-timing-one: $(TIMING_JSON)
	$(PY) scripts/timing/report.py $(TIMING_JSON) --target $(TARGET) --budgets $(TIMING_BUDGET) --check
timing:
	@set -e; for t in $(CROSS_TARGETS); do $(MAKE) --no-print-directory timing-one TARGET=$$t; done
	$(PY) scripts/timing/report.py --compare $(TIMING_JSONS) --budgets $(TIMING_BUDGET) --doc docs/timing.md
test-timing:
	@set -e; for t in $(CROSS_TARGETS); do $(MAKE) --no-print-directory test-timing-one TARGET=$$t; done
	$(PY) scripts/timing/report.py --compare $(TIMING_JSONS) --budgets $(TIMING_BUDGET) --check
# The orbit rows (BENCH_ORBIT_ROWS in bench_cases.c): real.toml's FORMATION minute once the drift
# observer has seen a period and the energy window is a period long, after more than 5,400 closed-loop cycles
# of warm-up. That warm-up is ~10 min of QEMU's per-instruction trace, so the rows have their own M4F
# build and measurement here instead of a place in every make timing; --check holds their budget.
ORBIT_DIR  := $(BUILD)/cross-orbit
ORBIT_JSON := $(BUILD)/timing-orbit.json
.PHONY: timing-orbit
timing-orbit: | cross-toolchain
	$(MAKE) --no-print-directory cross TARGET=m4f CROSS_DIR=$(ORBIT_DIR) CROSS_DEFS=-DBENCH_ORBIT_ROWS=1
	$(PY) scripts/timing/measure.py --cross-dir $(ORBIT_DIR) --target m4f --qemu $(QEMU_ARM) \
	  --cross-compile $(CROSS_COMPILE) --out $(ORBIT_JSON)
	$(PY) scripts/timing/report.py $(ORBIT_JSON) --target m4f --budgets $(TIMING_BUDGET) --check
	$(PY) scripts/timing/report.py $(ORBIT_JSON) --target m4f --budgets $(TIMING_BUDGET) --average cycle.ekf.real.formation.orbit
test-cross: cross-run cross-variants

TEST_TARGETS += test-cross test-timing
