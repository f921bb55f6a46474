"""Exoskeleton CAN codec: everything comes from the DBC, values round-trip at DBC resolution."""

import cantools
import numpy as np
import pytest

from common.can.exoskeleton import (
    DBC_PATH,
    CodecError,
    Control,
    ControlRequest,
    DeviceFault,
    DeviceStatus,
    ExoCodec,
    ExoState,
    FaultCode,
    ForceCommand,
)

CODEC = ExoCodec()
DB = cantools.database.load_file(str(DBC_PATH))


def test_limits_and_periods_come_from_dbc():
    cmd = DB.get_message_by_name("EXO_FORCE_CMD")
    assert CODEC.force_limit_n == cmd.get_signal_by_name("Thumb_Force_Cmd").maximum == 6.5
    assert CODEC.force_resolution_n == pytest.approx(0.002)
    assert CODEC.heartbeat_period_s == DB.get_message_by_name("EXO_STATUS").cycle_time / 1000
    assert CODEC.ids.force_cmd == cmd.frame_id


def test_enums_come_from_dbc_choices():
    choices = DB.get_message_by_name("EXO_STATUS").get_signal_by_name("Exo_State").choices
    assert {m.name: m.value for m in ExoState} == {str(v): k for k, v in choices.items()}
    assert FaultCode.OVERCURRENT.value == 1


def test_force_command_round_trip_through_plain_cantools():
    force = np.array([0.0, 0.786, 1.264, 6.5, 0.003])
    msg = CODEC.encode_force_command(force, counter=17)
    assert msg.arbitration_id == 256 and len(msg.data) == 8 and not msg.is_extended_id
    decoded = DB.decode_message(msg.arbitration_id, msg.data)
    got = [decoded[f"{t}_Force_Cmd"] for t in ("Thumb", "Index", "Middle", "Ring", "Little")]
    np.testing.assert_allclose(got, force, atol=0.001 + 1e-9)  # half a 0.002 N quantum
    assert decoded["Cmd_Counter"] == 17 % 16
    frame = CODEC.decode(msg)
    assert isinstance(frame, ForceCommand)
    np.testing.assert_allclose(frame.force_n, got)


def test_force_above_limit_cannot_be_encoded():
    with pytest.raises(CodecError, match="6.5"):
        CODEC.encode_force_command(np.array([6.6, 0, 0, 0, 0]), 0)
    with pytest.raises(CodecError):
        CODEC.encode_force_command(np.array([-0.1, 0, 0, 0, 0]), 0)


def test_status_and_fault_and_control_round_trip():
    meas = np.array([0.5, 1.0, 2.0, 0.0, 6.5])
    status = CODEC.decode(CODEC.encode_status(ExoState.ACTIVE, 3, meas, 40.0, cmd_timeout=True))
    assert isinstance(status, DeviceStatus)
    assert status.state == ExoState.ACTIVE and status.counter == 3 and status.cmd_timeout
    np.testing.assert_allclose(status.force_meas_n, meas, atol=0.005)
    assert status.temperature_c == 40.0
    fault = CODEC.decode(CODEC.encode_fault(FaultCode.OVERTEMPERATURE, finger=2, counter=5))
    assert fault == DeviceFault(FaultCode.OVERTEMPERATURE, 2, 5)
    assert CODEC.decode(CODEC.encode_control(ControlRequest.CLEAR_FAULT)) == Control(1)


def test_unknown_id_is_ignored_and_short_payload_is_an_error():
    import can

    assert CODEC.decode(can.Message(arbitration_id=0x7FF, data=b"\x00")) is None
    with pytest.raises(CodecError):
        CODEC.decode(can.Message(arbitration_id=CODEC.ids.status, data=b"\x01"))


def test_fast_packing_matches_cantools_bit_for_bit():
    rng = np.random.default_rng(0)
    names = [f"{t}_Force_Cmd" for t in ("Thumb", "Index", "Middle", "Ring", "Little")]
    cmd = DB.get_message_by_name("EXO_FORCE_CMD")
    for i in range(2000):
        force = rng.uniform(0.0, 6.5, 5)
        if i % 2:
            force = np.clip(np.round(force / 0.002) * 0.002 + 0.001, 0, 6.5)  # half quanta
        expected = cmd.encode({**dict(zip(names, force, strict=True)), "Cmd_Counter": i % 16})
        assert bytes(CODEC.encode_force_command(force, i).data) == expected


def test_nan_force_cannot_be_encoded():
    with pytest.raises(CodecError):
        CODEC.encode_force_command(np.array([np.nan, 0, 0, 0, 0]), 0)
