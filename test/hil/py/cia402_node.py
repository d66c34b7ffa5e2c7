# SPDX-License-Identifier: Apache-2.0
"""A CiA 402 servo drive written with the Python ``canopen`` package, for the HIL interop test.

test/hil/canopen_interop.sh has divebuddy's own CANopen master (``divebuddy-drives``,
hal/linux/canopen_master.c) bring this node up: a drive that nobody here wrote the stack of.  It
is a ``canopen.LocalNode`` on the object dictionary of config/divebuddy-drive.eds (the data sheet
of our C++ emulator, sim/cia402_drive.cpp), so a master that drives one drives the other.  What it
does on top of canopen's SDO server and heartbeat producer:

- NMT as CiA 301 has it: boot-up at power-on, after reset node and reset communication (which
  also restore the objects they cover); SDO off while stopped, PDOs only while operational.
  canopen's own NMT slave only notes the new state, so its command handler is replaced.
- PDOs as the master configures them by SDO, with the checks of CiA 301 (a mapping changes only
  while its PDO is off, whole objects that the EDS says are mappable, at most 64 bits; a COB-ID
  changes only while off); the maps are read back from the object dictionary with canopen's
  ``pdo.read()`` when the node starts.  RPDOs of type 0..240 apply at the next SYNC, 254/255 on
  receipt; TPDOs of type 1..240 go out on every n-th SYNC, 254/255 when their data changed.
- The CiA 402 state machine on controlword writes (by SDO or RPDO), fault reset on the rising
  edge of bit 7, quick stop; cyclic synchronous position as an ideal follower: at each SYNC the
  position actual value becomes the target.

At the end (``--for`` elapsed, SIGTERM or SIGINT) it prints one ``cia402_node: summary`` line and
writes ``--json``: the states it went through, what the master configured, the counters.

Run: ``build/venv-canopen/bin/python test/hil/py/cia402_node.py --can vcan0 --node 11``.
"""

import argparse
import json
import logging
import signal
import sys
import threading
import time

import canopen
from canopen.sdo import SdoAbortedError

ABORT_NO_MAP = 0x06040041
ABORT_MAP_LENGTH = 0x06040042
ABORT_RANGE = 0x06090030
ABORT_STATE = 0x08000022
EMCY_PDO_LENGTH = 0x8210
EMCY_PDO_LENGTH_EXCEEDED = 0x8220

NMT_STOPPED, NMT_OPERATIONAL, NMT_PREOPERATIONAL = 0x04, 0x05, 0x7F
QUICK_STOP_RAMP_S = 0.010  # tunable: how long the emulated quick stop ramp takes

# CiA 402 states and their statuswords as sim/cia402_drive.cpp sends them: bit 9 (remote) always,
# bit 12 (following the target, CSP) in Operation Enabled.
STATUSWORD = {
    "NOT READY TO SWITCH ON": 0x0000,
    "SWITCH ON DISABLED": 0x0240,
    "READY TO SWITCH ON": 0x0231,
    "SWITCHED ON": 0x0233,
    "OPERATION ENABLED": 0x1237,
    "QUICK STOP ACTIVE": 0x0217,
    "FAULT REACTION ACTIVE": 0x020F,
    "FAULT": 0x0208,
}


class ErrorCount(logging.Handler):
    """Counts the errors logged: canopen logs an exception in a receive callback and goes on."""

    def __init__(self):
        super().__init__(logging.ERROR)
        self.count = 0

    def emit(self, record):
        self.count += 1


class Cia402Node:
    """One emulated drive on a ``canopen.Network``; every callback runs in its receive thread."""

    def __init__(self, network, node_id, eds_path):
        self.network = network
        self.id = node_id
        self.node = canopen.LocalNode(node_id, eds_path)
        self.od = self.node.object_dictionary
        network.add_node(self.node)
        # canopen's NmtSlave would only change its state variable on a reset (no boot-up, no
        # restored objects, then a heartbeat of 0x00 that reads as a boot-up): ours instead.
        network.unsubscribe(0, self.node.nmt.on_command)
        network.subscribe(0, self._on_nmt)
        network.subscribe(0x080, self._on_sync)
        self.node.add_write_callback(self._on_write)
        for pdo in self.node.rpdo.map.values():
            pdo.add_callback(self._on_rpdo)
        self.nmt = 0
        self.state = "NOT READY TO SWITCH ON"
        self.state_since = time.monotonic()
        self.last_cw = 0
        self.pending = {}  # RPDO map -> its data, for the next SYNC
        self.sync_count = {}  # TPDO map -> SYNCs since it went out
        self.last_sent = {}  # TPDO map -> the data it sent last (event-driven ones)
        self.subscribed = []  # (cob id, callback) of the PDOs canopen subscribed for us
        self.sdo_on = True
        self.history = []  # the CiA 402 states in order
        self.counters = dict(bootups=0, syncs=0, rpdos=0, tpdos=0, emcys=0, writes=0,
                             nmt_commands=0, rpdo_bad_length=0)
        self.configured = {}  # what the master had set when the node last started

    # ---- the object dictionary -------------------------------------------------------------
    def _entry(self, index, sub=0):
        obj = self.od[index]
        return obj if isinstance(obj, canopen.objectdictionary.ODVariable) else obj[sub]

    def get(self, index, sub=0):
        return self._entry(index, sub).decode_raw(self.node.get_data(index, sub))

    def put(self, index, sub, value):
        """Set an object from inside the drive (no SDO checks, no write callbacks)."""
        self.node.data_store.setdefault(index, {})[sub] = self._entry(index, sub).encode_raw(value)

    def _restore(self, low, high):
        for index in [i for i in self.node.data_store if low <= i <= high]:
            del self.node.data_store[index]  # back to the EDS's DefaultValue

    # ---- NMT -------------------------------------------------------------------------------
    def power_on(self):
        self._reset(node=True)

    def _reset(self, node):
        nmt = self.node.nmt
        nmt.stop_heartbeat()
        self._unsubscribe_pdos()
        self._restore(0x1000, 0x1FFF)  # reset communication: the communication profile area
        if node:
            self._restore(0x2000, 0x9FFF)
            self.last_cw = 0
            self._go("NOT READY TO SWITCH ON")
        self.pending.clear()
        nmt.send_command(0x81 if node else 0x82)  # canopen: state 0 and the boot-up message
        self.counters["bootups"] += 1
        self.nmt = NMT_PREOPERATIONAL
        nmt.send_command(0x80)  # pre-operational; starts the heartbeat 0x1017 asks for
        self._step_state()  # the self-test passes at once: Switch on disabled

    def _on_nmt(self, can_id, data, timestamp):
        if len(data) != 2 or data[1] not in (0, self.id):
            return
        self.counters["nmt_commands"] += 1
        cmd = data[0]
        if cmd == 0x81 or cmd == 0x82:
            self._reset(node=cmd == 0x81)
        elif cmd == 0x01:
            if self.nmt != NMT_OPERATIONAL:
                self._start_pdos()
            self.nmt = NMT_OPERATIONAL
            self.node.nmt.send_command(cmd)
            self._send_event_tpdos()
        elif cmd in (0x02, 0x80):
            if cmd == 0x02:
                self._unsubscribe_pdos()  # stopped: only NMT (and the heartbeat) go on
            # (pre-operational: the PDOs stay subscribed and are ignored until the next start)
            self.nmt = NMT_STOPPED if cmd == 0x02 else NMT_PREOPERATIONAL
            self.node.nmt.send_command(cmd)
        self._sdo_server(self.nmt != NMT_STOPPED)

    def _sdo_server(self, on):
        """CiA 301: no SDO while stopped; canopen's SdoServer would answer in any state."""
        if on != self.sdo_on:
            sdo = self.node.sdo
            (self.network.subscribe if on else self.network.unsubscribe)(sdo.rx_cobid, sdo.on_request)
            self.sdo_on = on

    # ---- PDOs ------------------------------------------------------------------------------
    def _unsubscribe_pdos(self):
        for cob, callback in self.subscribed:
            try:
                self.network.unsubscribe(cob, callback)
            except (KeyError, ValueError):
                pass
        self.subscribed = []

    def _start_pdos(self):
        """Entering Operational: the maps as the master wrote them, by canopen's pdo.read()."""
        self._unsubscribe_pdos()
        # A LocalNode's read() asks its own dictionary; it subscribes each enabled PDO's COB-ID.
        self.node.rpdo.read()
        self.node.tpdo.read()
        for pdo in list(self.node.rpdo.map.values()) + list(self.node.tpdo.map.values()):
            if pdo.enabled:
                self.subscribed.append((pdo.cob_id, pdo.on_message))
        self.pending.clear()
        self.sync_count = {pdo: 0 for pdo in self.node.tpdo.map.values()}
        self.last_sent = {}
        self.configured = {
            "heartbeat_ms": self.get(0x1017),
            "mode": self.get(0x6060),
            "rpdo": [self._describe(p) for p in self.node.rpdo.map.values()],
            "tpdo": [self._describe(p) for p in self.node.tpdo.map.values()],
        }

    @staticmethod
    def _describe(pdo):
        return {"cob_id": pdo.cob_id, "enabled": pdo.enabled, "type": pdo.trans_type,
                "map": ["%04X%02X%02X" % (v.index, v.subindex, v.length) for v in pdo.map]}

    def _on_rpdo(self, pdo):
        if self.nmt != NMT_OPERATIONAL:
            return
        need = pdo.length // 8
        if len(pdo.data) != need:
            self.counters["rpdo_bad_length"] += 1
            self._emcy(EMCY_PDO_LENGTH if len(pdo.data) < need else EMCY_PDO_LENGTH_EXCEEDED)
            return
        if pdo.trans_type is not None and pdo.trans_type <= 240:
            self.pending[pdo] = bytes(pdo.data)
        else:
            self._apply_rpdo(pdo, bytes(pdo.data))
            self._send_event_tpdos()

    def _apply_rpdo(self, pdo, data):
        offset = 0
        for var in pdo.map:
            n = var.length // 8
            try:
                # set_data: the same path as an SDO write, so the controlword's callback runs
                self.node.set_data(var.index, var.subindex, data[offset:offset + n])
            except SdoAbortedError:
                pass  # a value the object refuses: it keeps the old one
            offset += n
        self.counters["rpdos"] += 1

    def _tpdo_data(self, pdo):
        for var in pdo.map:
            var.set_data(self.node.get_data(var.index, var.subindex))
        return bytes(pdo.data)

    def _send_tpdo(self, pdo):
        data = self._tpdo_data(pdo)
        pdo.transmit()
        self.last_sent[pdo] = data
        self.counters["tpdos"] += 1

    def _send_event_tpdos(self):
        if self.nmt != NMT_OPERATIONAL:
            return
        for pdo in self.node.tpdo.map.values():
            if pdo.enabled and pdo.trans_type is not None and pdo.trans_type >= 254:
                if self.last_sent.get(pdo) != self._tpdo_data(pdo):
                    self._send_tpdo(pdo)

    def _on_sync(self, can_id, data, timestamp):
        if self.nmt != NMT_OPERATIONAL or len(data) > 1:
            return
        self.counters["syncs"] += 1
        for pdo, pdata in list(self.pending.items()):
            self._apply_rpdo(pdo, pdata)
        self.pending.clear()
        self._step_state()
        self._follow()
        for pdo in self.node.tpdo.map.values():
            t = pdo.trans_type
            if not pdo.enabled or t is None or t == 0 or t > 240:
                continue
            self.sync_count[pdo] = self.sync_count.get(pdo, 0) + 1
            if self.sync_count[pdo] >= t:
                self.sync_count[pdo] = 0
                self._send_tpdo(pdo)
        self._send_event_tpdos()

    def _emcy(self, code):
        register = 0x01 if code else 0x00
        self.put(0x1001, 0, register)
        self.node.emcy.send(code, register)
        self.counters["emcys"] += 1

    # ---- SDO writes: CiA 301's checks, then the drive's reaction ----------------------------
    def _pdo_on(self, comm_index):
        return not (self.get(comm_index, 1) & 0x80000000)

    def _on_write(self, index, subindex, od, data, **_):
        self.counters["writes"] += 1  # by SDO or RPDO
        value = od.decode_raw(data)
        rmap, tmap = 0x1600 <= index <= 0x17FF, 0x1A00 <= index <= 0x1BFF
        if rmap or tmap:
            if self._pdo_on(index - 0x200):
                raise SdoAbortedError(ABORT_STATE)  # map only while the PDO is off
            if subindex == 0:
                if value > 8:
                    raise SdoAbortedError(ABORT_RANGE)
                if sum(self.get(index, s) & 0xFF for s in range(1, value + 1)) > 64:
                    raise SdoAbortedError(ABORT_MAP_LENGTH)
            else:
                if self.get(index, 0) != 0:
                    raise SdoAbortedError(ABORT_STATE)  # entries only while the count is 0
                target_index, target_sub, bits = value >> 16, (value >> 8) & 0xFF, value & 0xFF
                try:
                    target = self._entry(target_index, target_sub)
                except KeyError:
                    raise SdoAbortedError(ABORT_NO_MAP) from None
                if not target.pdo_mappable or bits != len(target) or (rmap and not target.writable):
                    raise SdoAbortedError(ABORT_NO_MAP)
        elif (0x1400 <= index <= 0x15FF or 0x1800 <= index <= 0x19FF) and subindex == 1:
            if value & 0x20000000:
                raise SdoAbortedError(ABORT_RANGE)  # no 29-bit PDOs
            old = self.get(index, 1)
            if not (old & 0x80000000) and not (value & 0x80000000) and (value & 0x7FF) != (old & 0x7FF):
                raise SdoAbortedError(ABORT_RANGE)  # change the id only while the PDO is off
        elif index == 0x6060:
            if value != 8:
                raise SdoAbortedError(ABORT_RANGE)  # cyclic synchronous position only
            self.put(0x6061, 0, value)
        elif index == 0x605A and not 0 <= value <= 8:
            raise SdoAbortedError(ABORT_RANGE)
        elif index == 0x6040:
            self._controlword(value)
            self._send_event_tpdos()  # the statusword changed (it is stored already)

    # ---- CiA 402 ---------------------------------------------------------------------------
    def _go(self, state):
        if state == self.state:
            return
        if state in ("OPERATION ENABLED", "QUICK STOP ACTIVE"):
            self.put(0x607A, 0, self.get(0x6064))  # no jump on enable
        self.state = state
        self.state_since = time.monotonic()
        self.history.append(state)
        self.put(0x6041, 0, STATUSWORD[state])
        print("cia402_node: node %d: %s" % (self.id, state), flush=True)

    def _controlword(self, cw):
        reset_edge = bool(cw & 0x80) and not (self.last_cw & 0x80)
        self.last_cw = cw
        shutdown = cw & 0x87 == 0x06
        switch_on = cw & 0x8F == 0x07
        enable_op = cw & 0x8F == 0x0F
        disable_voltage = cw & 0x82 == 0x00
        quick_stop = cw & 0x86 == 0x02
        s = self.state
        if s == "FAULT":
            if reset_edge:
                self.put(0x603F, 0, 0)
                self._emcy(0x0000)  # error reset
                self._go("SWITCH ON DISABLED")
        elif s == "SWITCH ON DISABLED":
            if shutdown:
                self._go("READY TO SWITCH ON")
        elif s == "READY TO SWITCH ON":
            if switch_on:
                self._go("SWITCHED ON")
            elif enable_op:
                self._go("OPERATION ENABLED")  # transitions 3 and 4 at once
            elif disable_voltage or quick_stop:
                self._go("SWITCH ON DISABLED")
        elif s == "SWITCHED ON":
            if enable_op:
                self._go("OPERATION ENABLED")
            elif shutdown:
                self._go("READY TO SWITCH ON")
            elif disable_voltage or quick_stop:
                self._go("SWITCH ON DISABLED")
        elif s == "OPERATION ENABLED":
            if switch_on:
                self._go("SWITCHED ON")
            elif shutdown:
                self._go("READY TO SWITCH ON")
            elif disable_voltage:
                self._go("SWITCH ON DISABLED")
            elif quick_stop:
                self._go("QUICK STOP ACTIVE")
        elif s == "QUICK STOP ACTIVE":
            option = self.get(0x605A)
            if disable_voltage:
                self._go("SWITCH ON DISABLED")
            elif enable_op and 5 <= option <= 8:
                self._go("OPERATION ENABLED")

    def _step_state(self):
        """The transitions a drive makes on its own."""
        if self.state == "NOT READY TO SWITCH ON":
            self._go("SWITCH ON DISABLED")
        elif self.state == "FAULT REACTION ACTIVE":
            self._go("FAULT")
        elif self.state == "QUICK STOP ACTIVE" and time.monotonic() - self.state_since >= QUICK_STOP_RAMP_S:
            if 1 <= self.get(0x605A) <= 4:
                self._go("SWITCH ON DISABLED")

    def _follow(self):
        """CSP, ideal: the leg is where it was told at this SYNC (in a quick stop it holds where
        the stop began), moving as fast as the velocity offset says."""
        on = self.state in ("OPERATION ENABLED", "QUICK STOP ACTIVE")
        if self.state == "OPERATION ENABLED":
            self.put(0x6064, 0, self.get(0x607A))
        self.put(0x606C, 0, self.get(0x60B1) if on else 0)

    # ---- the report ------------------------------------------------------------------------
    def summary(self):
        return {
            "node": self.id,
            "nmt": {NMT_STOPPED: "stopped", NMT_OPERATIONAL: "operational",
                    NMT_PREOPERATIONAL: "pre-operational"}.get(self.nmt, "initialising"),
            "state": self.state,
            "states": self.history,
            "position": self.get(0x6064),
            "mode_display": self.get(0x6061),
            "configured": self.configured,
            "counters": self.counters,
        }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--can", default="vcan0", help="CAN interface (default vcan0)")
    ap.add_argument("--interface", default="socketcan", help="python-can interface (default socketcan)")
    ap.add_argument("--node", type=int, default=11, help="node id (default 11)")
    ap.add_argument("--eds", default="config/divebuddy-drive.eds", help="the object dictionary")
    ap.add_argument("--for", dest="seconds", type=float, default=0, help="run this long (0: until a signal)")
    ap.add_argument("--json", help="write the summary here too")
    args = ap.parse_args(argv)
    if not 1 <= args.node <= 127:
        ap.error("--node: 1..127")
    logging.basicConfig(level=logging.WARNING, format="cia402_node: %(name)s: %(message)s")
    errors = ErrorCount()
    logging.getLogger().addHandler(errors)

    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    network = canopen.Network()
    network.connect(interface=args.interface, channel=args.can)
    drive = Cia402Node(network, args.node, args.eds)
    drive.power_on()
    print("cia402_node: node %d on %s (canopen %s), pre-operational" % (args.node, args.can, canopen.__version__),
          flush=True)
    stop.wait(args.seconds if args.seconds > 0 else None)
    network.check()  # an exception in the receive thread fails the run
    s = drive.summary()
    network.disconnect()
    c = s["counters"]
    print("cia402_node: summary: node %d %s, %s; states %s; syncs %d, rpdos %d, tpdos %d, emcys %d, bad rpdos %d; "
          "configured %s" % (s["node"], s["nmt"], s["state"], ">".join(x.replace(" ", "_") for x in s["states"]),
                             c["syncs"], c["rpdos"], c["tpdos"], c["emcys"], c["rpdo_bad_length"],
                             json.dumps(s["configured"], sort_keys=True)), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(s, f, indent=1, sort_keys=True)
    if errors.count:
        print("cia402_node: FAIL: %d errors logged (above)" % errors.count, flush=True)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
