# pytest over the simulator and the timing tools. The CAN tests run in
# test-can / test-vcan and the SIL tests in test-sil (mk/can.mk, mk/sil.mk),
# each with the builds they need, so nothing here runs twice.
.PHONY: test-py
test-py: $(VENV_STAMP)
	$(PYTEST) -q tests/py/test_sim_*.py tests/py/test_timing_tools.py
TEST_TARGETS += test-py
