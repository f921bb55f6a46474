"""Parameters of the exoskeleton driver and of the simulated device (light: no CAN imports).

Kept apart from the code that uses them so that loading a service config does not import
python-can and cantools.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class ExoDriverParams(BaseModel):
    """Limits and timeouts of the exoskeleton driver."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    force_limit_n: float = Field(6.5, gt=0.0, description="command ceiling [N] (DBC max wins)")
    max_rate_n_per_s: float = Field(
        200.0, gt=0.0, description="largest change of a tip's command [N/s]"
    )
    heartbeat_timeout_s: float = Field(
        0.1, gt=0.0, description="no EXO_STATUS for this long -> DEVICE_SILENT [s]"
    )
    feedback_timeout_s: float = Field(
        0.1, gt=0.0, description="no operator/feedback for this long -> FEEDBACK_STALE [s]"
    )
    command_period_s: float | None = Field(
        None, gt=0.0, description="keep-alive command period [s]; None = the DBC's cycle time"
    )


class SimExoParams(BaseModel):
    """Physical and firmware parameters of the simulated exoskeleton."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    force_limit_n: float = Field(6.5, gt=0.0, description="actuator maximum per tip [N]")
    time_constant_s: float = Field(0.02, gt=0.0, description="first-order actuator lag [s]")
    heartbeat_period_s: float | None = Field(
        None, gt=0.0, description="EXO_STATUS period [s]; None = the DBC's cycle time"
    )
    command_timeout_s: float = Field(
        0.1, gt=0.0, description="no command for this long -> zero force (firmware) [s]"
    )
    temperature_c: float = Field(32.0, description="reported actuator temperature [degC]")
