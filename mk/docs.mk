# Docs that a program can check (scripts/docs/check.py): the cycle's config key table in
# docs/fsw-cycle.md against the keys and defaults the flight library prints, the struct sizes
# of docs/fsw-cycle.md and docs/fsw-ekf.md, and every
# "tests/c/test_X.c, N tests" claim in docs/ against the file; and (scripts/docs/api_check.py)
# that every function of the public flight headers fsw/include/*.h has a Doxygen comment with a
# brief, one @param[in|out] per parameter by name and @return exactly when it returns a value.
#
#   make docs-check    part of make test
#   make docs-api      the Doxygen reference of fsw/include (docs/Doxyfile) in build/api/html;
#                      any doxygen warning fails it (part of make test; doxygen is in
#                      scripts/apt-packages.txt)
.PHONY: docs-check docs-api
docs-check: $(BUILD)/host/tests/test_cycle $(BUILD)/host-double/tests/test_cycle $(VENV_STAMP)
	$(PY) scripts/docs/check.py --cycle-defaults $(BUILD)/host/tests/test_cycle \
	  --cycle-double $(BUILD)/host-double/tests/test_cycle
	$(PY) scripts/docs/api_check.py
	$(PYTEST) -q tests/py/test_docs_check.py tests/py/test_api_check.py

docs-api:
	@scripts/setup.sh apt
	@rm -rf $(BUILD)/api && mkdir -p $(BUILD)/api
	doxygen docs/Doxyfile
	@echo "docs-api: $(BUILD)/api/html/index.html, no doxygen warning"

TEST_TARGETS += docs-check docs-api
