#!/usr/bin/python3
"""An independent VMS-12-style coil controller: Modbus TCP with pymodbus (Debian 3.0.0rc1).

Written from the register map in docs/protocols/coil-controller-modbus.md alone, sharing
nothing with the C++ simulator, so
that the driver is proved against a second reading of the contract. The physics is minimal: a
setpoint is reached at once (the readback mirrors it and "settled" is set), currents and
voltages follow from fixed coil constants and resistances.

Usage: independent_server.py PORT [--protocol-version 0x0100]
Binds 127.0.0.1:PORT (0 = ephemeral), prints "ready PORT" once listening, exits 0 on SIGTERM.
"""

import argparse
import asyncio
import logging
import math
import signal
import struct
import sys
import time

try:
    from pymodbus.datastore import ModbusServerContext
    from pymodbus.interfaces import IModbusSlaveContext
    from pymodbus.pdu import ModbusExceptions
    from pymodbus.register_read_message import ReadWriteMultipleRegistersRequest
    from pymodbus.register_write_message import (
        MaskWriteRegisterRequest,
        WriteMultipleRegistersRequest,
        WriteSingleRegisterRequest,
    )
    from pymodbus.server.async_io import ModbusTcpServer
except ImportError as missing:
    # One line where the test shows it, instead of a traceback: pymodbus's server needs
    # pyserial and its asyncio support, which Debian only recommends.
    print(f"missing Python module ({missing}): install the Debian packages python3-pymodbus "
          "python3-serial python3-serial-asyncio (scripts/setup.sh does)", flush=True)
    sys.exit(2)

UNIT = 1
MODEL = "VMS-12"
SERIAL = "PYM-0001"

# Holding registers (spec "Holding registers").
HR_SETPOINT = 0  # float32 x3
HR_CONTROL = 6
HR_WATCHDOG_MS = 7
HR_HEARTBEAT = 8
HR_SLEW = 9
HR_SETTLE_TOL = 11
HR_FIELD_LIMIT = 13  # read-only to the host
HR_CURRENT_SETPOINT = 16  # float32 x3
HR_COIL_CONSTANT = 32  # float32 x3
HR_CURRENT_LIMIT = 38  # float32 x3
HOLDING_MAP = set(range(0, 15)) | set(range(16, 22)) | set(range(32, 44))

# Input registers (spec "Input registers").
IR_FIELD = 0
IR_CURRENT = 6
IR_VOLTAGE = 12
IR_STATUS = 18
IR_FAULTS = 19
IR_SERVER_HEARTBEAT = 20
IR_UPTIME = 21  # uint32
IR_PROTOCOL = 23
IR_MODEL = 24  # string16
IR_SERIAL = 32  # string16
INPUT_MAP = set(range(0, 40))

CONTROL_OUTPUT = 1 << 0
CONTROL_FAULT_RESET = 1 << 1
CONTROL_MODE_CURRENT = 1 << 2

STATUS_OUTPUT_ON = 1 << 0
STATUS_SETTLED = 1 << 1
STATUS_REMOTE = 1 << 3
STATUS_INTERLOCK_OK = 1 << 4
STATUS_ANY_FAULT = 1 << 5

FAULT_WATCHDOG = 1 << 5

FIELD_LIMIT_NT = 20000.0
COIL_CONSTANT_NT_PER_A = 25000.0  # per axis, a 1 m Helmholtz pair of a few dozen turns
CURRENT_LIMIT_A = 2.0
COIL_RESISTANCE_OHM = 3.5
CONTROL_CYCLE_S = 0.01


def float32_words(value):
    """IEEE-754 single, high word first (ABCD)."""
    (bits,) = struct.unpack(">I", struct.pack(">f", value))
    return [bits >> 16, bits & 0xFFFF]


def words_float32(high, low):
    return struct.unpack(">f", struct.pack(">HH", high, low))[0]


def uint32_words(value):
    return [(value >> 16) & 0xFFFF, value & 0xFFFF]


def string16_words(text):
    """Two ASCII characters per register, high byte first, NUL-padded to 16 bytes."""
    raw = text.encode("ascii").ljust(16, b"\0")
    return [raw[i] << 8 | raw[i + 1] for i in range(0, 16, 2)]


class CoilControllerContext(IModbusSlaveContext):
    """The register map as a pymodbus slave context: what is addressable, and what a write does."""

    def __init__(self, protocol_version):
        self.protocol_version = protocol_version
        self.started = time.monotonic()
        self.reset()

    def reset(self):
        self.holding = {a: 0 for a in HOLDING_MAP}
        self.inputs = {a: 0 for a in INPUT_MAP}
        self.coils = {0: True}
        self.discretes = {0: True, 1: True}  # door closed, e-stop released
        self.faults = 0
        self.heartbeat_seen = 0
        self.heartbeat_changed = time.monotonic()
        self._put_floats(self.holding, HR_SETTLE_TOL, [5.0])
        self._put_floats(self.holding, HR_FIELD_LIMIT, [FIELD_LIMIT_NT])
        self._put_floats(self.holding, HR_COIL_CONSTANT, [COIL_CONSTANT_NT_PER_A] * 3)
        self._put_floats(self.holding, HR_CURRENT_LIMIT, [CURRENT_LIMIT_A] * 3)
        self._put(self.inputs, IR_PROTOCOL, [self.protocol_version])
        self._put(self.inputs, IR_MODEL, string16_words(MODEL))
        self._put(self.inputs, IR_SERIAL, string16_words(SERIAL))
        self._update_inputs()

    # pymodbus datastore interface -----------------------------------------------------------

    def _table(self, fx):
        return {"h": self.holding, "i": self.inputs, "c": self.coils, "d": self.discretes}[
            self.decode(fx)
        ]

    def validate(self, fx, address, count=1):
        table = self._table(fx)
        return count >= 1 and all(a in table for a in range(address, address + count))

    def getValues(self, fx, address, count=1):
        table = self._table(fx)
        return [table[a] for a in range(address, address + count)]

    def setValues(self, fx, address, values):
        table = self._table(fx)
        if table is self.holding:
            self._write_holding(address, values)
        elif table is self.coils:
            for offset, value in enumerate(values):
                self.coils[address + offset] = bool(value)

    # Behaviour -------------------------------------------------------------------------------

    def check_holding_write(self, address, values):
        """The exception code a holding-register write earns, or None (spec "Exceptions")."""
        written = range(address, address + len(values))
        if any(a in written for a in (HR_FIELD_LIMIT, HR_FIELD_LIMIT + 1)):
            return ModbusExceptions.IllegalAddress  # read-only to the host
        after = dict(self.holding)
        for offset, value in enumerate(values):
            after[address + offset] = value
        limit = self._floats(self.holding, HR_FIELD_LIMIT, 1)[0]
        for value in self._floats(after, HR_SETPOINT, 3):
            if not math.isfinite(value) or abs(value) > limit:
                return ModbusExceptions.IllegalValue
        limits = self._floats(after, HR_CURRENT_LIMIT, 3)
        for value, current_limit in zip(self._floats(after, HR_CURRENT_SETPOINT, 3), limits):
            if not math.isfinite(value) or abs(value) > current_limit:
                return ModbusExceptions.IllegalValue
        if HR_CONTROL in written:
            control = after[HR_CONTROL]
            faults = 0 if control & CONTROL_FAULT_RESET else self.faults
            enabling = control & CONTROL_OUTPUT and not self.holding[HR_CONTROL] & CONTROL_OUTPUT
            if enabling and faults:
                return ModbusExceptions.SlaveFailure  # 04: output enable refused
        return None

    def _write_holding(self, address, values):
        for offset, value in enumerate(values):
            self.holding[address + offset] = value
        written = range(address, address + len(values))
        if HR_CONTROL in written and self.holding[HR_CONTROL] & CONTROL_FAULT_RESET:
            self.faults = 0
            self.holding[HR_CONTROL] &= ~CONTROL_FAULT_RESET  # self-clearing
        if HR_WATCHDOG_MS in written or HR_HEARTBEAT in written:
            self.heartbeat_seen = self.holding[HR_HEARTBEAT]
            self.heartbeat_changed = time.monotonic()
        self._update_inputs()

    def control_cycle(self):
        """Runs every CONTROL_CYCLE_S: liveness counters and the host watchdog."""
        self.inputs[IR_SERVER_HEARTBEAT] = (self.inputs[IR_SERVER_HEARTBEAT] + 1) & 0xFFFF
        self._put(self.inputs, IR_UPTIME, uint32_words(int(time.monotonic() - self.started)))
        timeout_ms = self.holding[HR_WATCHDOG_MS]
        silent_s = time.monotonic() - self.heartbeat_changed
        if timeout_ms and silent_s * 1000.0 > timeout_ms and not self.faults & FAULT_WATCHDOG:
            # Spec: ramp to zero, disable output, raise fault bit 5.
            self._put_floats(self.holding, HR_SETPOINT, [0.0] * 3)
            self._put_floats(self.holding, HR_CURRENT_SETPOINT, [0.0] * 3)
            self.holding[HR_CONTROL] &= ~CONTROL_OUTPUT
            self.faults |= FAULT_WATCHDOG
            self._update_inputs()

    def _update_inputs(self):
        output_on = bool(self.holding[HR_CONTROL] & CONTROL_OUTPUT)
        constants = self._floats(self.holding, HR_COIL_CONSTANT, 3)
        if self.holding[HR_CONTROL] & CONTROL_MODE_CURRENT:
            currents = self._floats(self.holding, HR_CURRENT_SETPOINT, 3)
            field = [i * k for i, k in zip(currents, constants)]
        else:
            field = self._floats(self.holding, HR_SETPOINT, 3)
            currents = [b / k if k else 0.0 for b, k in zip(field, constants)]
        if not output_on:
            currents = [0.0] * 3
        self._put_floats(self.inputs, IR_FIELD, field)
        self._put_floats(self.inputs, IR_CURRENT, currents)
        self._put_floats(self.inputs, IR_VOLTAGE, [i * COIL_RESISTANCE_OHM for i in currents])
        # Every setpoint is reached at once, so the readback is always settled.
        status = STATUS_REMOTE | STATUS_INTERLOCK_OK | STATUS_SETTLED
        status |= STATUS_OUTPUT_ON if output_on else 0
        status |= STATUS_ANY_FAULT if self.faults else 0
        self.inputs[IR_STATUS] = status
        self.inputs[IR_FAULTS] = self.faults

    @staticmethod
    def _put(table, address, words):
        for offset, word in enumerate(words):
            table[address + offset] = word

    @staticmethod
    def _put_floats(table, address, values):
        for i, value in enumerate(values):
            CoilControllerContext._put(table, address + 2 * i, float32_words(value))

    @staticmethod
    def _floats(table, address, count):
        return [
            words_float32(table[address + 2 * i], table[address + 2 * i + 1]) for i in range(count)
        ]


class CheckedWriteSingleRegister(WriteSingleRegisterRequest):
    """FC06 with the spec's value checks before the write."""

    def execute(self, context):
        if context.validate(self.function_code, self.address, 1):
            code = context.check_holding_write(self.address, [self.value])
            if code is not None:
                return self.doException(code)
        return super().execute(context)


class CheckedWriteMultipleRegisters(WriteMultipleRegistersRequest):
    """FC16 with the spec's value checks: a refused write changes nothing."""

    def execute(self, context):
        if context.validate(self.function_code, self.address, self.count):
            code = context.check_holding_write(self.address, list(self.values))
            if code is not None:
                return self.doException(code)
        return super().execute(context)


class UnsupportedMaskWrite(MaskWriteRegisterRequest):
    """FC22 is not in the spec's function list."""

    def execute(self, context):
        return self.doException(ModbusExceptions.IllegalFunction)


class UnsupportedReadWrite(ReadWriteMultipleRegistersRequest):
    """FC23 is not in the spec's function list."""

    def execute(self, context):
        return self.doException(ModbusExceptions.IllegalFunction)


async def serve(port, protocol_version):
    context = CoilControllerContext(protocol_version)
    server = ModbusTcpServer(
        ModbusServerContext(slaves={UNIT: context}, single=False),
        address=("127.0.0.1", port),
        allow_reuse_address=True,
    )
    for request in (
        CheckedWriteSingleRegister,
        CheckedWriteMultipleRegisters,
        UnsupportedMaskWrite,
        UnsupportedReadWrite,
    ):
        server.decoder.register(request)

    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    loop.add_signal_handler(signal.SIGTERM, stop.set)
    loop.add_signal_handler(signal.SIGINT, stop.set)

    serving = asyncio.create_task(server.serve_forever())
    await asyncio.wait({server.serving, serving}, return_when=asyncio.FIRST_COMPLETED)
    if not server.serving.done():
        serving.result()  # raises why serve_forever ended early (e.g. the port is taken)
        return 1
    print(f"ready {server.server.sockets[0].getsockname()[1]}", flush=True)

    while not stop.is_set():
        context.control_cycle()
        try:
            await asyncio.wait_for(stop.wait(), CONTROL_CYCLE_S)
        except asyncio.TimeoutError:
            pass

    await server.server_close()
    serving.cancel()
    try:
        await serving
    except asyncio.CancelledError:
        pass
    return 0


class RoutineNoise(logging.Filter):
    """pymodbus 3.0 logs every client disconnect and every exception reply at ERROR level."""

    def filter(self, record):
        message = record.getMessage()
        return "has been canceled" not in message and not message.startswith("Exception Response")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("port", type=int, help="TCP port on 127.0.0.1; 0 picks a free one")
    parser.add_argument(
        "--protocol-version",
        type=lambda text: int(text, 0),
        default=0x0100,
        help="IR 23 value, major*256 + minor (default 0x0100)",
    )
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING, stream=sys.stderr)
    for handler in logging.getLogger().handlers:
        handler.addFilter(RoutineNoise())
    return asyncio.run(serve(args.port, args.protocol_version))


if __name__ == "__main__":
    sys.exit(main())
