#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# make deps: install what divebuddy needs on Debian 12, only what is missing.  Idempotent and quick
# when everything is there.  Usage: tools/deps.sh VENV_DIR [CANOPEN_VENV_DIR]
set -euo pipefail
venv=${1:?usage: tools/deps.sh VENV_DIR [CANOPEN_VENV_DIR]}
canopen_venv=${2:-$(dirname "$venv")/venv-canopen}

# tunable: the pinned MAVLink generator.  Bumping it regenerates the headers (build/*/gen).
PYMAVLINK_VERSION=2.4.50
# tunable: the HIL interop test's independent CANopen peers (test/hil/canopen_interop.sh), with
# every package pip fetches for them pinned, so that a new release of a dependency cannot change
# the peer under the test.  python-can's socketcan interface needs only the standard library.
CANOPEN_PINS=(canopen==2.4.1 python-can==4.6.1 packaging==26.4 typing_extensions==4.16.0 wrapt==1.17.3)

debs=(
  build-essential pkg-config python3 python3-venv
  libinih-dev libode-dev libopencv-dev libopencv-contrib-dev libeigen3-dev libapriltag-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcairo2-dev rt-tests valgrind
  libsocketcan-dev
  libgpiod-dev libgps-dev gpsd
)
# The vision tests' real photographs of markers, which nobody here made: the ArUco tutorials'
# pictures in OpenCV's documentation (test/unit/real_photos_test.cpp).
debs+=(opencv-doc)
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

# canopen (PyPI) and python-can in a venv of their own: the HIL guest runs it over 9p with the
# interpreter the image carries (tools/hil/mkinitramfs.sh), so it is made from /usr/bin/python3
# too, and it is kept apart from the generator's.
want="${CANOPEN_PINS[*]}"
if [[ ! -x "$canopen_venv/bin/python" ]] || [[ "$(cat "$canopen_venv/.pinned" 2>/dev/null)" != "$want" ]]; then
  echo "make deps: installing $want into $canopen_venv"
  rm -rf "$canopen_venv"
  /usr/bin/python3 -m venv "$canopen_venv"
  "$canopen_venv/bin/pip" install -q --disable-pip-version-check --no-deps "${CANOPEN_PINS[@]}"
  # --no-deps takes the pins as the whole set: pip check says whether they still satisfy each other.
  if ! out=$("$canopen_venv/bin/pip" check --disable-pip-version-check 2>&1); then
    echo "make deps: $canopen_venv: $out" >&2
    exit 1
  fi
  echo "$want" > "$canopen_venv/.pinned"
fi
