#!/usr/bin/env bash
# Installs what the project needs on a fresh Debian bookworm machine:
#   scripts/setup.sh apt   -> the Debian packages in scripts/apt-packages.txt that are missing
#   scripts/setup.sh venv  -> .venv with the pinned requirements.txt
# Idempotent and quiet when everything is present. Where it cannot install
# (not root, no network) it stops and prints the exact command to run.
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt() {
  local missing=()
  while read -r pkg; do
    [[ -z "$pkg" || "$pkg" == \#* ]] && continue
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
  done < scripts/apt-packages.txt
  [[ ${#missing[@]} -eq 0 ]] && return 0
  echo "setup: installing Debian packages: ${missing[*]}"
  if [[ $(id -u) -ne 0 ]]; then
    echo "setup: not root; run:  sudo apt-get update && sudo apt-get install -y ${missing[*]}" >&2
    exit 1
  fi
  if ! { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null; }; then
    echo "setup: apt-get failed (no network?); run:  apt-get update && apt-get install -y ${missing[*]}" >&2
    exit 1
  fi
}

need_venv() {
  local stamp=.venv/.requirements.stamp
  if [[ -f $stamp ]] && cmp -s requirements.txt "$stamp"; then return 0; fi
  echo "setup: creating .venv from requirements.txt"
  [[ -x .venv/bin/python ]] || python3 -m venv .venv || {
    echo "setup: python3 -m venv failed; run:  apt-get install -y python3-venv && python3 -m venv .venv" >&2; exit 1; }
  if ! .venv/bin/pip install -q --disable-pip-version-check -r requirements.txt; then
    echo "setup: pip install failed (no network?); run:  .venv/bin/pip install -r requirements.txt" >&2
    exit 1
  fi
  cp requirements.txt "$stamp"
}

case "${1:-all}" in
  apt) need_apt ;;
  venv) need_venv ;;
  all) need_apt; need_venv ;;
  *) echo "usage: scripts/setup.sh [apt|venv|all]" >&2; exit 2 ;;
esac
