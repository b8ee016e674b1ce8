# CAN interface, node program and harness transports (docs/icd.md, docs/can-tools.md).
#
#   make can-gen     regenerate fsw_codec.h/.c and docs/icd.md from fsw/can/magdrag.dbc
#   make abi-gen     regenerate sil/_fsw_abi.py (enums, fault bits, structs, ctypes signatures, signals
#                    by name) from the flight headers, fsw/port/fsw_inproc.h and the DBC
#   make can         build/can/fsw_node, build/can/libfsw_inproc.so (+ _double, + _fixed: the
#                    -DFSW_FIXED control path, docs/fixed-point.md), codec test libraries
#   make test-can    generated files up to date (codec, sil/_fsw_abi.py), codec vs cantools, node fault handling (inproc),
#                    transport API (pytest tests/py/test_can_*.py, the vcan ones skip without vcan0)
#   make test-vcan   the vcan tests inside the qemu VM of scripts/vm (real SocketCAN vcan0): node
#                    process fault handling, SIGTERM, inproc/vcan parity; skipped with the reason
#                    where qemu cannot run
#   make bench-can   per-cycle cost and frame round trip of each transport (inproc here, vcan in the VM)
#
# One object set, compiled once with -fPIC, goes into both the shared object and the node
# program, so inproc and vcan run bit-identical flight code. The flight objects come from the
# object rule of mk/objects.mk (float, double, fixed).
CAN_DIR      := $(BUILD)/can
CAN_HDR       = $(FSW_HDR)
CAN_PORT_WARN = -std=c99 -D_DEFAULT_SOURCE -Wall -Wextra -Wconversion -Wshadow -Werror
CAN_OPT      := -O2 -g -fPIC
$(eval $(call fsw_objects,can,$$(CC),$(FSW_WARN) $(FSW_INC) $(CAN_OPT) -MMD -MP,$(CAN_DIR)/obj,$(FSW_SRC)))
$(eval $(call fsw_objects,can-double,$$(CC),$(FSW_WARN) $(FSW_INC) $(CAN_OPT) -DFSW_REAL_DOUBLE -MMD -MP,$(CAN_DIR)/obj-double,$(FSW_SRC)))
$(eval $(call fsw_objects,can-fixed,$$(CC),$(FSW_WARN) $(FSW_INC) $(CAN_OPT) -DFSW_FIXED -MMD -MP,$(CAN_DIR)/obj-fixed,$(FSW_SRC)))
CAN_OBJ      := $(can_OBJ)
CAN_OBJ_D    := $(can-double_OBJ)
CAN_OBJ_Q    := $(can-fixed_OBJ)
CAN_APP_SRC  := $(sort $(wildcard fsw/app/*.c))
CAN_NODE     := $(CAN_DIR)/fsw_node
CAN_INPROC   := $(CAN_DIR)/libfsw_inproc.so
CAN_INPROC_D := $(CAN_DIR)/libfsw_inproc_double.so
CAN_INPROC_Q := $(CAN_DIR)/libfsw_inproc_fixed.so
CAN_CODEC    := $(CAN_DIR)/libfsw_codec.so
CAN_CODEC_D  := $(CAN_DIR)/libfsw_codec_double.so
CAN_GEN      := fsw/can/gen.py
CAN_GEN_OUT  := fsw/include/fsw_codec.h fsw/src/fsw_codec.c docs/icd.md
ABI_GEN      := fsw/abi/gen.py
CAN_VM_TIMEOUT ?= 900

.PHONY: can can-gen abi-gen test-can test-vcan bench-can can-baremetal-check
can: $(CAN_NODE) $(CAN_INPROC) $(CAN_INPROC_D) $(CAN_INPROC_Q) $(CAN_CODEC) $(CAN_CODEC_D)

can-gen: $(VENV_STAMP)
	$(PY) $(CAN_GEN) --write

# sil/_fsw_abi.py: the harness's view of the C interface, from the headers and the DBC
abi-gen: $(VENV_STAMP)
	$(PY) $(ABI_GEN) --write

$(CAN_DIR)/port/%.o: fsw/port/%.c $(CAN_HDR) | $(CAN_DIR)/port
	$(CC) $(CAN_PORT_WARN) $(FSW_INC) $(CAN_OPT) -MMD -MP -c $< -o $@
$(CAN_DIR)/port-double/%.o: fsw/port/%.c $(CAN_HDR) | $(CAN_DIR)/port-double
	$(CC) $(CAN_PORT_WARN) $(FSW_INC) $(CAN_OPT) -DFSW_REAL_DOUBLE -MMD -MP -c $< -o $@
$(CAN_DIR)/app/%.o: fsw/app/%.c $(CAN_HDR) $(wildcard fsw/app/*.h) | $(CAN_DIR)/app
	$(CC) $(CAN_PORT_WARN) $(FSW_INC) -Ifsw/app -Ifsw/port $(CAN_OPT) -MMD -MP -c $< -o $@

$(CAN_CODEC): $(CAN_DIR)/obj/fsw_codec.o
	$(CC) -shared $^ -o $@
$(CAN_CODEC_D): $(CAN_DIR)/obj-double/fsw_codec.o
	$(CC) -shared $^ -o $@
$(CAN_INPROC): $(CAN_OBJ) $(CAN_DIR)/port/inproc.o
	$(CC) -shared $^ -lm -o $@
$(CAN_INPROC_D): $(CAN_OBJ_D) $(CAN_DIR)/port-double/inproc.o
	$(CC) -shared $^ -lm -o $@
$(CAN_INPROC_Q): $(CAN_OBJ_Q) $(CAN_DIR)/port/inproc.o
	$(CC) -shared $^ -lm -o $@
$(CAN_NODE): $(patsubst fsw/app/%.c,$(CAN_DIR)/app/%.o,$(CAN_APP_SRC)) $(CAN_DIR)/port/socketcan.o $(CAN_OBJ)
	$(CC) $^ -lm -o $@

$(CAN_DIR)/port $(CAN_DIR)/port-double $(CAN_DIR)/app:
	mkdir -p $@

-include $(wildcard $(CAN_DIR)/port/*.d $(CAN_DIR)/port-double/*.d $(CAN_DIR)/app/*.d)

# The bare-metal seam is flight code: the flight warning set, host float/double and, when the
# cross compiler is installed, Cortex-M4F (mk/cross.mk's CPU flags).
can-baremetal-check: fsw/port/can_baremetal.c fsw/port/can_baremetal.h $(CAN_HDR) | $(CAN_DIR)/port
	$(CC) $(FSW_WARN) $(FSW_INC) -Ifsw/port -O2 -c fsw/port/can_baremetal.c -o $(CAN_DIR)/port/can_baremetal.o
	$(CC) $(FSW_WARN) $(FSW_INC) -Ifsw/port -O2 -DFSW_REAL_DOUBLE -c fsw/port/can_baremetal.c -o $(CAN_DIR)/port/can_baremetal_d.o
	@if command -v arm-none-eabi-gcc >/dev/null 2>&1; then \
	  echo "arm-none-eabi-gcc $(FSW_WARN) -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 ... can_baremetal.c"; \
	  arm-none-eabi-gcc $(FSW_WARN) -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -O2 \
	    $(FSW_INC) -Ifsw/port -c fsw/port/can_baremetal.c -o $(CAN_DIR)/port/can_baremetal_m4.o; \
	else echo "can-baremetal-check: arm-none-eabi-gcc not installed: Cortex-M4F compile skipped"; fi

test-can: $(VENV_STAMP) can can-baremetal-check
	$(PY) $(CAN_GEN) --check
	$(PY) $(ABI_GEN) --check
	$(PYTEST) -q tests/py/test_can_*.py

# Inside the VM the repo is the working directory on a read-only view of this machine,
# so everything is built here first; the VM only runs the tests.
test-vcan: $(VENV_STAMP) can
	@if scripts/vm/have-vcan.sh --create 2>/dev/null; then \
	  echo "test-vcan: this kernel has vcan0; running here"; \
	  $(PYTEST) -q -p no:cacheprovider tests/py/test_can_vcan.py; \
	elif ! command -v qemu-system-x86_64 >/dev/null 2>&1; then \
	  echo "test-vcan: SKIPPED: no vcan0 on this kernel and qemu-system-x86_64 is not installed (scripts/setup.sh apt)"; \
	elif ! qemu-system-x86_64 --version >/dev/null 2>&1; then \
	  echo "test-vcan: SKIPPED: no vcan0 on this kernel and qemu-system-x86_64 does not start: $$(qemu-system-x86_64 --version 2>&1 | head -n1)"; \
	else \
	  echo "test-vcan: no vcan0 on this kernel; running the vcan tests in the qemu VM (scripts/vm/run.sh)"; \
	  scripts/vm/run.sh --timeout $(CAN_VM_TIMEOUT) -- $(abspath $(PY)) -m pytest -q -p no:cacheprovider \
	    tests/py/test_can_vcan.py; \
	fi

bench-can: $(VENV_STAMP) can
	$(PY) -m sil.bench transport --transport inproc
	$(PY) -m sil.bench transport --transport inproc --no-attitude
	$(PY) -m sil.bench transport --transport inproc-bus --cycles 5000
	@if [ -e /sys/class/net/vcan0 ]; then $(PY) -m sil.bench transport --transport vcan; \
	elif command -v qemu-system-x86_64 >/dev/null 2>&1 && [ -x scripts/vm/run.sh ]; then \
	  scripts/vm/run.sh --timeout $(CAN_VM_TIMEOUT) -- $(abspath $(PY)) -m sil.bench transport --transport vcan; \
	else echo "bench-can: no vcan0 and no VM: vcan not measured"; fi

TEST_TARGETS += test-can test-vcan
