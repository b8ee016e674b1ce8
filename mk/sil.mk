# Closed-loop SIL (docs/sil.md): the paper's scenario end to end.
#
#   make sil        setup + build + paper.toml for 12 simulated hours, in-process -> out/paper/
#                   (attitude from the onboard magnetometer-only EKF, as in the paper)
#   make sil-truth  the same with the true attitude (star-tracker frames), for comparison -> out/paper-truth/
#   make sil-real   the same pair in the real environment (sil/scenarios/real.toml, 24 h) -> out/real/
#   make sil-vcan   the same over real SocketCAN vcan0 (inside the qemu VM of scripts/vm when
#                   this kernel has no vcan), SIL_VCAN_HOURS simulated hours -> out/paper-vcan/
#   make sil-mc     Monte Carlo campaign sil/campaigns/paper_launch.toml (paper.toml over launch-error
#                   seeds) on an embedded dask LocalCluster -> out/paper-mc/ (runs.parquet, report.md);
#                   SIL_MC_RUNS=N for another run count (default: the campaign's 20), rerun to resume
#   make sil-swarm  sil/scenarios/swarm12.toml (12 satellites into 5 km slots, docs/swarm.md) for
#                   SIL_SWARM_HOURS simulated hours (default 6: a short look; 72 for the whole phasing)
#                   in-process -> out/swarm12/
#   make sil-swarm-real  sil/scenarios/swarm12_real.toml: the same swarm for 30 days in the real
#                   environment (NRLMSIS with June 2025's observed space weather, J2, IGRF, facet box)
#                   in-process -> out/swarm12-real/ (about 25 min here, docs/swarm.md)
#   make test-sil   pytest tests/py/test_sil_*.py (includes short closed-loop runs on both transports)
SIL_SCENARIO   ?= sil/scenarios/paper.toml
SIL_OUT        ?= out/paper
SIL_TRUTH_OUT  ?= out/paper-truth
SIL_REAL_SCENARIO ?= sil/scenarios/real.toml
SIL_REAL_OUT   ?= out/real
SIL_ARGS       ?=
SIL_VCAN_OUT   ?= out/paper-vcan
SIL_VCAN_HOURS ?= 12
SIL_VCAN_TIMEOUT ?= 7200
SIL_MC_CAMPAIGN ?= sil/campaigns/paper_launch.toml
SIL_MC_RUNS    ?=
SIL_MC_OUT     ?= out/paper-mc
SIL_MC_ARGS    ?=
SIL_SWARM_SCENARIO ?= sil/scenarios/swarm12.toml
SIL_SWARM_OUT  ?= out/swarm12
SIL_SWARM_HOURS ?= 6
SIL_SWARM_REAL_SCENARIO ?= sil/scenarios/swarm12_real.toml
SIL_SWARM_REAL_OUT ?= out/swarm12-real

# vcan runs need a kernel with vcan0: scripts/vm/with-vcan.sh runs it here if this kernel
# has one, else inside the qemu VM (the repo is read-only there; the numba cache of the
# plant goes to build/sil-vm so that later VM runs do not recompile under emulation).
SIL_VM_SHARE   := build/sil-vm
SIL_VM_ENV      = --env MPLCONFIGDIR=/tmp/mpl --env NUMBA_CACHE_DIR=$(abspath $(SIL_VM_SHARE))/numba-cache
SIL_VM_TIMEOUT ?= 1800

# What a run needs built: the flight code as a shared object (inproc) and the node
# program (vcan); their rules and names live in mk/can.mk.
SIL_DEPS := $(CAN_INPROC) $(CAN_NODE)

.PHONY: sil sil-truth sil-real sil-vcan sil-mc sil-swarm sil-swarm-real test-sil
sil: setup $(SIL_DEPS)
	$(PY) -m sil run $(SIL_SCENARIO) --out $(SIL_OUT) --force --transport inproc $(SIL_ARGS)
	@echo "figures: $(abspath $(SIL_OUT))/fig*.png   summary: $(abspath $(SIL_OUT))/summary.json"

sil-truth: setup $(SIL_DEPS)
	$(PY) -m sil run $(SIL_SCENARIO) --out $(SIL_TRUTH_OUT) --force --transport inproc --attitude-source truth $(SIL_ARGS)
	@echo "figures: $(abspath $(SIL_TRUTH_OUT))/fig*.png   summary: $(abspath $(SIL_TRUTH_OUT))/summary.json"

sil-real: setup $(SIL_DEPS)
	$(PY) -m sil run $(SIL_REAL_SCENARIO) --out $(SIL_REAL_OUT) --force --transport inproc $(SIL_ARGS)
	@echo "figures: $(abspath $(SIL_REAL_OUT))/fig*.png   summary: $(abspath $(SIL_REAL_OUT))/summary.json"

sil-swarm: setup $(SIL_DEPS)
	$(PY) -m sil run $(SIL_SWARM_SCENARIO) --out $(SIL_SWARM_OUT) --force --transport inproc --hours $(SIL_SWARM_HOURS) $(SIL_ARGS)
	@echo "figures: $(abspath $(SIL_SWARM_OUT))/fig_swarm*.png   summary: $(abspath $(SIL_SWARM_OUT))/summary.json"

sil-swarm-real: setup $(SIL_DEPS)
	$(PY) -m sil run $(SIL_SWARM_REAL_SCENARIO) --out $(SIL_SWARM_REAL_OUT) --force --transport inproc $(SIL_ARGS)
	@echo "figures: $(abspath $(SIL_SWARM_REAL_OUT))/fig_swarm*.png   summary: $(abspath $(SIL_SWARM_REAL_OUT))/summary.json"

sil-vcan: setup $(SIL_DEPS)
	@mkdir -p $(SIL_VM_SHARE)
	@if [ ! -e /sys/class/net/vcan0 ]; then echo "sil-vcan: no vcan0 on this kernel: running in the qemu VM (emulated, so slow)"; fi
	scripts/vm/with-vcan.sh --timeout $(SIL_VCAN_TIMEOUT) --share $(SIL_VM_SHARE) $(SIL_VM_ENV) -- \
	  $(abspath $(PY)) -m sil run $(SIL_SCENARIO) --out $(abspath $(SIL_VM_SHARE))/paper-vcan --force --transport vcan \
	  --hours $(SIL_VCAN_HOURS) --no-progress $(SIL_ARGS)
	@rm -rf $(SIL_VCAN_OUT) && mkdir -p $(dir $(SIL_VCAN_OUT)) && cp -r $(SIL_VM_SHARE)/paper-vcan $(SIL_VCAN_OUT)
	@echo "figures: $(abspath $(SIL_VCAN_OUT))/fig*.png   summary: $(abspath $(SIL_VCAN_OUT))/summary.json"

sil-mc: setup $(SIL_DEPS)
	$(PY) -m sil mc $(SIL_MC_CAMPAIGN) --out $(SIL_MC_OUT) $(if $(SIL_MC_RUNS),--runs $(SIL_MC_RUNS)) $(SIL_MC_ARGS)
	@echo "table: $(abspath $(SIL_MC_OUT))/runs.parquet   report: $(abspath $(SIL_MC_OUT))/report.md"

test-sil: $(VENV_STAMP) $(SIL_DEPS)
	$(PYTEST) -q -rs tests/py/test_sil_*.py
	@if [ -e /sys/class/net/vcan0 ]; then :; \
	elif ! command -v qemu-system-x86_64 >/dev/null 2>&1 || [ ! -x scripts/vm/with-vcan.sh ]; then \
	  echo "test-sil: vcan part SKIPPED: no vcan0 on this kernel and no qemu VM (scripts/vm, qemu-system-x86_64)"; \
	else \
	  echo "test-sil: vcan part (tests/py/test_sil_vcan.py) inside the qemu VM"; mkdir -p $(SIL_VM_SHARE); \
	  scripts/vm/with-vcan.sh --timeout $(SIL_VM_TIMEOUT) --share $(SIL_VM_SHARE) $(SIL_VM_ENV) -- \
	    $(abspath $(PY)) -m pytest -q -rs -p no:cacheprovider tests/py/test_sil_vcan.py; \
	fi

TEST_TARGETS += test-sil
