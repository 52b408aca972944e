"""MAVLink 2 signing: the daemon's own verification (pure) and, end to end,
signed commands from ``align-agent gcs`` and MAVProxy."""

import hashlib
import os
import shutil
import subprocess
import sys
import time

import pytest
import yaml

from align_agent.config import ConfigError
from align_agent.daemon.signing import ONE_MINUTE, SignatureCheck, keep_signing_clock, load_key, signing_time
from align_agent.daemon.state_machine import S

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

KEY = hashlib.sha256(b"correcthorse").digest()


def sender(key=KEY, ts=None, sysid=255):
    mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=190)
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = 0
    mav.signing.timestamp = signing_time() if ts is None else ts
    return mav


def cmd(mav):
    return mav.command_long_encode(1, 191, 31010, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav)


def test_genuine_unsigned_wrong_key_and_replay():
    chk = SignatureCheck(KEY)
    now = signing_time()
    good = sender()
    f1 = cmd(good)
    assert chk.check(f1, now) == ""
    assert chk.check(f1, now) == "replay"
    unsigned = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    assert chk.check(cmd(unsigned), now) == "unsigned"
    assert chk.check(cmd(sender(key=b"x" * 32)), now) == "bad_signature"
    assert chk.check(cmd(good), now) == ""
    assert chk.counts == {"unsigned": 1, "bad_signature": 1, "replay": 1, "accepted": 2}


def test_forged_far_future_frame_does_not_block_genuine_ones():
    chk = SignatureCheck(KEY)
    now = signing_time()
    forged = sender(key=b"f" * 32, ts=now + 10**12)  # wrong key, timestamp centuries ahead
    assert chk.check(cmd(forged), now) == "bad_signature"
    assert chk.check(cmd(sender()), now) == ""  # pymavlink's own check would refuse this one


def test_old_timestamp_on_a_new_stream_is_a_replay():
    chk = SignatureCheck(KEY)
    now = signing_time()
    assert chk.check(cmd(sender(ts=now - 2 * ONE_MINUTE)), now) == "replay"


def test_a_long_running_sender_stays_acceptable():
    # pymavlink adds 10 us a packet: 7 million packets at 1 kHz leave it 70 s behind.
    lagging = sender(ts=signing_time() - 7_000_000)
    now = signing_time()
    assert SignatureCheck(KEY).check(cmd(lagging), now) == "replay"  # a fresh receiver refuses it
    keep_signing_clock(lagging)
    assert SignatureCheck(KEY).check(cmd(lagging), signing_time()) == ""


def test_stream_table_survives_a_restart(tmp_path):
    chk = SignatureCheck(KEY)
    f = cmd(sender())
    assert chk.check(f, signing_time()) == ""
    chk.save(tmp_path / "s.json")
    again = SignatureCheck(KEY)
    again.restore(tmp_path / "s.json")
    assert again.check(f, signing_time()) == "replay"


def test_key_file_permissions_and_size(tmp_path):
    p = tmp_path / "key"
    p.write_bytes(KEY)
    p.chmod(0o644)
    with pytest.raises(ConfigError, match="chmod 600"):
        load_key(str(p))
    p.chmod(0o600)
    assert load_key(str(p)) == KEY
    p.write_bytes(b"short")
    with pytest.raises(ConfigError, match="32 bytes"):
        load_key(str(p))


def _signed_daemon_config(h, tmp_path, mode=0o600):
    key = tmp_path / "signing.key"
    key.write_bytes(KEY)
    key.chmod(mode)
    raw = yaml.safe_load(open(h["daemon_config"]).read())
    raw["mavlink"]["signing_key_file"] = str(key)
    cfg = tmp_path / "signed.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    return str(cfg)


@pytest.mark.sitl
def test_signed_commands_end_to_end(serve, daemon, tmp_path):
    h = serve("paper-group2", "--realtime")
    d = daemon(_signed_daemon_config(h, tmp_path))
    base = [sys.executable, "-m", "align_agent.cli", "gcs", "--connect", h["gcs_url"], "--timeout", "2"]

    def gcs(*args):
        return subprocess.run(base + list(args), capture_output=True, text=True, timeout=60)

    from .conftest import Gcs

    g = Gcs(h["gcs_url"])
    g.wait_state(S.IDLE)
    assert gcs("arm").returncode == 0
    assert gcs("offboard").returncode == 0
    g.wait_state(S.FREE_FLIGHT)
    assert gcs("enable").returncode == 3  # unsigned: ignored, no answer
    assert gcs("--signing-key", "wronghorse", "enable").returncode == 3  # wrong key: ignored
    r = gcs("--signing-key", "correcthorse", "enable")  # MAVProxy's passphrase convention
    assert r.returncode == 0 and "ACCEPTED" in r.stdout
    g.wait_state(S.HANDOVER)
    mavproxy = shutil.which("mavproxy.py")
    if mavproxy:  # MAVProxy with `signing key` (.ci/run installs it; not a package dependency)
        assert gcs("--signing-key", "correcthorse", "disable").returncode == 0
        g.wait_state(S.FREE_FLIGHT)
        out = _mavproxy_push(h["gcs_url"], g, tmp_path)
        for line in ("align enable: ACCEPTED", "align push: ACCEPTED", "align release: ACCEPTED"):
            assert line in out, out[-3000:]
        assert "align: ALIGNED f_est" in out and "foot_share" in out, out[-2000:]  # `align status`
    d.stop()
    log = d.log()
    assert log.count("ignored: unsigned") >= 1 and log.count("ignored: bad signature") >= 1
    h.stop()
    if not mavproxy:
        pytest.skip(
            "MAVProxy not installed, its signed command not tried (align-agent gcs's were): "
            "pip install --no-deps mavproxy && pip install lxml"
        )


def _mavproxy_push(url: str, g, cwd) -> str:
    """A whole push from MAVProxy's prompt with the align module (signed, as an operator
    types it): enable, push, status, release; MAVProxy's output."""
    mp = subprocess.Popen(
        [
            "mavproxy.py",
            f"--master={url}",
            "--cmd=set target_system 1; set target_component 191; signing key correcthorse; "
            "module load align_agent.mavproxy_align",
        ],
        cwd=cwd,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )

    def say(line):
        mp.stdin.write(line + "\n")
        mp.stdin.flush()

    try:
        time.sleep(2.0)  # MAVProxy up, the module loaded
        say("align enable")
        g.wait_state(S.HANDOVER, timeout=15)
        say("align push")  # during the tare: TEMPORARILY_REJECTED, which the module sends again
        g.wait_state(S.ALIGNED, timeout=40)
        time.sleep(0.5)  # MAVProxy reads the same state change on its own link
        say("align status")
        say("align release")
        g.wait_state(S.FREE_FLIGHT, timeout=40)
        time.sleep(0.5)
        say("exit")
        return mp.communicate(timeout=15)[0]
    finally:
        if mp.poll() is None:
            mp.kill()
            mp.wait(timeout=10)


def test_world_readable_key_refuses_to_start(serve, tmp_path):
    h = serve("paper-group2", "--realtime")
    cfg = _signed_daemon_config(h, tmp_path, mode=0o644)
    r = subprocess.run(
        [sys.executable, "-m", "align_agent.cli", "run", "--config", cfg, "--log-dir", str(tmp_path / "l")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "mavlink.signing_key_file" in r.stderr and "Traceback" not in r.stderr
    h.stop()
    time.sleep(0)
