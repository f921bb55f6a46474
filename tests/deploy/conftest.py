"""Harness of the deployment tests: the image, a compose project, probe containers.

Everything is built here (deploy/build-image.sh, deploy/make-certs.sh), so the tests pass
on a clean machine with a Docker engine and no registry. Each test module runs its own
compose project (a unique name), and takes it down at the end.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import docker
import pytest

REPO = Path(__file__).resolve().parents[2]
IMAGE = os.environ.get("DEXTELEOP_IMAGE", "dexteleop:local")
CERTS = REPO / "deploy" / "certs"
PROBE_DIR = Path(__file__).resolve().parent
PROJECT_LABEL = "com.docker.compose.project"
PROBE_LABEL = "dexteleop.test.probe"
OPERATOR_ROUTER = "tls/router-operator:7447"
ROBOT_ROUTER = "tls/router-robot:7447"
BUILD_TIMEOUT_S = 900


def compose_command() -> list[str]:
    """``docker compose`` (v2) when the plugin is there, else Debian's ``docker-compose``."""
    probe = subprocess.run(["docker", "compose", "version"], capture_output=True, text=True)
    if probe.returncode == 0:
        return ["docker", "compose"]
    if shutil.which("docker-compose"):
        return ["docker-compose"]
    pytest.skip("neither `docker compose` nor `docker-compose` is installed")


@pytest.fixture(scope="session")
def docker_client():
    try:
        client = docker.from_env()
        client.ping()
    except Exception as exc:  # no daemon: nothing here can run
        pytest.skip(f"no Docker engine answers ({exc}); start dockerd to run tests/deploy")
    return client


@pytest.fixture(scope="session")
def image(docker_client) -> str:
    """The dexteleop image, built (or brought up to date) once per session."""
    # PYTHON: the wheelhouse is built by this interpreter (3.11, has pip), not by whatever
    # python3 is first on PATH
    subprocess.run([str(REPO / "deploy" / "build-image.sh")], check=True, cwd=REPO,
                   env={**os.environ, "IMAGE": IMAGE, "PYTHON": sys.executable},
                   timeout=BUILD_TIMEOUT_S)
    subprocess.run([str(REPO / "deploy" / "make-certs.sh")], check=True, cwd=REPO, timeout=60)
    return IMAGE


class ProbeResult:
    """What a probe container printed (its last JSON line) and its exit code."""

    def __init__(self, exit_code: int, lines: list[dict]) -> None:
        self.exit_code = exit_code
        self.lines = lines
        self.last = lines[-1] if lines else {}

    def __repr__(self) -> str:
        return f"ProbeResult(exit_code={self.exit_code}, last={self.last})"


class RunningProbe:
    """A detached probe container; :meth:`result` waits for it and parses its output."""

    def __init__(self, container) -> None:
        self.container = container

    def wait_ready(self, timeout_s: float = 30.0) -> None:
        """Block until the probe printed ``{"ready": true}`` (its subscription is declared)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            logs = self.container.logs(stdout=True, stderr=False).decode()
            if '"ready": true' in logs:
                return
            if '"connected": false' in logs:
                raise AssertionError(f"probe could not connect: {logs}")
            time.sleep(0.2)
        raise AssertionError(f"probe not ready within {timeout_s} s: {self.container.logs()!r}")

    def stop(self, timeout_s: float = 60.0) -> ProbeResult:
        """End a listening probe now (SIGTERM); it still reports what it saw."""
        self.container.stop(timeout=10)
        return self.result(timeout_s)

    def result(self, timeout_s: float = 60.0) -> ProbeResult:
        status = self.container.wait(timeout=timeout_s)
        out = self.container.logs(stdout=True, stderr=False).decode()
        lines = [json.loads(x) for x in out.splitlines() if x.startswith("{")]
        if not lines:
            err = self.container.logs(stdout=False, stderr=True).decode()
            raise AssertionError(f"probe printed nothing; stderr:\n{err[-3000:]}")
        self.container.remove(force=True)
        return ProbeResult(status["StatusCode"], lines)


class Stack:
    """One compose project of docker-compose.yml, and probes attached to its networks."""

    def __init__(self, client, image: str, project: str, overrides: Sequence[str] = (),
                 env: dict[str, str] | None = None) -> None:
        """``overrides``: compose files after docker-compose.yml (``deploy/compose/…``);
        ``env``: variables the compose files interpolate (``ROBOT_HOST`` …)."""
        self.client = client
        self.image = image
        self.project = project
        self.env = {**os.environ, "DEXTELEOP_IMAGE": image, **(env or {})}
        files = ["docker-compose.yml", *overrides]
        self.compose = [*compose_command(), "-p", project,
                        *(arg for f in files for arg in ("-f", str(REPO / f)))]

    def run_compose(self, *args: str, timeout_s: float = 180.0) -> str:
        proc = subprocess.run([*self.compose, *args], cwd=REPO, capture_output=True, text=True,
                              timeout=timeout_s, env=self.env)
        if proc.returncode != 0:
            raise AssertionError(f"{' '.join(args)} failed:\n{proc.stdout}\n{proc.stderr}")
        return proc.stdout

    def up(self, *services: str) -> None:
        self.run_compose("up", "-d", *services)

    def down(self) -> None:
        # probes first: a network with a container still attached cannot be removed
        probes = {"label": f"{PROBE_LABEL}={self.project}"}
        for c in self.client.containers.list(all=True, filters=probes):
            c.remove(force=True)
        self.run_compose("down", "--volumes", "--remove-orphans", "--timeout", "5")

    def network(self, name: str) -> str:
        """The engine's name of the compose network ``name`` (``operator_net`` …)."""
        return f"{self.project}_{name}"

    def container(self, service: str):
        found = self.client.containers.list(all=True, filters={"label": [
            f"{PROJECT_LABEL}={self.project}", f"com.docker.compose.service={service}"]})
        assert found, f"no container for service {service!r} in project {self.project}"
        return found[0]

    def leftovers(self) -> tuple[list[str], list[str]]:
        """Names of the containers and networks of this project that still exist."""
        label = f"{PROJECT_LABEL}={self.project}"
        containers = [c.name for c in
                      self.client.containers.list(all=True, filters={"label": label})]
        networks = [n.name for n in self.client.networks.list(filters={"label": label})]
        networks += [n.name for n in self.client.networks.list(names=[self.project + "_"])
                     if n.name.startswith(self.project + "_") and n.name not in networks]
        return containers, networks

    def probe(self, network: str, connect: str, identity: str | None, args: Sequence[str],
              extra_hosts: dict[str, str] | None = None) -> RunningProbe:
        """Start ``probe.py`` in a container on ``network`` (a compose network name).

        ``identity``: a directory under deploy/certs (``operator``, ``robot``,
        ``untrusted/operator``) or None for no client certificate. ``extra_hosts``: name →
        address lines for the probe's /etc/hosts (``host-gateway``: the Docker host).
        """
        volumes = {
            str(PROBE_DIR / "probe.py"): {"bind": "/probe/probe.py", "mode": "ro"},
            str(CERTS / "ca" / "cert.pem"): {"bind": "/etc/dexteleop/certs/ca.pem", "mode": "ro"},
        }
        ident_args = ["--identity", "none"]
        if identity is not None:
            volumes[str(CERTS / identity)] = {"bind": "/etc/dexteleop/certs/identity", "mode": "ro"}
            ident_args = ["--identity", "/etc/dexteleop/certs/identity"]
        container = self.client.containers.run(
            self.image, entrypoint=["python3", "/probe/probe.py"],
            command=["--connect", connect, *ident_args, *args],
            network=self.network(network), volumes=volumes, detach=True,
            labels={PROBE_LABEL: self.project}, extra_hosts=extra_hosts or {})
        return RunningProbe(container)

    def run_probe(self, network: str, connect: str, identity: str | None,
                  args: Sequence[str], timeout_s: float = 60.0,
                  extra_hosts: dict[str, str] | None = None) -> ProbeResult:
        return self.probe(network, connect, identity, args, extra_hosts).result(timeout_s)


def make_stack(client, image: str, suffix: str, overrides: Sequence[str] = (),
               env: dict[str, str] | None = None) -> Iterator[Stack]:
    """A :class:`Stack` with a unique project name, always taken down at the end."""
    stack = Stack(client, image, f"dxt{os.getpid()}{suffix}", overrides, env)
    try:
        yield stack
    finally:
        stack.down()
