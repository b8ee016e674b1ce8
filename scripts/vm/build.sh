#!/usr/bin/env bash
# Builds the kernel + initramfs of the vcan VM into build/vm/ (see docs/vm-vcan.md).
#   scripts/vm/build.sh            build if any input changed, else do nothing
#   scripts/vm/build.sh --force    rebuild
# The kernel is Debian's current linux-image-<abi>-amd64, resolved from the
# linux-image-amd64 metapackage, downloaded with `apt-get download` (never
# installed). The -cloud-amd64 flavour would not do: it has no CAN at all.
# Outputs: build/vm/vmlinuz (+ vmlinux, its unpacked ELF), build/vm/initramfs.cpio.gz,
# build/vm/image.env (what was built, and the cache key).
set -euo pipefail
cd "$(dirname "$0")/../.."
VM=build/vm
HERE=scripts/vm
FORCE=0
case "${1:-}" in
  --force) FORCE=1 ;;
  "") ;;
  *) echo "usage: scripts/vm/build.sh [--force]" >&2; exit 2 ;;
esac
# What the guest needs: SocketCAN (can, raw and broadcast-manager sockets, the
# vcan driver), 9p over virtio for the host's files, and virtio-pci to carry it.
# kmods.py adds whatever these depend on (can-dev, netfs, fscache, virtio, ...).
MODULES=(can can-raw can-bcm vcan can-dev 9p 9pnet 9pnet_virtio netfs fscache virtio_pci)
BUSYBOX=/bin/busybox

say() { echo "vm-build: $*" >&2; }
fail() { echo "vm-build: ERROR: $*" >&2; exit 1; }

mkdir -p "$VM"
# Concurrent callers (make -j, two engineers) build once, one after the other.
exec 9> "$VM/.build.lock"
flock 9

# The guest has no libc: busybox must be the static build.
[[ -x $BUSYBOX ]] && ! { command -v file >/dev/null && file -L "$BUSYBOX" | grep -q 'dynamically linked'; } \
  || fail "$BUSYBOX is missing or not static. Run:  apt-get install -y busybox-static"

# --- cache: rebuild only when an input changed -----------------------------
# Inputs: the files below, the module list, and the kernel package apt resolves.
# That resolution can only change when apt's package lists change, so their
# names, sizes and mtimes stand in for it and the no-change path costs no
# apt-cache call (which takes about 1 s).
LOCAL_KEY=$( { echo "${MODULES[*]}"
  sha256sum "$BUSYBOX" "$HERE/init" "$HERE/kmods.py" "$HERE/vmlinux.py" "$HERE/build.sh"; } | sha256sum | cut -d' ' -f1)
APT_KEY=$(stat -c '%n %s %Y' /var/lib/apt/lists/*Packages* 2>/dev/null | sha256sum | cut -d' ' -f1)
built() { sed -n "s/^$1=//p" "$VM/image.env" 2>/dev/null; }
image_ok() {
  [[ $FORCE -eq 0 && -f $VM/initramfs.cpio.gz && $(built VM_LOCAL_KEY) == "$LOCAL_KEY" ]] \
    && [[ -n $(built VM_KERNEL_IMAGE) && -f $VM/$(built VM_KERNEL_IMAGE) ]]
}
if image_ok && [[ $(built VM_APT_KEY) == "$APT_KEY" ]]; then exit 0; fi

# --- which kernel package --------------------------------------------------
# The metapackage's Depends names the current ABI package and pins its version,
# e.g. "Depends: linux-image-6.1.0-58-amd64 (= 6.1.194-1)".
resolve_pkg() {
  apt-cache show --no-all-versions linux-image-amd64 2>/dev/null \
    | sed -n 's/^Depends:.*\(linux-image-[0-9][^ ,]*-amd64\) (= \([^)]*\)).*/\1 \2/p' | head -n1
}
RES=$(resolve_pkg || true)
if [[ -z "$RES" ]]; then
  say "apt cache does not know linux-image-amd64; running apt-get update"
  if [[ $(id -u) -eq 0 ]] && apt-get update -qq >/dev/null 2>&1; then RES=$(resolve_pkg || true); fi
fi
if [[ -z "$RES" ]]; then
  if image_ok; then
    say "cannot resolve linux-image-amd64 (no apt cache/network); keeping the image already built"
    exit 0
  fi
  fail "cannot resolve the kernel package. Run:  apt-get update && apt-cache depends linux-image-amd64"
fi
read -r PKG VER <<<"$RES"
KREL=${PKG#linux-image-}
APT_KEY=$(stat -c '%n %s %Y' /var/lib/apt/lists/*Packages* 2>/dev/null | sha256sum | cut -d' ' -f1)
if image_ok && [[ $(built VM_KERNEL_PKG) == "$PKG" && $(built VM_KERNEL_VERSION) == "$VER" ]]; then
  sed -i "s/^VM_APT_KEY=.*/VM_APT_KEY=$APT_KEY/" "$VM/image.env"
  exit 0
fi
# image.env is written last, so an interrupted build is redone on the next call.
rm -f "$VM/image.env"
say "building image for $PKG $VER"

# --- download (not install) the kernel package -----------------------------
DEB_DIR=$VM/deb
mkdir -p "$DEB_DIR"
DEB=$(ls "$DEB_DIR/${PKG}_${VER//:/%3a}_amd64.deb" 2>/dev/null || true)
if [[ -z "$DEB" ]]; then
  # The _apt sandbox user may not write into the repo; the download is an
  # ordinary apt client fetch into build/vm/deb either way.
  ( cd "$DEB_DIR" && apt-get download -q -o APT::Sandbox::User="$(id -un)" "$PKG=$VER" >/dev/null ) \
    || fail "apt-get download $PKG=$VER failed. Run:  (cd $DEB_DIR && apt-get update && apt-get download $PKG)"
  DEB=$(ls "$DEB_DIR/${PKG}_"*"_amd64.deb" | head -n1)
  # Older kernels' .deb files are dead weight (70 MB each).
  find "$DEB_DIR" -name 'linux-image-*.deb' ! -path "$DEB" -delete
fi

# --- kernel and modules ----------------------------------------------------
WORK=$(mktemp -d "$VM/.build.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
dpkg-deb -x "$DEB" "$WORK/pkg" || fail "cannot unpack $DEB (delete it and rerun)"
MODDIR=$WORK/pkg/lib/modules/$KREL
[[ -f $WORK/pkg/boot/vmlinuz-$KREL && -d $MODDIR ]] || fail "$DEB has no boot/vmlinuz-$KREL or lib/modules/$KREL"
grep -qx 'CONFIG_CAN_VCAN=[ym]' "$WORK/pkg/boot/config-$KREL" || fail "$PKG has no vcan driver (CONFIG_CAN_VCAN)"

ROOT=$WORK/initramfs
mkdir -p "$ROOT/bin" "$ROOT/lib/modules"
python3 "$HERE/kmods.py" "$MODDIR" "$ROOT/lib/modules" "${MODULES[@]}" >&2
cp "$BUSYBOX" "$ROOT/bin/busybox"
install -m 0755 "$HERE/init" "$ROOT/init"
# /dev/console comes from the kernel's built-in initramfs, which this archive
# is unpacked over. busybox cpio: Debian has no GNU cpio by default.
( cd "$ROOT" && find . | LC_ALL=C sort | "$BUSYBOX" cpio -o -H newc -R 0:0 2>/dev/null ) | gzip -1 > "$WORK/initramfs.cpio.gz"

cp "$WORK/pkg/boot/vmlinuz-$KREL" "$VM/vmlinuz"
mv "$WORK/initramfs.cpio.gz" "$VM/initramfs.cpio.gz"
# Booting the unpacked ELF kernel through PVH halves boot time under TCG.
KIMAGE=vmlinuz
if python3 "$HERE/vmlinux.py" "$VM/vmlinuz" "$WORK/vmlinux"; then
  mv "$WORK/vmlinux" "$VM/vmlinux"; KIMAGE=vmlinux
else
  rm -f "$VM/vmlinux"; say "booting the compressed bzImage instead (slower)"
fi
cat > "$VM/image.env" <<EOF
VM_KERNEL_PKG=$PKG
VM_KERNEL_VERSION=$VER
VM_KERNEL_RELEASE=$KREL
VM_KERNEL_IMAGE=$KIMAGE
VM_MODULES="$(tr '\n' ' ' < "$ROOT/lib/modules/order" | sed 's/ $//')"
VM_LOCAL_KEY=$LOCAL_KEY
VM_APT_KEY=$APT_KEY
EOF
say "built $VM/vmlinuz and $VM/initramfs.cpio.gz ($(du -k "$VM/initramfs.cpio.gz" | cut -f1) KiB) from $PKG $VER"
