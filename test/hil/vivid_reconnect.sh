#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# A camera unplugged mid-stream and plugged back in: the vision stack's V4L2 frame source
# (vision/frame_source.h) streams from vivid; vivid's Disconnect control makes the device behave as
# a USB camera pulled out (the stream errors and the node is unregistered: opening it fails) until
# the last open handle on it is closed, when vivid plugs it back in.  The test holds a handle of
# its own for a while, so the camera stays away, then lets go.  The source must notice the loss,
# keep answering (timeouts, not errors, not a crash) while its reopen attempts fail, then reopen
# the node by itself and deliver good frames again (test/hil/v4l2_source.cpp --through-unplug).
. tools/hil/testlib.sh
hil_need modprobe v4l2-ctl
[ -x "$HIL_BIN/v4l2_source" ] || hil_fail "v4l2_source not built in $HIL_BIN"

hil_vivid_node # one vivid instance with only a video capture node: $node
v4l2-ctl -d "$node" --list-ctrls | grep -q '^ *disconnect ' ||
  hil_fail "vivid on $node has no Disconnect control: $(v4l2-ctl -d "$node" --list-ctrls 2>&1 | head -40)"

exec 3< "$node" || hil_fail "cannot open $node"  # our handle: the camera stays away while we hold it
log=$HIL_ARTEFACTS/vivid_reconnect.log
"$HIL_BIN/v4l2_source" "$node" 320 180 30 10 "$HIL_ARTEFACTS/vivid_reconnect.png" --through-unplug 40 3<&- > "$log" 2>&1 &
src=$!
hil_wait 30 grep -q 'unplug now' "$log" || { kill $src 2>/dev/null; hil_fail "the source did not start streaming: $(cat "$log")"; }

# Pull it out.
v4l2-ctl -d "$node" -c disconnect=1 3<&- || hil_fail "could not press vivid's Disconnect control"
hil_wait 15 grep -q 'v4l2_source: lost' "$log" || { kill $src 2>/dev/null; hil_fail "the source did not notice the unplug: $(cat "$log")"; }
grep 'v4l2_source: lost' "$log" | grep -q 'gone, reconnecting' ||
  { kill $src 2>/dev/null; hil_fail "the source reported the loss but not that it is reconnecting: $(cat "$log")"; }
sleep 2 # away for 2 s: four reopen attempts (reconnect_ms 500), all refused
kill -0 $src 2>/dev/null || hil_fail "the source exited while the camera was gone: $(cat "$log")"
grep -q 'v4l2_source: reconnected' "$log" && hil_fail "the source reconnected while the camera was away: $(cat "$log")"

# Plug it back in: our handle closed, vivid registers the node again.
exec 3<&-
wait $src
rc=$?
cat "$log"
[ $rc = 0 ] || hil_fail "the source did not deliver frames after the camera came back (exit $rc)"
grep -q 'v4l2_source: reconnected' "$log" || hil_fail "no reconnect reported"
echo "ok: the V4L2 source lost $node on the unplug, waited while it was away and streamed again after the replug"
