"""Config loading: precedence, the field named on error, zenoh config built from it."""

from __future__ import annotations

import pytest

from common.config import ConfigError, load_config
from common.transport.session import zenoh_config_dict


def test_defaults_are_peer_mode_on_the_local_mesh_with_scouting_off():
    cfg = load_config("hand_mapper", env={})
    paths = zenoh_config_dict(cfg.zenoh, "hand_mapper")
    assert paths["mode"] == "peer"
    assert paths["scouting/multicast/enabled"] is False
    assert paths["listen/endpoints"] == ["tcp/127.0.0.1:7452"]
    assert "tcp/127.0.0.1:7456" in paths["connect/endpoints"]


def test_file_then_env_then_cli_take_precedence(tmp_path):
    f = tmp_path / "stack.toml"
    f.write_text('rig = "lab"\n[zenoh]\nmode = "client"\nconnect = ["tcp/10.1.2.3:7447"]\n'
                 '[hand_mapper]\nrig = "lab2"\n')
    cfg = load_config("hand_mapper", f, env={})
    assert (cfg.rig, cfg.zenoh.mode, cfg.zenoh.connect) == ("lab2", "client", ["tcp/10.1.2.3:7447"])
    cfg = load_config("arm_mapper", f, env={"TELEOP__ZENOH__MODE": "peer"})
    assert (cfg.rig, cfg.zenoh.mode) == ("lab", "peer")
    cfg = load_config("arm_mapper", f, env={"TELEOP__RIG": "a", "TELEOP_ARM_MAPPER__RIG": "b"})
    assert cfg.rig == "b"
    cfg = load_config("arm_mapper", f, overrides=['rig="c"'], env={"TELEOP_ARM_MAPPER__RIG": "b"})
    assert cfg.rig == "c"


def test_partial_zenoh_section_keeps_the_services_own_defaults():
    cfg = load_config("router", overrides=['zenoh.listen=["tcp/127.0.0.1:7000"]'], env={})
    assert cfg.zenoh.mode == "router"


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        (['zenoh.mode="pear"'], "zenoh.mode"),
        (["metrics_period_s=-1"], "metrics_period_s"),
        (['zenoh.connect=["127.0.0.1:7447"]'], "zenoh.connect"),
        (["no_such_field=1"], "no_such_field"),
        (['rig="bad rig"'], "rig"),
        (["realtime_priority=100"], "realtime_priority"),
    ],
)
def test_bad_value_fails_naming_the_field(overrides, field):
    with pytest.raises(ConfigError) as info:
        load_config("hand_mapper", overrides=overrides, env={})
    assert f"'{field}'" in str(info.value)


def test_unknown_service_lists_the_services():
    with pytest.raises(ConfigError, match="hand_mapper"):
        load_config("hand_mappr", env={})


def test_unknown_top_level_key_in_a_file_is_an_error(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("hold_timeout_s = 0.1\n")
    with pytest.raises(ConfigError, match="hold_timeout_s"):
        load_config("robot_driver", f, env={})


def test_missing_tls_file_is_named():
    cfg = load_config("router", overrides=['zenoh.tls.root_ca_certificate="/nope/ca.pem"'], env={})
    with pytest.raises(ConfigError, match="zenoh.tls.root_ca_certificate"):
        zenoh_config_dict(cfg.zenoh, "router")


def test_tls_settings_pass_through(tmp_path):
    for name in ("ca.pem", "key.pem", "cert.pem"):
        (tmp_path / name).write_text("x")
    cfg = load_config("router", overrides=[
        f'zenoh.tls.root_ca_certificate="{tmp_path / "ca.pem"}"',
        f'zenoh.tls.listen_private_key="{tmp_path / "key.pem"}"',
        f'zenoh.tls.listen_certificate="{tmp_path / "cert.pem"}"',
        "zenoh.tls.enable_mtls=true"], env={})
    paths = zenoh_config_dict(cfg.zenoh, "router")
    assert paths["transport/link/tls/enable_mtls"] is True
    assert paths["transport/link/tls/listen_certificate"].endswith("cert.pem")


def test_realtime_priority_is_applied_or_refused_with_the_normal_scheduler_kept():
    """In a child process (this one keeps its scheduler): SCHED_FIFO where the OS allows it,
    else a False return and the normal scheduler, never an exception."""
    import subprocess
    import sys

    code = ("import os; from common.runtime import use_realtime_priority as u; "
            "ok = u(5); print(ok, os.sched_getscheduler(0) == os.SCHED_FIFO)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, check=True).stdout.split()
    applied, refused = out == ["True", "True"], out == ["False", "False"]
    assert applied or refused, out
