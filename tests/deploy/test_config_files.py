"""The deployment's config files against the code that reads them, without Docker.

deploy/config/stack.toml must stay valid for every service as the config classes evolve,
and deploy/zenoh/access_control.json5 must do, in one process on loopback, what the
container tests show across networks (they need a Docker engine; these do not).
"""

from __future__ import annotations

import subprocess
import threading
import time
from pathlib import Path

import pytest
import zenoh

from common.config import TlsConfig, ZenohConfig, load_config
from common.transport import close_session, open_session
from services.cli import SERVICES
from tests.conftest import free_port

pytestmark = pytest.mark.deploy

REPO = Path(__file__).resolve().parents[2]
STACK = REPO / "deploy" / "config" / "stack.toml"
ACL = REPO / "deploy" / "zenoh" / "access_control.json5"
TARGET_KEY = "teleop/sim/robot/arm/target"


@pytest.mark.parametrize("service", SERVICES)
def test_stack_config_is_valid_for_every_service(service):
    env = {"TELEOP__ZENOH__CONNECT": '["tls/router-operator:7447"]'}
    cfg = load_config(service, STACK, env=env)
    tls = cfg.zenoh.tls
    assert tls.root_ca_certificate == "/etc/dexteleop/certs/ca.pem"
    assert tls.enable_mtls  # without it a Zenoh client does not present its certificate
    assert tls.connect_certificate and tls.connect_private_key
    if service == "router":
        assert cfg.zenoh.mode == "router"
        assert cfg.zenoh.listen == ["tls/0.0.0.0:7447"]
        assert cfg.zenoh.access_control_file.endswith("access_control.json5")
        assert tls.listen_certificate and tls.listen_private_key
    else:
        assert cfg.zenoh.mode == "client"
        assert all(ep.startswith("tls/") for ep in cfg.zenoh.connect)


def test_access_control_policy_is_accepted_by_zenoh():
    conf = zenoh.Config()
    conf.insert_json5("access_control", ACL.read_text())  # raises on a schema error
    assert '"default_permission":"deny"' in conf.get_json("access_control").replace(" ", "")


@pytest.fixture(scope="module")
def certs(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("certs")
    subprocess.run([str(REPO / "deploy" / "make-certs.sh"), str(out)], check=True,
                   capture_output=True, timeout=60)
    return out


def _tls(certs: Path, identity: str | None, listen: bool = False) -> TlsConfig:
    if identity is None:
        return TlsConfig(root_ca_certificate=str(certs / "ca" / "cert.pem"))
    ident = certs / identity
    extra = {}
    if listen:
        extra = {"listen_certificate": str(ident / "cert.pem"),
                 "listen_private_key": str(ident / "key.pem")}
    return TlsConfig(root_ca_certificate=str(certs / "ca" / "cert.pem"), enable_mtls=True,
                     connect_certificate=str(ident / "cert.pem"),
                     connect_private_key=str(ident / "key.pem"), **extra)


@pytest.fixture(scope="module")
def router(certs):
    port = free_port()
    cfg = ZenohConfig(mode="router", listen=[f"tls/127.0.0.1:{port}"],
                      tls=_tls(certs, "router-robot", listen=True),
                      access_control_file=str(ACL))
    session = open_session(cfg, "router")
    yield f"tls/localhost:{port}"
    close_session(session)


def _client(certs: Path, router: str, identity: str | None) -> zenoh.Session:
    cfg = ZenohConfig(mode="client", connect=[router], tls=_tls(certs, identity),
                      client_connect_timeout_s=2.0)
    return open_session(cfg, None)


def test_client_without_certificate_is_refused(certs, router):
    with pytest.raises(Exception, match="connect"):
        _client(certs, router, None)


def test_certificate_of_untrusted_ca_is_refused(certs, router):
    with pytest.raises(Exception, match="connect"):
        _client(certs, router, "untrusted/operator")


def test_only_the_operator_identity_puts_targets(certs, router):
    robot_side = _client(certs, router, "robot")
    got: list[bytes] = []
    lock = threading.Lock()

    def on_sample(sample) -> None:
        with lock:
            got.append(sample.payload.to_bytes())

    sub = robot_side.declare_subscriber(TARGET_KEY, on_sample)
    operator = _client(certs, router, "operator")
    intruder = _client(certs, router, "robot")
    try:
        time.sleep(0.5)  # let the subscription reach the router
        for _ in range(10):
            intruder.put(TARGET_KEY, b"intruder")
            operator.put(TARGET_KEY, b"operator")
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline and len(got) < 10:
            time.sleep(0.05)
        time.sleep(0.3)  # would-be stragglers from the intruder
    finally:
        sub.undeclare()
        for s in (operator, intruder, robot_side):
            close_session(s)
    assert got == [b"operator"] * 10
