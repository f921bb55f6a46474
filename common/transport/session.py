"""A Zenoh session built from a :class:`common.config.ZenohConfig`."""

from __future__ import annotations

import json
import logging
import threading
from pathlib import Path
from typing import Any

import zenoh

from common.config import ConfigError, ZenohConfig
from common.transport.local import local_mesh

log = logging.getLogger(__name__)
_log_initialised = False


def _init_zenoh_logging() -> None:
    global _log_initialised
    if not _log_initialised:
        zenoh.init_log_from_env_or("error")
        _log_initialised = True


def zenoh_config_dict(cfg: ZenohConfig, service: str | None) -> dict[str, Any]:
    """The Zenoh config paths (``"listen/endpoints"`` …) → values for ``cfg``.

    Kept as a flat path map so tests and docs can show exactly what reaches Zenoh.
    """
    listen, connect = list(cfg.listen), list(cfg.connect)
    if cfg.mode == "peer" and not listen and not connect:
        listen, connect = local_mesh(service, cfg.local_base_port)
    out: dict[str, Any] = {
        "mode": cfg.mode,
        "listen/endpoints": listen,
        "connect/endpoints": connect,
        "scouting/multicast/enabled": cfg.multicast_scouting,
        # retry fast: a restarted router or a reconnected network is joined within ~1 s
        "connect/retry": {"period_init_ms": 100,
                          "period_max_ms": int(cfg.reconnect_period_max_s * 1000),
                          "period_increase_factor": 2},
    }
    if cfg.mode == "client":
        out["connect/timeout_ms"] = int(cfg.client_connect_timeout_s * 1000)
    tls = cfg.tls
    tls_fields = ("root_ca_certificate", "listen_private_key", "listen_certificate",
                  "connect_private_key", "connect_certificate")
    for name in tls_fields:
        value = getattr(tls, name)
        if value is not None:
            if not Path(value).is_file():
                raise ConfigError(f"field 'zenoh.tls.{name}': file {value!r} does not exist")
            out[f"transport/link/tls/{name}"] = value
    # Zenoh 1.10 presents a client certificate only with mTLS on: a certificate given for
    # connecting implies it, or it would be silently left out.
    if tls.enable_mtls or tls.connect_certificate:
        out["transport/link/tls/enable_mtls"] = True
    if any(getattr(tls, n) for n in tls_fields):
        out["transport/link/tls/verify_name_on_connect"] = tls.verify_name_on_connect
    if cfg.access_control_file:
        path = Path(cfg.access_control_file)
        if not path.is_file():
            raise ConfigError(f"field 'zenoh.access_control_file': {path} does not exist")
        out["access_control"] = _Json5Text(path.read_text())
    out.update(cfg.json5_overrides)
    return out


class _Json5Text(str):
    """A value already written as JSON5 (inserted verbatim)."""


def build_zenoh_config(cfg: ZenohConfig, service: str | None) -> zenoh.Config:
    """A ``zenoh.Config`` for ``cfg``. Raises :class:`ConfigError` on a value Zenoh refuses."""
    zconf = zenoh.Config()
    for path, value in zenoh_config_dict(cfg, service).items():
        text = value if isinstance(value, _Json5Text) else json.dumps(value)
        try:
            zconf.insert_json5(path, text)
        except Exception as exc:  # zenoh raises ZError with the reason
            raise ConfigError(f"zenoh config {path!r} = {text[:80]!r} refused: {exc}") from None
    return zconf


def open_session(cfg: ZenohConfig, service: str | None = None) -> zenoh.Session:
    """Open a Zenoh session for ``service`` (None for tools). Raises ConfigError on bad config."""
    _init_zenoh_logging()
    zconf = build_zenoh_config(cfg, service)
    try:
        return zenoh.open(zconf)
    except Exception as exc:
        raise ConfigError(f"could not open a zenoh session ({cfg.mode}, listen={cfg.listen}, "
                          f"connect={cfg.connect}): {exc}") from None


def close_session(session: zenoh.Session, timeout_s: float = 1.5) -> bool:
    """Close ``session`` without letting a stuck close hang the caller.

    Returns True if it closed within ``timeout_s``. A session left unclosed can keep the
    interpreter alive at exit, so callers that get False should exit with ``os._exit``.
    """
    done = threading.Event()

    def _close() -> None:
        try:
            session.close()
        except Exception:  # already closed, or closing during interpreter shutdown
            log.debug("session close raised", exc_info=True)
        finally:
            done.set()

    t = threading.Thread(target=_close, name="zenoh-close", daemon=True)
    t.start()
    return done.wait(timeout_s)
