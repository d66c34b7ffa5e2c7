#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Assemble what the HIL guest boots from (QEMU mode), or keep what is there when no input changed.
#
# Usage: tools/hil/mkinitramfs.sh KERNEL_VERSION OUT_DIR BINARY...
#
# OUT_DIR/initramfs.cpio holds:
#   - busybox (every applet not shadowed by a host tool) and dash as /bin/sh; /init;
#   - the host programs of tools/hil/host-tools (iproute2, can-utils, v4l2-ctl, coreutils timeout);
#   - the kernel modules of tools/hil/modules, the virtio/9p ones, and their dependencies;
#   - Debian's Python (the interpreter /usr/bin/python3 points to, and its standard library less
#     the test suite, IDLE, Tk, ensurepip, lib2to3 and the static libpython of config-*), for the
#     HIL tests' independent CANopen peers (test/hil/py/; their packages stay in
#     build/venv-canopen, reached over 9p like the rest of the repository);
#   - every shared library of those programs and of the BINARY arguments (the repository's built
#     programs and tests), at the paths ldd resolves them to.
# The binaries themselves, the tests and config/ are not copied: the guest mounts the repository
# read-only over 9p.  So rebuilding a program changes nothing here; a new library does.
# The libraries (~275 MB: OpenCV, ODE, BLAS for the simulator) are in the image, not shared over
# 9p: the dynamic loader's page faults make one 9p round trip each, and the simulator then took
# 5-20 s to start instead of 2.5 s; in the image they cost ~3 s of boot (docs/hil.md).
#
# The cache key is a hash over every input file's path, size and mtime (each file of Python's
# standard library among them), the kernel version, the lists and this script;
# OUT_DIR/initramfs.cpio.key holds it.  The image is an uncompressed newc cpio: decompressing in
# the emulated CPU would cost more than reading the extra bytes.
set -euo pipefail
kver=${1:?usage: mkinitramfs.sh KERNEL_VERSION OUT_DIR BINARY...}
outdir=${2:?usage: mkinitramfs.sh KERNEL_VERSION OUT_DIR BINARY...}
shift 2
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
moddir=/lib/modules/$kver
image=$outdir/initramfs.cpio

die() { echo "hil: mkinitramfs: $*" >&2; exit 1; }
list() { sed -e 's/#.*//' -e 's/[[:space:]]//g' -e '/^$/d' "$1"; }
keyof() { # keyof WORDS... -- FILES...: hash of the words and the files' names, sizes, mtimes
  local words=()
  while [[ $1 != -- ]]; do words+=("$1"); shift; done
  shift
  {
    echo "${words[*]}"
    if (($#)); then stat -L -c '%n %s %Y' "$@"; fi
  } | sha256sum | cut -d' ' -f1
}

[[ -d $moddir ]] || die "no modules for kernel $kver in $moddir (make deps installs linux-image-amd64)"
command -v depmod > /dev/null || die "depmod (kmod) not found: run make deps"
command -v cpio > /dev/null || die "cpio not found: run make deps"
busybox=$(command -v busybox) || die "busybox not found: run make deps (busybox-static)"
mkdir -p "$outdir"

# ---- what goes in ----------------------------------------------------------------------------
# The guest's /init needs these to mount the host's folders; they are always there.
early_modules=(virtio_pci 9pnet_virtio 9p)
mapfile -t modules < <(printf '%s\n' "${early_modules[@]}"; list "$here/modules")

tools=()
while read -r t; do
  p=$(command -v "$t") || die "host tool '$t' (tools/hil/host-tools) not found: run make deps"
  tools+=("$(readlink -f "$p")")
done < <(list "$here/host-tools")

# Python: Debian's interpreter, the one build/venv-canopen was made from (tools/deps.sh), and its
# standard library.  __pycache__ stays: without it every import would compile again on each boot,
# under emulation.  Left out: what no test imports.  A host without /usr/bin/python3 (make deps
# installs it) gives an image without Python, and the tests that need it fail.
python= pystdlib= pyfiles=()
if [[ -x /usr/bin/python3 ]]; then
  python=$(readlink -f /usr/bin/python3) # /usr/bin/python3.11 on Debian 12
  pystdlib=/usr/lib/${python##*/}
  [[ -f $pystdlib/os.py ]] || die "no standard library for $python in $pystdlib"
  tools+=("$python")
  mapfile -t pyfiles < <(find "$pystdlib" \( -path "$pystdlib/test" -o -path "$pystdlib/idlelib" \
    -o -path "$pystdlib/tkinter" -o -path "$pystdlib/turtledemo" -o -path "$pystdlib/ensurepip" \
    -o -path "$pystdlib/lib2to3" -o -path "$pystdlib/config-*" \) -prune -o \( -type f -o -type l \) -print |
    LC_ALL=C sort)
fi
pyext=()
for f in "${pyfiles[@]}"; do [[ $f == */lib-dynload/*.so ]] && pyext+=("$f"); done

# Module files in load order (modprobe resolves modules.dep); built-in ones need nothing.
modlist=$(
  for m in "${modules[@]}"; do
    modprobe -S "$kver" --show-depends "$m" 2> /dev/null || die "module '$m' not found for $kver"
  done | awk '$1 == "insmod" { print $2 }' | awk '!seen[$0]++') || exit 1
mapfile -t modfiles <<< "$modlist"

# Shared libraries: ldd's "soname => /path (addr)" lines, and the loader's "/path (addr)" line.
libs_of() {
  local f out
  for f in "$@"; do
    out=$(ldd "$f" 2>&1) || continue # static, or not an ELF program at all (a script)
    if grep -q 'not found' <<< "$out"; then
      die "$f: missing libraries:"$'\n'"$(grep 'not found' <<< "$out")"
    fi
    awk '$2 == "=>" && $3 ~ /^\// { print $3 } $1 ~ /^\// { print $1 }' <<< "$out"
  done | sort -u
}
liblist=$(libs_of "$busybox" "${tools[@]}" "$@") || exit 1
# The Python extension modules' libraries: ldd over ~50 of them would add ~0.7 s to every check,
# so their list is kept beside the image, keyed by the modules themselves (only a changed module
# can need another library; the libraries' own changes count in the image's key below).
pylibs=
if ((${#pyext[@]})); then
  pykey=$(keyof "python libraries" -- "${pyext[@]}")
  pycache=$outdir/python-libs.list
  if [[ -s $pycache && "$(head -n 1 "$pycache")" == "$pykey" ]]; then
    pylibs=$(tail -n +2 "$pycache")
  else
    pylibs=$(libs_of "${pyext[@]}") || exit 1
    printf '%s\n%s\n' "$pykey" "$pylibs" > "$pycache"
  fi
fi
mapfile -t libs < <(printf '%s\n%s\n' "$liblist" "$pylibs" | sed '/^$/d' | LC_ALL=C sort -u)

# ---- the image -------------------------------------------------------------------------------
key=$(keyof "kernel $kver" -- "$busybox" "${tools[@]}" "${modfiles[@]}" "${libs[@]}" "${pyfiles[@]}" \
  "$here/guest-init" "$here/modules" "$here/host-tools" "$here/mkinitramfs.sh")
if [[ -s $image && "$(cat "$image.key" 2> /dev/null)" == "$key" ]]; then
  exit 0
fi

echo "hil: assembling initramfs (${#tools[@]} host tools, ${#modfiles[@]} modules, ${#libs[@]} libraries, ${#pyfiles[@]} Python files) -> $image"
root=$(mktemp -d "$outdir/initramfs.XXXXXX")
trap 'rm -rf "$root"' EXIT
# Debian's merged-/usr layout, so that the paths ldd printed on the host hold in the guest too.
mkdir -p "$root"/{usr/bin,usr/sbin,usr/lib,usr/lib64,dev,proc,sys,tmp,run,mnt,root,etc}
ln -s usr/bin "$root/bin"
ln -s usr/sbin "$root/sbin"
ln -s usr/lib "$root/lib"
ln -s usr/lib64 "$root/lib64"

put() { # put HOST_FILE: copy (dereferenced) to the same path, under /usr, in the image
  local rel=${1#/}
  case $rel in bin/* | sbin/* | lib/* | lib64/*) rel=usr/$rel ;; esac
  mkdir -p "$root/$(dirname "$rel")"
  cp -L "$1" "$root/$rel"
}
for f in "${tools[@]}" "${libs[@]}" "${modfiles[@]}"; do [[ -n $f ]] && put "$f"; done

if [[ -n $python ]]; then
  # The standard library as it lies (symlinks such as sitecustomize.py dereferenced); python3 is
  # the name build/venv-canopen/bin/python points to.
  printf '%s\0' "${pyfiles[@]#/}" | tar -C / --null -T - -chf - | tar -C "$root" -xf -
  ln -s "${python##*/}" "$root/usr/bin/python3"
fi
cp -L "$busybox" "$root/usr/bin/busybox"
for a in $("$busybox" --list); do
  [[ $a == busybox ]] && continue
  [[ -e $root/usr/bin/$a || -e $root/usr/sbin/$a ]] || ln -s busybox "$root/usr/bin/$a"
done
# sh is dash, as on the host (Debian's /bin/sh): busybox's ash is built to prefer its own applets
# over PATH, which would run busybox's ip and timeout instead of iproute2's and coreutils'.
ln -sf dash "$root/usr/bin/sh"

for f in modules.order modules.builtin modules.builtin.modinfo; do
  [[ -f $moddir/$f ]] && cp "$moddir/$f" "$root/usr/lib/modules/$kver/"
done
depmod -b "$root" "$kver"

install -m 0755 "$here/guest-init" "$root/init"
# nobody: gpsd drops its root privileges to it once it has opened the receiver
printf 'root:x:0:0:root:/root:/bin/sh\nnobody:x:65534:65534:nobody:/nonexistent:/bin/false\n' > "$root/etc/passwd"
printf 'root:x:0:\ntty:x:5:\ndialout:x:20:\nnogroup:x:65534:\n' > "$root/etc/group"
echo "divebuddy-hil" > "$root/etc/hostname"

(cd "$root" && find . -print0 | LC_ALL=C sort -z | cpio --null -o -H newc --quiet) > "$image.tmp"
mv "$image.tmp" "$image"
echo "$key" > "$image.key"
echo "hil: initramfs $(du -h "$image" | cut -f1)"
