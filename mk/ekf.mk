# The EKF's transition matrix, generated from a sympy model (fsw/ekf/gen.py, docs/fsw-ekf.md
# "Generated transition matrix").
#
#   make ekf-gen       rewrite fsw/src/fsw_ekf_jac_gen.c
#   make test-ekf-gen  every emitted entry of Phi equals sympy's derivation of the model, for every pair of
#                      disturbance models, and fsw/src/fsw_ekf_jac_gen.c is what gen.py writes (gen.py --check)
EKF_GEN := fsw/ekf/gen.py

.PHONY: ekf-gen test-ekf-gen
ekf-gen: $(VENV_STAMP)
	$(PY) $(EKF_GEN) --write

test-ekf-gen: $(VENV_STAMP)
	$(PY) $(EKF_GEN) --check

TEST_TARGETS += test-ekf-gen
