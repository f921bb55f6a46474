"""One validated configuration format for every service.

Precedence, lowest first: the defaults below (the paper's values, with their equation
numbers) < a TOML file < environment variables < ``--set path=value`` on the command line.

A stack file holds shared settings at top level (``rig``, ``[zenoh]``, …) and one table per
service (``[hand_mapper]``, …) that overrides them for that service::

    rig = "lab1"
    [zenoh]
    mode = "client"
    connect = ["tcp/10.0.0.2:7447"]
    [hand_mapper]
    mode = "hybrid"

Environment: ``TELEOP__ZENOH__MODE=client`` sets a field for every service,
``TELEOP_HAND_MAPPER__MODE=direct_joint`` for one (``__`` separates nesting levels).
Values are read as TOML literals when they parse (``1.5``, ``true``, ``["a"]``), else as
strings. A bad value fails at start with :class:`ConfigError` naming the field.

Service configuration classes register with :func:`register`; each service's section
lives in this module (one source of truth) or in the module named beside it.
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

ENV_PREFIX = "TELEOP"


class ConfigError(ValueError):
    """A configuration value is wrong. The message names the field and says why."""


class Strict(BaseModel):
    """Base for config sections: unknown fields are errors (a typo must not pass silently)."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class TlsConfig(Strict):
    """Zenoh TLS (and mutual TLS) settings, passed through to ``transport/link/tls``."""

    root_ca_certificate: str | None = None
    listen_private_key: str | None = None
    listen_certificate: str | None = None
    connect_private_key: str | None = None
    connect_certificate: str | None = None
    enable_mtls: bool = False
    verify_name_on_connect: bool = True


class ZenohConfig(Strict):
    """How a service joins the Zenoh fabric.

    ``listen``/``connect`` are Zenoh endpoints (``tcp/127.0.0.1:7447``, ``tls/host:7448``).
    Empty ``listen`` and ``connect`` in peer mode means: join the local loopback mesh of
    ``teleop up`` (see :mod:`common.transport.local`). Multicast scouting stays off unless
    asked for: it would send packets out of every interface.
    """

    mode: Literal["peer", "client", "router"] = "peer"
    listen: list[str] = Field(default_factory=list)
    connect: list[str] = Field(default_factory=list)
    multicast_scouting: bool = False
    client_connect_timeout_s: float = Field(15.0, ge=0.0)
    """How long a client waits for its router at start (0: fail at once if it is not up)."""
    reconnect_period_max_s: float = Field(1.0, gt=0.0)
    """Longest wait between reconnection attempts to an endpoint (Zenoh backs off to this)."""
    local_base_port: int = Field(7450, ge=1024, le=65000)
    """First port of the loopback mesh (used only when listen and connect are both empty)."""
    tls: TlsConfig = Field(default_factory=TlsConfig)
    access_control_file: str | None = None
    """A JSON5 file with a Zenoh ``access_control`` object (routers)."""
    json5_overrides: dict[str, Any] = Field(default_factory=dict)
    """Raw Zenoh config paths → values, for anything not modelled here."""

    @field_validator("listen", "connect")
    @classmethod
    def _endpoints_have_protocol(cls, v: list[str]) -> list[str]:
        for ep in v:
            if "/" not in ep:
                raise ValueError(f"endpoint {ep!r} needs a protocol, e.g. 'tcp/{ep}'")
        return v


MAX_REALTIME_PRIORITY = 99  # Linux SCHED_FIFO priorities are 1-99 (0: the normal scheduler)


class ServiceConfig(Strict):
    """Fields every service shares."""

    rig: str = Field("sim", pattern=r"^[A-Za-z0-9_\-]+$")
    """Every key is under ``teleop/<rig>/``: many operator–robot pairs share one fabric."""
    zenoh: ZenohConfig = Field(default_factory=ZenohConfig)
    log_level: Literal["debug", "info", "warning", "error"] = "info"
    metrics_period_s: float = Field(1.0, gt=0.0)
    realtime_priority: int = Field(0, ge=0, le=MAX_REALTIME_PRIORITY)
    """SCHED_FIFO priority for the whole process (its Zenoh threads included); 0: the
    normal scheduler. Needs CAP_SYS_NICE (root), and in a container also a real-time CPU
    budget (``docker run --cpu-rt-runtime``); refused, the service logs a warning and runs
    normally. Linux only."""


_C = TypeVar("_C", bound=type[ServiceConfig])
SERVICE_CONFIGS: dict[str, type[ServiceConfig]] = {}


def register(name: str):
    """Class decorator: register a service's config class under its service name."""

    def deco(cls: _C) -> _C:
        SERVICE_CONFIGS[name] = cls
        return cls

    return deco


@register("router")
class RouterConfig(ServiceConfig):
    """The Zenoh router service (router mode in-process; no zenohd needed)."""

    zenoh: ZenohConfig = Field(
        default_factory=lambda: ZenohConfig(mode="router", listen=["tcp/0.0.0.0:7447"]))


# ----------------------------------------------------------------------- loading


def _deep_merge(base: dict[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in top.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def _set_path(tree: dict[str, Any], path: Iterable[str], value: Any) -> None:
    keys = list(path)
    node = tree
    for k in keys[:-1]:
        nxt = node.get(k)
        if not isinstance(nxt, dict):
            nxt = {}
            node[k] = nxt
        node = nxt
    node[keys[-1]] = value


def parse_literal(text: str) -> Any:
    """``"1.5"`` → 1.5, ``"true"`` → True, ``'["a"]'`` → ["a"]; anything else stays a string."""
    try:
        return tomllib.loads(f"x = {text}")["x"]
    except tomllib.TOMLDecodeError:
        return text


def _read_file(path: Path, service: str) -> dict[str, Any]:
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"config file {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config file {path} is not valid TOML: {exc}") from None
    shared = {k: v for k, v in data.items() if k not in SERVICE_CONFIGS}
    unknown = set(shared) - set(ServiceConfig.model_fields)
    if unknown:
        raise ConfigError(
            f"config file {path}: top-level field(s) {sorted(unknown)} are not shared settings "
            f"({sorted(ServiceConfig.model_fields)}) nor service sections "
            f"({sorted(SERVICE_CONFIGS)}); put service settings under [<service>]")
    section = data.get(service, {})
    if not isinstance(section, dict):
        raise ConfigError(f"config file {path}: [{service}] must be a table")
    return _deep_merge(shared, section)


def _from_env(env: Mapping[str, str], service: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    everyone = f"{ENV_PREFIX}__"
    mine = f"{ENV_PREFIX}_{service.upper()}__"
    # shared first, so that the service-specific variable wins
    for prefix in (everyone, mine):
        for key, value in sorted(env.items()):
            if key.startswith(prefix):
                path = [p.lower() for p in key[len(prefix):].split("__") if p]
                if path:
                    _set_path(out, path, parse_literal(value))
    return out


def _from_overrides(overrides: Iterable[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected path=value, e.g. zenoh.mode=client")
        path, value = item.split("=", 1)
        _set_path(out, path.strip().split("."), parse_literal(value.strip()))
    return out


def load_config(
    service: str,
    path: str | Path | None = None,
    overrides: Iterable[str] = (),
    env: Mapping[str, str] | None = None,
) -> ServiceConfig:
    """Build and validate the config of ``service``.

    Args:
        service: a registered service name (``hand_mapper``, …).
        path: a TOML file, or None for defaults only.
        overrides: ``path=value`` strings (``zenoh.mode=client``), highest precedence.
        env: the environment to read ``TELEOP_*`` variables from (default ``os.environ``).

    Raises:
        ConfigError: unknown service, unreadable file, or a field that fails validation —
            the message names the field.
    """
    cls = SERVICE_CONFIGS.get(service)
    if cls is None:
        raise ConfigError(f"unknown service {service!r}; services: {sorted(SERVICE_CONFIGS)}")
    # Start from the class defaults so that a partial section ([zenoh] listen = …) keeps the
    # service's other defaults (the router's mode) instead of the field type's.
    tree: dict[str, Any] = cls().model_dump()
    if path is not None:
        tree = _deep_merge(tree, _read_file(Path(path), service))
    tree = _deep_merge(tree, _from_env(os.environ if env is None else env, service))
    tree = _deep_merge(tree, _from_overrides(overrides))
    return validate(cls, tree, service)


_T = TypeVar("_T", bound=BaseModel)


def validate(cls: type[_T], data: Mapping[str, Any], where: str) -> _T:
    """Validate ``data`` as ``cls``; on failure raise :class:`ConfigError` naming each field."""
    try:
        return cls.model_validate(data)
    except ValidationError as exc:
        lines = []
        for err in exc.errors():
            loc = ".".join(str(p) for p in err["loc"]) or "<root>"
            got = err.get("input")
            got_text = "" if isinstance(got, dict) else f" (got {got!r})"
            lines.append(f"field '{loc}': {err['msg']}{got_text}")
        raise ConfigError(f"{where} config: " + "; ".join(lines)) from None


# The service sections register themselves on import; they need the names above, so the
# import comes last (one place still validates every file).
from common import service_configs  # noqa: E402, F401
