# Onboard IGRF (fsw_igrf.h, docs/fsw-field.md): the coefficient table and the reference test
# vectors are generated from ppigrf's IGRF-14 file by fsw/igrf/gen.py.
#
#   make igrf-gen      rewrite fsw/include/fsw_igrf_table.h, fsw/src/fsw_igrf_table.c, tests/c/igrf_vectors.h
#   make test-igrf     the generated files up to date (gen.py --check), the table against the plant's
#                      coefficients (tests/py/test_igrf_table.py)
IGRF_GEN := fsw/igrf/gen.py

.PHONY: igrf-gen test-igrf
igrf-gen: $(VENV_STAMP)
	$(PY) $(IGRF_GEN) --write

test-igrf: $(VENV_STAMP)
	$(PY) $(IGRF_GEN) --check
	$(PYTEST) -q tests/py/test_igrf_table.py

TEST_TARGETS += test-igrf
