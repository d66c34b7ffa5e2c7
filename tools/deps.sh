#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# make deps: install what divebuddy needs on Debian 12, only what is missing.  Idempotent and quick
# when everything is there.  Usage: tools/deps.sh VENV_DIR
set -euo pipefail
venv=${1:?usage: tools/deps.sh VENV_DIR}

# tunable: the pinned MAVLink generator.  Bumping it regenerates the headers (build/*/gen).
PYMAVLINK_VERSION=2.4.50

debs=(
  build-essential pkg-config python3 python3-venv
  libinih-dev libode-dev libopencv-dev libopencv-contrib-dev libeigen3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcairo2-dev rt-tests valgrind
  libsocketcan-dev
  libgpiod-dev libgps-dev gpsd
)
# make hil (tools/hil/run, docs/hil.md): the tests' tools, and busybox, kmod and cpio for the QEMU
# guest's initramfs; QEMU and Debian's kernel (it ships vcan, vivid, i2c-stub) only where this
# kernel cannot create a vcan interface itself.
debs+=(iproute2 can-utils v4l-utils i2c-tools busybox-static kmod cpio)
if ! { modprobe -q vcan 2>/dev/null; ip link add dev dbdeps$$ type vcan 2>/dev/null && ip link delete dbdeps$$; }; then
  debs+=(qemu-system-x86 linux-image-amd64)
fi

missing=()
for p in "${debs[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if ((${#missing[@]})); then
  if [[ $(id -u) -ne 0 ]]; then
    if command -v sudo >/dev/null && sudo -n true 2>/dev/null; then
      SUDO=sudo
    else
      echo "make deps: missing Debian packages: ${missing[*]}" >&2
      echo "make deps: run as root (or with passwordless sudo), or install them by hand:" >&2
      echo "    sudo apt-get install ${missing[*]}" >&2
      exit 1
    fi
  else
    SUDO=
  fi
  echo "make deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  # An apt list older than the packages it names fails with 404s: refresh once and retry.
  if ! $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"; then
    $SUDO apt-get update -q
    $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
  fi
fi

# pymavlink (for mavgen) in a private venv under build/: Debian's python is externally managed.
want="pymavlink==${PYMAVLINK_VERSION}"
if [[ ! -x "$venv/bin/mavgen.py" ]] || [[ "$(cat "$venv/.pinned" 2>/dev/null)" != "$want" ]]; then
  echo "make deps: installing $want into $venv"
  rm -rf "$venv"
  /usr/bin/python3 -m venv "$venv"
  "$venv/bin/pip" install -q --disable-pip-version-check "$want"
  echo "$want" > "$venv/.pinned"
fi
