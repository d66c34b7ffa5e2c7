#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# The HIL environment's camera: the vivid module loads, exposes a V4L2 video capture node, takes a
# format, and streams frames of exactly that size through mmap, first with v4l2-ctl, then through
# the vision stack's own V4L2 frame source (vision/frame_source.h, test/hil/v4l2_source.cpp):
# format and size negotiated, mmap streaming, the driver's timestamps.  Two frames from v4l2-ctl
# and the source's first frame (PNG) are kept as artefacts.
. tools/hil/testlib.sh
hil_need modprobe v4l2-ctl

hil_vivid_node # one vivid instance with only a video capture node: $node

info=$(v4l2-ctl -d "$node" --info) || hil_fail "v4l2-ctl --info on $node failed"
echo "$info"
echo "$info" | grep -q 'Driver name *: vivid' || hil_fail "$node: driver is not vivid"
echo "$info" | grep -q 'Video Capture' || hil_fail "$node: no Video Capture capability"
echo "$info" | grep -q 'Streaming' || hil_fail "$node: no Streaming capability"

# 320x180 is the smallest of the sizes vivid's default (webcam) input offers.
v4l2-ctl -d "$node" --set-fmt-video=width=320,height=180,pixelformat=YUYV ||
  hil_fail "could not set 320x180 YUYV on $node"
fmt=$(v4l2-ctl -d "$node" --get-fmt-video)
echo "$fmt" | grep -q 'Width/Height *: 320/180' || hil_fail "format not taken: $fmt"
echo "$fmt" | grep -q "'YUYV'" || hil_fail "pixel format not YUYV: $fmt"

out=$HIL_ARTEFACTS/vivid_capture.320x180.yuyv
v4l2-ctl -d "$node" --stream-mmap=3 --stream-count=2 --stream-to="$out" ||
  hil_fail "mmap streaming from $node failed"
size=$(wc -c < "$out")
hil_expect_eq "bytes in 2 frames of 320x180 YUYV" $((2 * 320 * 180 * 2)) "$size"
echo "v4l2-ctl: $node is vivid, 320x180 YUYV, 2 frames streamed ($size bytes)"

# The vision stack's V4L2 source: 640x360 at 30 fps asked, 30 frames read and checked.
[ -x "$HIL_BIN/v4l2_source" ] || hil_fail "v4l2_source not built in $HIL_BIN"
"$HIL_BIN/v4l2_source" "$node" 640 360 30 30 "$HIL_ARTEFACTS/vivid_capture.source.png" ||
  hil_fail "the vision stack's V4L2 source failed on $node"
[ -s "$HIL_ARTEFACTS/vivid_capture.source.png" ] || hil_fail "no frame saved from the V4L2 source"
echo "ok: $node is vivid; v4l2-ctl and the vision stack's V4L2 source both stream from it"
