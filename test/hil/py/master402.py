# SPDX-License-Identifier: Apache-2.0
"""A CiA 301/402 master written with the Python ``canopen`` package, for the HIL interop test.

test/hil/canopen_interop.sh has it bring up one of divebuddy's emulated drives
(``divebuddy-sim --emulate-drives``, sim/cia402_drive.cpp) knowing nothing of it but its data
sheet, config/divebuddy-drive.eds: a master that nobody here wrote, through canopen's RemoteNode
and its CiA 402 profile (``canopen.profiles.p402.BaseNode402``).  The steps, each checked:

1. NMT reset communication to the node, and its boot-up message.
2. SDO reads: device type (profile 402), vendor id, device name, supported drive modes (0x6502).
3. The heartbeat producer (0x1017) on, and its heartbeats seen.
4. PDOs by canopen's pdo API: ``read()`` the drive's defaults, change the maps, ``save()``, then
   ``read()`` again and compare: RPDO1 (SYNC) target position, RPDO2 (event) controlword, TPDO1
   (SYNC) statusword + position actual value, TPDO2 (SYNC) mode display + velocity actual value.
5. The mode of operation by BaseNode402.op_mode (cyclic synchronous position), the interpolation
   period (0x60C2) to the SYNC period; NMT start; SYNC on.
6. BaseNode402.state to OPERATION ENABLED, stepping the state machine by the controlword.
7. A position ramp by RPDO1, the position actual value followed to within the tolerance.
8. A clean stop: Ready to switch on, Switch on disabled, SYNC and RPDOs off, pre-operational,
   heartbeat off; no EMCY all along.

It prints ``master402: ...`` as it goes, ends with ``master402: ok: ...`` and exit status 0, or
``master402: FAIL: ...`` and 1.  ``--json`` keeps the figures.

Run: ``build/venv-canopen/bin/python test/hil/py/master402.py --can vcan0 --node 11``.
"""

import argparse
import json
import logging
import sys
import threading
import time

import canopen
from canopen.nmt import NmtError
from canopen.profiles.p402 import BaseNode402
from canopen.sdo.exceptions import SdoError


class Failed(Exception):
    """A check did not hold."""


def say(msg):
    print("master402: " + msg, flush=True)


def check(cond, msg):
    if not cond:
        raise Failed(msg)


def pdo_shape(pdo):
    return {"cob_id": pdo.cob_id, "enabled": pdo.enabled, "type": pdo.trans_type,
            "map": [(v.index, v.subindex, v.length) for v in pdo.map]}


def configure_pdos(node, node_id):
    """The drive's PDOs by canopen's pdo API: read, change, save, read back and compare."""
    node.tpdo.read()
    node.rpdo.read()
    say("PDO defaults read: " + ", ".join(
        "%s 0x%X %s type %s [%s]" % (n, p.cob_id, "on" if p.enabled else "off", p.trans_type,
                                     " ".join("%04X" % v.index for v in p.map))
        for n, p in (("RPDO1", node.rpdo[1]), ("RPDO2", node.rpdo[2]), ("TPDO1", node.tpdo[1]),
                     ("TPDO2", node.tpdo[2]))))
    plan = (
        (node.rpdo[1], 0x200 + node_id, 1, (0x607A,)),  # applied at the next SYNC
        (node.rpdo[2], 0x300 + node_id, 255, (0x6040,)),  # the controlword: sent when set
        (node.tpdo[1], 0x180 + node_id, 1, (0x6041, 0x6064)),  # every SYNC
        (node.tpdo[2], 0x280 + node_id, 1, (0x6061, 0x606C)),
    )
    for pdo, cob_id, trans_type, objects in plan:
        pdo.clear()
        for index in objects:
            check(pdo.add_variable(index) is not None, "0x%04X is not in the EDS" % index)
        pdo.cob_id = cob_id
        pdo.trans_type = trans_type
        pdo.enabled = True
    wanted = [pdo_shape(p) for p, *_ in plan]
    node.rpdo.save()
    node.tpdo.save()
    node.tpdo.read()
    node.rpdo.read()
    got = [pdo_shape(p) for p, *_ in plan]
    check(got == wanted, "PDOs read back %s, saved %s" % (got, wanted))
    say("PDOs saved and read back: RPDO1 0x607A (SYNC), RPDO2 0x6040 (event), TPDO1 0x6041 0x6064, "
        "TPDO2 0x6061 0x606C (SYNC)")
    return got


def run(args, network, figures):
    node = BaseNode402(args.node, args.eds)
    network.add_node(node)
    # Under emulation (--slow) a process may stall for a few hundred ms: canopen's timeouts,
    # class attributes sized for a real bus, scaled (the protocol is the point here).
    node.sdo.RESPONSE_TIMEOUT *= args.slow
    for t in ("TIMEOUT_CHECK_TPDO", "TIMEOUT_SWITCH_STATE_SINGLE", "TIMEOUT_SWITCH_STATE_FINAL",
              "TIMEOUT_SWITCH_OP_MODE"):
        setattr(node, t, getattr(BaseNode402, t) * args.slow)
    wait_s = 2.0 * args.slow
    sync_s = args.sync_ms / 1000.0

    booted = threading.Event()
    node.nmt.add_heartbeat_callback(lambda state: booted.set() if state == 0 else None)
    node.nmt.state = "RESET COMMUNICATION"
    check(booted.wait(wait_s), "no boot-up from node %d within %.1f s of NMT reset communication" %
          (args.node, wait_s))
    say("node %d booted after NMT reset communication" % args.node)

    device_type = node.sdo[0x1000].raw
    vendor = node.sdo[0x1018][1].raw
    name = node.sdo[0x1008].raw
    modes = node.sdo[0x6502].raw
    figures.update(device_type=device_type, vendor_id=vendor, device_name=name, supported_modes=modes)
    check(device_type & 0xFFFF == 402, "device type 0x%08X: not a CiA 402 device" % device_type)
    say("identity: device type 0x%08X, vendor 0x%08X, '%s', supported drive modes 0x%08X" %
        (device_type, vendor, name, modes))

    node.sdo[0x1017].raw = args.heartbeat_ms
    state = node.nmt.wait_for_heartbeat(wait_s)
    check(state == "PRE-OPERATIONAL", "heartbeat says %s, expected PRE-OPERATIONAL" % state)
    say("heartbeat every %d ms: %s" % (args.heartbeat_ms, state))

    figures["pdos"] = configure_pdos(node, args.node)

    node.op_mode = "CYCLIC SYNCHRONOUS POSITION"  # canopen checks 0x6502 first, logs a failure
    check(node.sdo[0x6061].raw == 8, "modes of operation display %d, expected 8 (CSP)" % node.sdo[0x6061].raw)
    node.sdo[0x60C2][1].raw = args.sync_ms
    node.sdo[0x60C2][2].raw = -3
    say("mode CYCLIC SYNCHRONOUS POSITION, interpolation period %d ms" % args.sync_ms)

    node.nmt.state = "OPERATIONAL"
    network.sync.start(sync_s)
    node.setup_402_state_machine(read_pdos=False)
    tpdo1, rpdo1 = node.tpdo[1], node.rpdo[1]
    check(tpdo1.wait_for_reception(wait_s) is not None, "no TPDO1 within %.1f s of NMT start and SYNC" % wait_s)
    check(node.nmt.wait_for_heartbeat(wait_s) == "OPERATIONAL", "the heartbeat does not say OPERATIONAL")
    start = tpdo1[0x6064].raw
    rpdo1[0x607A].raw = start  # CSP: the first target is where the drive is
    rpdo1.start(sync_s)
    say("operational, SYNC every %d ms; %s, position %d" % (args.sync_ms, node.state, start))

    node.state = "OPERATION ENABLED"
    check(node.statusword & 0x1000, "statusword 0x%04X: bit 12 (following the target) not set" % node.statusword)
    check(node.op_mode == "CYCLIC SYNCHRONOUS POSITION", "TPDO2 says mode %s" % node.op_mode)
    say("OPERATION ENABLED, statusword 0x%04X (TPDO1)" % node.statusword)

    # The ramp: a step a SYNC period; what TPDO1 says meanwhile, then the settled position.
    seen = []
    tpdo1.add_callback(lambda pdo: seen.append(pdo[0x6064].raw))
    end = start + args.move
    for k in range(1, args.steps + 1):
        rpdo1[0x607A].raw = start + args.move * k // args.steps
        time.sleep(sync_s)
    deadline = time.monotonic() + wait_s
    while abs(tpdo1[0x6064].raw - end) > args.tolerance and time.monotonic() < deadline:
        tpdo1.wait_for_reception(wait_s)
    actual = tpdo1[0x6064].raw
    between = sorted(set(p for p in seen if min(start, end) < p < max(start, end)))
    figures.update(start=start, target=end, actual=actual, error=actual - end, intermediate=len(between))
    check(abs(actual - end) <= args.tolerance, "position %d, target %d: error %d > %d counts" %
          (actual, end, actual - end, args.tolerance))
    check(len(between) >= args.steps // 4, "only %d positions between %d and %d: it did not follow the ramp" %
          (len(between), start, end))
    say("position followed: %d -> %d in %d steps, actual %d (error %d, %d positions seen on the way)" %
        (start, end, args.steps, actual, actual - end, len(between)))

    node.state = "READY TO SWITCH ON"
    node.state = "SWITCH ON DISABLED"
    final_state = node.state
    rpdo1.stop()
    network.sync.stop()
    node.nmt.state = "PRE-OPERATIONAL"
    node.sdo[0x1017].raw = 0
    emcys = ["0x%04X" % e.code for e in node.emcy.log]
    figures.update(final_state=final_state, emcys=emcys)
    check(final_state == "SWITCH ON DISABLED", "ended in %s" % final_state)
    check(not emcys, "EMCY from the drive: %s" % " ".join(emcys))
    say("stopped: %s, pre-operational, heartbeat off, no EMCY" % final_state)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--can", default="vcan0", help="CAN interface (default vcan0)")
    ap.add_argument("--interface", default="socketcan", help="python-can interface (default socketcan)")
    ap.add_argument("--node", type=int, default=11, help="the drive's node id (default 11)")
    ap.add_argument("--eds", default="config/divebuddy-drive.eds", help="its data sheet")
    ap.add_argument("--sync-ms", type=int, default=10, help="SYNC period, ms (default 10)")
    ap.add_argument("--heartbeat-ms", type=int, default=100, help="the drive's heartbeat period (default 100)")
    ap.add_argument("--move", type=int, default=40960, help="ramp by this many counts (default 40960: 10 motor turns)")
    ap.add_argument("--steps", type=int, default=40, help="in this many SYNC periods (default 40)")
    ap.add_argument("--tolerance", type=int, default=1, help="allowed final error, counts (default 1)")
    ap.add_argument("--slow", type=float, default=1.0, help="scale canopen's timeouts (e.g. 10 under QEMU)")
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args(argv)
    if not 1 <= args.node <= 127 or not 1 <= args.sync_ms <= 255 or args.steps < 1 or args.slow <= 0:
        ap.error("--node 1..127, --sync-ms 1..255, --steps >= 1, --slow > 0")
    logging.basicConfig(level=logging.WARNING, format="master402: %(name)s: %(message)s")

    network = canopen.Network()
    network.connect(interface=args.interface, channel=args.can)
    figures = {"node": args.node, "canopen": canopen.__version__}
    rc = 0
    try:
        run(args, network, figures)
        say("ok: node %d brought up by canopen %s: OPERATION ENABLED, moved %d counts (error %d), stopped" %
            (args.node, canopen.__version__, args.move, figures["error"]))
    except (Failed, SdoError, NmtError, RuntimeError, ValueError) as e:
        say("FAIL: %s: %s" % (type(e).__name__, e))
        figures["failure"] = str(e)
        rc = 1
    finally:
        network.disconnect()  # stops what still runs (SYNC, RPDOs: python-can's periodic tasks)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(figures, f, indent=1, sort_keys=True)
    return rc


if __name__ == "__main__":
    sys.exit(main())
