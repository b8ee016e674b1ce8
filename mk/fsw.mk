# Flight library (fsw/src) for the host, and its cmocka unit tests (tests/c).
# Five host variants: float (default scalar), double, float with
# AddressSanitizer + UBSan, the fixed-point control path (-DFSW_FIXED) and float with fused
# multiply-adds (as the M4F build). Every test_*.c in tests/c is one test program.
# FSW_WARN, FSW_SRC and the object rule (fsw_objects) are in mk/objects.mk; FSW_INC and FSW_HDR
# (the flight headers and this satellite's fsw_hw.h) in the Makefile.
FSW_TEST_SRC := $(sort $(wildcard tests/c/test_*.c))
# Tests may include helpers under tests/c/ (e.g. tests/c/fsw_test.h).
FSW_TEST_CFLAGS := -std=c99 -Wall -Wextra -Werror -Wno-unused-parameter -Itests/c $(FSW_INC)

define fsw_variant
# $(1) = variant name, $(2) = extra CFLAGS
$(1)_DIR := $(BUILD)/$(1)
$(call fsw_objects,$(1),$$(CC),$(FSW_WARN) $(FSW_INC) $(2) -MMD -MP,$(BUILD)/$(1)/obj,$(FSW_SRC))
$(1)_LIB := $$($(1)_DIR)/libfsw.a
$(1)_TESTS := $$(patsubst tests/c/%.c,$$($(1)_DIR)/tests/%,$(FSW_TEST_SRC))

$$($(1)_LIB): $$($(1)_OBJ)
	rm -f $$@ && $$(AR) rcs $$@ $$^
$$($(1)_DIR)/tests/%: tests/c/%.c $$($(1)_LIB) $$(wildcard tests/c/*.h) | $$($(1)_DIR)/tests
	$$(CC) $(FSW_TEST_CFLAGS) $(2) $$< $$($(1)_LIB) -lcmocka -lm -o $$@
$$($(1)_DIR)/tests:
	mkdir -p $$@
endef

CC ?= cc
$(eval $(call fsw_variant,host,-O2 -g))
$(eval $(call fsw_variant,host-double,-O2 -g -DFSW_REAL_DOUBLE))
# The fixed-point build of the high-rate path (docs/fixed-point.md): the same tests hold for it.
$(eval $(call fsw_variant,host-fixed,-O2 -g -DFSW_FIXED))
# Fused multiply-adds, as the M4F build compiles them (-ffp-contract=fast, mk/cross.mk): the flight
# code must not depend on the unfused rounding (a difference of products that is exactly zero unfused
# may come out a few ulp negative fused). The host's FMA unit runs the same tests.
$(eval $(call fsw_variant,host-fma,-O2 -g -mfma -ffp-contract=fast))
# The sanitizer list goes through a variable: a comma inside $(call ...) would split the argument.
FSW_ASAN_FLAGS := -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
$(eval $(call fsw_variant,asan,$(FSW_ASAN_FLAGS)))

.PHONY: fsw test-c test-c-asan test-c-double test-c-fixed test-c-fma
fsw: $(host_LIB) $(host-double_LIB)

# cmocka prints its summary on stderr; 2>&1 keeps it in logs.
define run_c_tests
	@set -e; for t in $(1); do echo "--- $$t"; CMOCKA_MESSAGE_OUTPUT=stdout $$t 2>&1; done
endef

test-c: $(host_TESTS)
	$(call run_c_tests,$(host_TESTS))
test-c-double: $(host-double_TESTS)
	$(call run_c_tests,$(host-double_TESTS))
test-c-asan: $(asan_TESTS)
	$(call run_c_tests,$(asan_TESTS))
test-c-fixed: $(host-fixed_TESTS)
	$(call run_c_tests,$(host-fixed_TESTS))
# A CPU without FMA would stop at the first fused instruction (SIGILL): say so instead of failing.
HOST_HAS_FMA := $(shell grep -qw fma /proc/cpuinfo 2>/dev/null && echo 1)
test-c-fma: $(host-fma_TESTS)
ifeq ($(HOST_HAS_FMA),1)
	$(call run_c_tests,$(host-fma_TESTS))
else
	@echo "test-c-fma: skipped, this CPU has no FMA unit (/proc/cpuinfo)"
endif

TEST_TARGETS += test-c test-c-double test-c-asan test-c-fixed test-c-fma
