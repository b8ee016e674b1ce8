# pytest over tests/py (sim, sil, codec-vs-DBC, closed-loop checks).
.PHONY: test-py
test-py: $(VENV_STAMP) fsw
	$(PYTEST) -q tests/py
TEST_TARGETS += test-py
