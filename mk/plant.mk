# The C unit tests' attitude plant (tests/c/fsw_test.h) is checked against the SIL plant's
# kernels (sim/_kernels.py) on shared cases: tests/c/gen_plant_vectors.py evaluates the kernels
# and writes tests/c/plant_vectors.h, which tests/c/test_plant.c (run by every test-c variant) reads.
#
#   make plant-vectors-gen   rewrite tests/c/plant_vectors.h
#   make test-plant-vectors  the header up to date with the kernels (gen_plant_vectors.py --check)
PLANT_VEC_GEN := tests/c/gen_plant_vectors.py

.PHONY: plant-vectors-gen test-plant-vectors
plant-vectors-gen: $(VENV_STAMP)
	$(PY) $(PLANT_VEC_GEN) --write

test-plant-vectors: $(VENV_STAMP)
	$(PY) $(PLANT_VEC_GEN) --check

TEST_TARGETS += test-plant-vectors
