# SPDX-License-Identifier: Apache-2.0
# Compare two dives of one scenario from their ground-truth logs (divebuddy-sim's truth.csv, the
# same columns in a lockstep sim-backend run and in a HIL run): depth = -z_m (column 4).  Each
# run's clock starts when its robot first passes START_M (default 0.5 m) on the way down (a HIL
# run spends a few seconds booting the drives before it dives); the two depth curves are then
# compared row by row (both logs at the scenario's truth rate) until the earlier of the two
# leaves START_M for the last time.  Prints "RMS_M MAX_M SECONDS REF_MAX_M RUN_MAX_M
# REF_START_S RUN_START_S"; exits 1 when a run never passes START_M or the logs' rates differ.
#   awk -F, -f tools/hil/dive_compare.awk REF_TRUTH.csv RUN_TRUTH.csv
BEGIN { if (start_m == "") start_m = 0.5 }
function root(x,  r, i) { # square root by Newton's method: Debian's busybox-static awk (the HIL
                          # guest's) is built without its math library
  if (x <= 0) return 0
  r = x > 1 ? x : 1
  for (i = 0; i < 60; i++) r = (r + x / r) / 2
  return r
}
FNR == 1 { file++; next }
{
  n[file]++
  t[file, n[file]] = $1 + 0
  d[file, n[file]] = -$4
  if (-$4 > maxd[file]) maxd[file] = -$4
  if (-$4 >= start_m) { if (!first[file]) first[file] = n[file]; last[file] = n[file] }
}
END {
  if (file != 2 || !first[1] || !first[2]) exit 1
  dt1 = t[1, 2] - t[1, 1]; dt2 = t[2, 2] - t[2, 1]
  if (dt1 <= 0 || dt2 - dt1 > 1e-6 || dt1 - dt2 > 1e-6) exit 1
  len = last[1] - first[1]; if (last[2] - first[2] < len) len = last[2] - first[2]
  for (k = 0; k <= len; k++) {
    e = d[2, first[2] + k] - d[1, first[1] + k]
    if (e < 0) e = -e
    sq += e * e
    if (e > mx) mx = e
  }
  printf "%.4f %.4f %.2f %.3f %.3f %.3f %.3f\n", root(sq / (len + 1)), mx, len * dt1, maxd[1], maxd[2],
    t[1, first[1]], t[2, first[2]]
}
