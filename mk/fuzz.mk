# libFuzzer targets with AddressSanitizer + UBSan (clang from Debian), docs/testing.md "Fuzzing".
#
#   make fuzz        every target for FUZZ_RUNS runs (default 10 million) each, one after the
#                    other, from a working corpus in build/fuzz/corpus/<target> that grows over
#                    runs; prints runs, wall time and corpus size per target; a finding stops it
#                    (the crashing input is left in build/fuzz/crash-*)
#   make test-fuzz   every target for FUZZ_SMOKE_RUNS runs from the committed seed corpus
#                    (tests/c/fuzz/corpus/<target>) with a fixed seed: part of `make test`
#
# The targets link the flight code compiled by clang with -fsanitize=fuzzer-no-link,address,
# undefined and the flight warning set; any sanitizer report or failed invariant aborts.
FUZZ_CC          ?= clang
FUZZ_DIR         := $(BUILD)/fuzz
FUZZ_TARGETS     := codec node cycle config
FUZZ_RUNS        ?= 10000000
FUZZ_SMOKE_RUNS  ?= 20000
FUZZ_SEED_DIR    := tests/c/fuzz/corpus
# Longest input per target: bounded so that one run stays fast (the cycle and node targets run
# the EKF up to 32 / 100 times per input).
FUZZ_MAX_LEN_codec  := 1024
FUZZ_MAX_LEN_node   := 768
FUZZ_MAX_LEN_cycle  := 2304
FUZZ_MAX_LEN_config := 2048
FUZZ_SAN      := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
FUZZ_CFLAGS   := -g -O2 $(FUZZ_SAN) $(FSW_INC)
# The flight objects come from the object rule of mk/objects.mk; the node program's config
# parser (a fuzz target) is the one object of fsw/app.
$(eval $(call fsw_objects,fuzz,$$(FUZZ_CC),$(FSW_WARN) $(FUZZ_CFLAGS) -fsanitize=fuzzer-no-link,$(FUZZ_DIR)/obj,$(FSW_SRC),fuzz-toolchain))
FUZZ_LIB_OBJ  := $(fuzz_OBJ) $(FUZZ_DIR)/obj/config_file.o
FUZZ_BINS     := $(addprefix $(FUZZ_DIR)/fuzz_,$(FUZZ_TARGETS))

.PHONY: fuzz test-fuzz fuzz-build fuzz-toolchain
fuzz-build: $(FUZZ_BINS)

# The compiler comes from scripts/apt-packages.txt (clang, libclang-rt-14-dev): installed by
# `scripts/setup.sh apt` when missing; another FUZZ_CC must be on PATH.
fuzz-toolchain:
	@if [ "$(FUZZ_CC)" = clang ]; then scripts/setup.sh apt; \
	elif ! command -v $(FUZZ_CC) >/dev/null 2>&1; then echo "fuzz: $(FUZZ_CC) not found" >&2; exit 1; fi

$(FUZZ_DIR)/obj/config_file.o: fsw/app/config_file.c fsw/app/config_file.h $(FSW_HDR) | fuzz-toolchain $(FUZZ_DIR)/obj
	$(FUZZ_CC) $(CAN_PORT_WARN) $(FUZZ_CFLAGS) -Ifsw/app -fsanitize=fuzzer-no-link -c $< -o $@
$(FUZZ_DIR)/fuzz_%: tests/c/fuzz/fuzz_%.c tests/c/fuzz/fuzz_util.h $(FUZZ_LIB_OBJ) | fuzz-toolchain
	$(FUZZ_CC) -std=c99 -D_DEFAULT_SOURCE -Wall -Wextra -Werror $(FUZZ_CFLAGS) -Ifsw/app -fsanitize=fuzzer \
	  $< $(FUZZ_LIB_OBJ) -lm -o $@

# Per target: test-fuzz-<t> (smoke) and fuzz-<t> (long). Smoke: a fresh scratch corpus first
# (libFuzzer writes new inputs into the first directory), the committed seeds second, so the tree
# is never written and every run starts the same. Long: a corpus kept in build/fuzz/corpus/<t>.
define fuzz_rules
.PHONY: test-fuzz-$(1) fuzz-$(1)
test-fuzz-$(1): $(FUZZ_DIR)/fuzz_$(1)
	@rm -rf $(FUZZ_DIR)/smoke/$(1) && mkdir -p $(FUZZ_DIR)/smoke/$(1)
	@echo "--- fuzz_$(1): $(FUZZ_SMOKE_RUNS) runs from $(FUZZ_SEED_DIR)/$(1), max_len $(FUZZ_MAX_LEN_$(1))"
	@$(FUZZ_DIR)/fuzz_$(1) -runs=$(FUZZ_SMOKE_RUNS) -seed=1 -max_len=$(FUZZ_MAX_LEN_$(1)) \
	  -artifact_prefix=$(FUZZ_DIR)/ -print_final_stats=1 $(FUZZ_DIR)/smoke/$(1) $(FUZZ_SEED_DIR)/$(1) \
	  > $(FUZZ_DIR)/smoke-$(1).log 2>&1 \
	  || { tail -n 40 $(FUZZ_DIR)/smoke-$(1).log; echo "fuzz_$(1): FINDING (input in $(FUZZ_DIR)/)"; exit 1; }
	@grep -E "^(Done|stat::number_of_executed_units)" $(FUZZ_DIR)/smoke-$(1).log
fuzz-$(1): $(FUZZ_DIR)/fuzz_$(1)
	@mkdir -p $(FUZZ_DIR)/corpus/$(1)
	@echo "--- fuzz_$(1): $(FUZZ_RUNS) runs, max_len $(FUZZ_MAX_LEN_$(1))"
	@s0=$$$$(date +%s); $(FUZZ_DIR)/fuzz_$(1) -runs=$(FUZZ_RUNS) -max_len=$(FUZZ_MAX_LEN_$(1)) \
	  -artifact_prefix=$(FUZZ_DIR)/ -print_final_stats=1 $(FUZZ_DIR)/corpus/$(1) $(FUZZ_SEED_DIR)/$(1) \
	  > $(FUZZ_DIR)/fuzz_$(1).log 2>&1 \
	  || { tail -n 40 $(FUZZ_DIR)/fuzz_$(1).log; echo "fuzz_$(1): FINDING (log $(FUZZ_DIR)/fuzz_$(1).log)"; exit 1; }; \
	  grep -E "^(Done|stat::number_of_executed_units|stat::average_exec_per_sec|stat::peak_rss_mb)" $(FUZZ_DIR)/fuzz_$(1).log; \
	  echo "fuzz_$(1): nothing found; wall $$$$(( $$$$(date +%s) - s0 )) s, corpus $$$$(ls $(FUZZ_DIR)/corpus/$(1) | wc -l) inputs"
endef
$(foreach t,$(FUZZ_TARGETS),$(eval $(call fuzz_rules,$(t))))

test-fuzz: $(addprefix test-fuzz-,$(FUZZ_TARGETS))
	@echo "test-fuzz: $(FUZZ_TARGETS): $(FUZZ_SMOKE_RUNS) runs each, nothing found"
fuzz: $(addprefix fuzz-,$(FUZZ_TARGETS))

TEST_TARGETS += test-fuzz
