# SPDX-License-Identifier: Apache-2.0
# CAN bus load from a candump -L log ("(t) IFACE ID#DATA" lines): every frame between the first
# SYNC (0x080) after the last SDO frame (0x580/0x600 + node id: the configuration is over) and the
# last SYNC, each at its worst-case length on the wire with bit stuffing, 47 + 8n + floor((33 +
# 8n) / 4) bits for n data bytes (docs/hardware.md).  Prints "SYNC_HZ LOAD LOAD_PER_CYCLE":
# the SYNC rate seen, the load as measured (fraction of BITRATE, default 1 Mbit/s), and the load
# per SYNC cycle at the configured SYNC_HZ (default 250; under emulation the master cannot keep
# its 1 kHz loop, so its SYNC comes slower and the measured load reads low).  Exits 1 with fewer
# than 10 SYNCs after the configuration.
#   awk -v bitrate=1000000 -v sync_hz=250 -f tools/hil/can_load.awk LOG
BEGIN { if (bitrate == "") bitrate = 1e6; if (sync_hz == "") sync_hz = 250 }
$1 ~ /^\(/ && $3 ~ /#/ {
  n_lines++
  t[n_lines] = substr($1, 2, length($1) - 2) + 0
  split($3, f, "#")
  n = length(f[2]) / 2
  b[n_lines] = 47 + 8 * n + int((33 + 8 * n) / 4)
  sync[n_lines] = f[1] == "080"
  if (f[1] ~ /^(58|59|60|61)/) last_sdo = t[n_lines]
}
END {
  for (i = 1; i <= n_lines; i++)
    if (sync[i] && t[i] > last_sdo) { if (s0 == "") s0 = t[i]; s1 = t[i]; ns++ }
  if (ns < 10) exit 1
  for (i = 1; i <= n_lines; i++) if (t[i] >= s0 && t[i] < s1) bits += b[i]
  printf "%.1f %.4f %.4f\n", (ns - 1) / (s1 - s0), bits / (s1 - s0) / bitrate, bits / (ns - 1) * sync_hz / bitrate
}
