# Real SocketCAN where the kernel has none: a qemu VM (TCG) with a stock Debian
# kernel, the host root mounted read-only and vcan0 up (docs/vm-vcan.md).
#   make vm-image   download the kernel .deb and build build/vm/{vmlinux,initramfs.cpio.gz}
#   make vm-check   boot it, check vcan0 with can-utils and python-can, measure the round trip
# For other targets:
#   $(VM_RUN) --timeout 600 -- CMD...      always in the VM
#   $(WITH_VCAN) --timeout 600 -- CMD...   directly if this kernel has vcan0, else in the VM
#   $(HAVE_VCAN)                           exit 0 when this kernel has vcan0
# CMD runs from the repo root on a read-only root; it writes results into
# $$MAGDRAG_VM_SHARE (default build/vm/share; choose with --share DIR).
VM_RUN    := scripts/vm/run.sh
WITH_VCAN := scripts/vm/with-vcan.sh
HAVE_VCAN := scripts/vm/have-vcan.sh

.PHONY: vm-image vm-check
vm-image:
	@scripts/vm/build.sh
vm-check: $(VENV_STAMP)
	@scripts/vm/check.sh
TEST_TARGETS += vm-check
