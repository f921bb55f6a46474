"""Frame codec for the hand exoskeleton, built from `exoskeleton.dbc` (the single source of truth).

Frame ids, signal layout, scaling, the force limit (the command signals' maximum), the
heartbeat period (GenMsgCycleTime) and the state/fault enumerations all come from the DBC.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import can
import cantools
import numpy as np

from common.force import FINGERTIPS

DBC_PATH = Path(__file__).with_name("exoskeleton.dbc")

_FORCE_CMD = "EXO_FORCE_CMD"
_STATUS = "EXO_STATUS"
_FAULT = "EXO_FAULT"
_CONTROL = "EXO_CONTROL"


class CodecError(ValueError):
    """A frame that cannot be encoded or decoded as the DBC defines it."""


def _enum_from_choices(name: str, message: cantools.database.Message, signal: str) -> type:
    choices = message.get_signal_by_name(signal).choices or {}
    return enum.IntEnum(name, {str(label): int(value) for value, label in choices.items()})


_DB = cantools.database.load_file(str(DBC_PATH))
#: Device state reported in EXO_STATUS.Exo_State (BOOT, READY, ACTIVE, FAULT).
ExoState = _enum_from_choices("ExoState", _DB.get_message_by_name(_STATUS), "Exo_State")
#: Fault code reported in EXO_FAULT.Fault_Code.
FaultCode = _enum_from_choices("FaultCode", _DB.get_message_by_name(_FAULT), "Fault_Code")
#: Request in EXO_CONTROL.Control_Request (NONE, CLEAR_FAULT).
ControlRequest = _enum_from_choices(
    "ControlRequest", _DB.get_message_by_name(_CONTROL), "Control_Request"
)


class ForceCommand(NamedTuple):
    """Decoded EXO_FORCE_CMD: set-points [N] for the 5 tips and the rolling counter."""

    force_n: np.ndarray
    counter: int


class DeviceStatus(NamedTuple):
    """Decoded EXO_STATUS heartbeat."""

    state: int
    counter: int
    cmd_timeout: bool
    force_meas_n: np.ndarray
    temperature_c: float


class DeviceFault(NamedTuple):
    """Decoded EXO_FAULT."""

    code: int
    finger: int
    counter: int


class Control(NamedTuple):
    """Decoded EXO_CONTROL."""

    request: int


Frame = ForceCommand | DeviceStatus | DeviceFault | Control


@dataclass(frozen=True)
class FrameIds:
    """CAN arbitration ids of the exoskeleton frames (from the DBC)."""

    force_cmd: int
    status: int
    fault: int
    control: int


_Layout = list[tuple[str, int, float, float, float]]


def _linear_layout(message: cantools.database.Message, names: list[str]) -> _Layout | None:
    """(name, shift, scale, min, max) per signal when every signal is a plain little-endian
    unsigned field with offset 0 (then packing is a few shifts); None otherwise."""
    layout: _Layout = []
    for name in names:
        sig = message.get_signal_by_name(name)
        if (sig.byte_order != "little_endian" or sig.is_signed or sig.is_float
                or sig.offset != 0 or sig.minimum is None or sig.maximum is None):
            return None
        if sig.maximum / sig.scale >= (1 << sig.length) or sig.minimum < 0:
            return None
        layout.append((name, sig.start, float(sig.scale), float(sig.minimum),
                       float(sig.maximum)))
    return layout


class ExoCodec:
    """Encode/decode the exoskeleton's CAN frames as `exoskeleton.dbc` defines them."""

    def __init__(self, dbc_path: Path | str = DBC_PATH) -> None:
        db = _DB if Path(dbc_path) == DBC_PATH else cantools.database.load_file(str(dbc_path))
        self._cmd = db.get_message_by_name(_FORCE_CMD)
        self._status = db.get_message_by_name(_STATUS)
        self._fault = db.get_message_by_name(_FAULT)
        self._control = db.get_message_by_name(_CONTROL)
        self.ids = FrameIds(
            self._cmd.frame_id, self._status.frame_id, self._fault.frame_id, self._control.frame_id
        )
        tips = [t.capitalize() for t in FINGERTIPS]
        self._cmd_names = [f"{t}_Force_Cmd" for t in tips]
        self._meas_names = [f"{t}_Force_Meas" for t in tips]
        cmd_signals = [self._cmd.get_signal_by_name(n) for n in self._cmd_names]
        #: Largest force the command frame can carry [N]: the exoskeleton's limit.
        self.force_limit_n = float(min(s.maximum for s in cmd_signals))
        #: Quantum of a force command [N].
        self.force_resolution_n = float(cmd_signals[0].scale)
        #: Nominal heartbeat period [s] (EXO_STATUS GenMsgCycleTime).
        self.heartbeat_period_s = (self._status.cycle_time or 10) / 1000.0
        #: Keep-alive period of force commands [s] (EXO_FORCE_CMD GenMsgCycleTime).
        self.command_period_s = (self._cmd.cycle_time or 10) / 1000.0
        self._counter_modulo = 1 << self._cmd.get_signal_by_name("Cmd_Counter").length
        self._cmd_dict: dict[str, float | int] = dict.fromkeys(self._cmd_names, 0.0)
        self._cmd_layout = _linear_layout(self._cmd, [*self._cmd_names, "Cmd_Counter"])
        self._decoders = {
            self.ids.force_cmd: self._decode_force_command,
            self.ids.status: self._decode_status,
            self.ids.fault: self._decode_fault,
            self.ids.control: self._decode_control,
        }

    @property
    def counter_modulo(self) -> int:
        """Rolling counters wrap at this value."""
        return self._counter_modulo

    # --- encode -------------------------------------------------------------------------

    def encode_force_command(self, force_n: np.ndarray, counter: int) -> can.Message:
        """EXO_FORCE_CMD for 5 set-points [N] in [0, force_limit_n].

        Raises:
            CodecError: a value outside the frame's range; clamp with the driver's limiter first.
        """
        values = [*np.asarray(force_n, dtype=float).tolist(), counter % self._counter_modulo]
        if self._cmd_layout is None:  # a DBC layout the fast path does not cover
            d = self._cmd_dict
            d.update(zip([*self._cmd_names, "Cmd_Counter"], values, strict=True))
            return self._frame(self._cmd, d)
        if len(values) != len(self._cmd_layout):
            raise CodecError(f"EXO_FORCE_CMD needs {len(self._cmd_names)} forces")
        word = 0
        for (name, shift, scale, lo, hi), value in zip(self._cmd_layout, values, strict=True):
            if not lo <= value <= hi:  # also catches NaN
                raise CodecError(f"cannot encode EXO_FORCE_CMD: {name} = {value} outside "
                                 f"[{lo}, {hi}] (the DBC's range)")
            word |= round(value / scale) << shift  # round() as cantools does
        return can.Message(arbitration_id=self._cmd.frame_id,
                           data=word.to_bytes(self._cmd.length, "little"),
                           is_extended_id=False, is_fd=False)

    def encode_status(
        self,
        state: int,
        counter: int,
        force_meas_n: np.ndarray,
        temperature_c: float = 30.0,
        cmd_timeout: bool = False,
    ) -> can.Message:
        """EXO_STATUS heartbeat (sent by the device)."""
        meas_max_n = self._status.get_signal_by_name(self._meas_names[0]).maximum
        meas = np.clip(force_meas_n, 0.0, meas_max_n)
        d: dict[str, float | int] = {
            "Exo_State": int(state),
            "Status_Counter": counter % self._counter_modulo,
            "Cmd_Timeout": int(bool(cmd_timeout)),
            "Temperature": float(np.clip(temperature_c, 0.0, 126.0)),
        }
        for name, value in zip(self._meas_names, meas, strict=True):
            d[name] = float(value)
        return self._frame(self._status, d)

    def encode_fault(self, code: int, finger: int = 7, counter: int = 0) -> can.Message:
        """EXO_FAULT (sent by the device); finger 7 = ALL."""
        d = {"Fault_Code": int(code), "Fault_Finger": int(finger), "Fault_Counter": counter % 16}
        return self._frame(self._fault, d)

    def encode_control(self, request: int) -> can.Message:
        """EXO_CONTROL (sent by the driver)."""
        return self._frame(self._control, {"Control_Request": int(request)})

    def _frame(self, message: cantools.database.Message, data: dict) -> can.Message:
        try:
            payload = message.encode(data, strict=True)
        except (cantools.database.EncodeError, KeyError, ValueError) as exc:
            raise CodecError(f"cannot encode {message.name}: {exc}") from exc
        return can.Message(
            arbitration_id=message.frame_id, data=payload, is_extended_id=False, is_fd=False
        )

    # --- decode -------------------------------------------------------------------------

    def decode(self, msg: can.Message) -> Frame | None:
        """Decode any exoskeleton frame; None for ids the DBC does not define.

        Raises:
            CodecError: a known id whose payload does not match the DBC.
        """
        if msg.is_error_frame or msg.is_remote_frame:
            return None
        decoder = self._decoders.get(msg.arbitration_id)
        return None if decoder is None else decoder(msg)

    def _signals(self, message: cantools.database.Message, msg: can.Message) -> dict:
        try:
            return message.decode(bytes(msg.data), decode_choices=False, scaling=True)
        except Exception as exc:  # cantools raises several types for short/garbled payloads
            raw = bytes(msg.data).hex()
            raise CodecError(f"cannot decode {message.name} from {raw}: {exc}") from exc

    def _decode_force_command(self, msg: can.Message) -> ForceCommand:
        s = self._signals(self._cmd, msg)
        force = np.array([s[n] for n in self._cmd_names], dtype=float)
        return ForceCommand(force, int(s["Cmd_Counter"]))

    def _decode_status(self, msg: can.Message) -> DeviceStatus:
        s = self._signals(self._status, msg)
        meas = np.array([s[n] for n in self._meas_names], dtype=float)
        return DeviceStatus(
            int(s["Exo_State"]),
            int(s["Status_Counter"]),
            bool(s["Cmd_Timeout"]),
            meas,
            float(s["Temperature"]),
        )

    def _decode_fault(self, msg: can.Message) -> DeviceFault:
        s = self._signals(self._fault, msg)
        return DeviceFault(int(s["Fault_Code"]), int(s["Fault_Finger"]), int(s["Fault_Counter"]))

    def _decode_control(self, msg: can.Message) -> Control:
        s = self._signals(self._control, msg)
        return Control(int(s["Control_Request"]))
