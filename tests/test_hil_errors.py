"""Clear FMI errors: a target built for another interface, no target, a target
that never answers, bad link parameters, controller parameters the target's
model refuses; and the target's watchdog."""
import socket
import time

import pytest

from support.fmu_harness import ERROR, OK
from test_hil_support import H, TEST_MODELS, build_hil, connect, free_udp_port, glueprobe, targets  # noqa: F401


def init_error(proxy):
    """enter + exit initialization; returns the status and the error messages."""
    s = proxy.enter_init()
    if s == OK:
        s = proxy.exit_init()
    return s, "\n".join(m for st, _, m in proxy.log if st >= ERROR)


def test_interface_mismatch_is_refused_at_the_handshake(open_fmu, targets):
    gain = build_hil(TEST_MODELS / "Gain")
    target = targets(glueprobe()["target"])
    proxy = open_fmu(gain[2])
    connect(proxy, target)
    s, err = init_error(proxy)
    assert s == ERROR
    assert "interface mismatch: this proxy forwards Gain" in err
    assert "runs GlueProbe" in err and "start hil-target-Gain there" in err


def test_no_target_listening(open_fmu):
    proxy = open_fmu(glueprobe()[2])
    port = free_udp_port()
    proxy.set("port", port)
    t0 = time.perf_counter()
    s, err = init_error(proxy)
    assert s == ERROR and time.perf_counter() - t0 < 0.5  # refused at once, no waiting
    assert f"nobody listens at udp 127.0.0.1:{port}: start `hil-target-GlueProbe --udp {port}`" in err


def test_a_silent_peer_times_out_after_setup_timeout(open_fmu):
    silent = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    silent.bind(("127.0.0.1", 0))
    proxy = open_fmu(glueprobe()[2])
    proxy.set("port", silent.getsockname()[1])
    proxy.set("setup_timeout", 0.2)
    t0 = time.perf_counter()
    s, err = init_error(proxy)
    wall = time.perf_counter() - t0
    silent.settimeout(0.1)
    hellos = 0
    try:
        while silent.recv(4096):
            hellos += 1
    except socket.timeout:
        pass
    silent.close()
    assert s == ERROR and 0.2 <= wall < 0.2 + 0.15
    assert "no valid reply to the handshake from the hil-target" in err
    assert 3 <= hellos <= 5  # repeated every 50 ms within the timeout


@pytest.mark.parametrize("name,value,message", [
    ("deadline", 0.0, "'deadline' must be in (0, 10] s"),
    ("setup_timeout", -1.0, "'setup_timeout' must be in (0, 600] s"),
    ("host", "", "'host' is empty"),
    ("host", "no.such.host.invalid", "host 'no.such.host.invalid' cannot be resolved"),
])
def test_bad_link_parameters(open_fmu, name, value, message):
    proxy = open_fmu(glueprobe()[2])
    assert proxy.set(name, value) == OK
    s, err = init_error(proxy)
    assert s == ERROR and message in err, err


@pytest.mark.parametrize("name,value,message", [
    ("device", "/dev/no-such-tty", "cannot open serial device '/dev/no-such-tty': No such file"),
    ("device", "/dev/null", "serial /dev/null is not a serial port"),
    ("baud", 12345, "'baud' must be one of 9600"),
])
def test_bad_serial_parameters(open_fmu, name, value, message):
    proxy = open_fmu(glueprobe()[2])
    proxy.set("transport", "serial")
    assert proxy.set(name, value) == OK
    s, err = init_error(proxy)
    assert s == ERROR and message in err, err


def test_out_of_range_values_are_refused_when_set(open_fmu):
    proxy = open_fmu(glueprobe()[2])
    assert proxy.set("port", 70000) == ERROR
    assert "'port' = 70000 is outside its range" in proxy.messages()[-1]


def test_controller_parameters_are_checked_by_the_target(open_fmu, targets):
    target = targets(glueprobe()["target"])
    proxy = open_fmu(glueprobe()[2])
    connect(proxy, target)
    proxy.set("k", 5000.0)  # GlueProbe's model_check refuses |k| > 1000
    s, err = init_error(proxy)
    assert s == ERROR
    assert "the hil-target refused the parameters: parameter 'k' = 5000: |k| must be <= 1000" in err


def test_a_tunable_refused_mid_run_keeps_the_old_value(open_fmu, targets):
    target = targets(glueprobe()["target"])
    proxy, ref = open_fmu(glueprobe()[2]), open_fmu(glueprobe()["ref2"], instance_name="ref")
    connect(proxy, target)
    for f in (proxy, ref):
        f.set("u", 1.0)
        assert f.enter_init() == OK and f.exit_init() == OK
        assert f.do_step(0.0, H) == OK
    assert proxy.set("k", 2000.0) == ERROR
    assert "|k| must be <= 1000" in proxy.messages()[-1]
    assert ref.set("k", 2000.0) == ERROR  # the same as in-process


def test_watchdog_trips_when_frames_stop(open_fmu, targets, tmp_path):
    err = tmp_path / "target.err"
    target = targets(glueprobe()["target"], "--watchdog", "0.05", stderr_path=err)
    proxy = open_fmu(glueprobe()[2])
    connect(proxy, target)
    assert proxy.enter_init() == OK and proxy.exit_init() == OK
    for k in range(3):
        assert proxy.do_step(k * H, H) == OK
    time.sleep(0.2)
    assert proxy.do_step(3 * H, H) == OK
    assert any("watchdog tripped" in m for m in proxy.messages())
    assert "watchdog: no frame for" in err.read_text()
    assert proxy.value("link_ok") and proxy.value("missed_total") == 0


def test_target_refuses_bad_options():
    import subprocess
    r = subprocess.run([str(glueprobe()["target"]), "--udp", "1", "--drop", "1.5"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "bad value '1.5' for --drop" in r.stderr
    r = subprocess.run([str(glueprobe()["target"])], capture_output=True, text=True)
    assert r.returncode == 2 and "exactly one of --udp, --serial, --serial-fd" in r.stderr


def test_a_discarded_step_is_relayed_like_in_process(open_fmu, targets):
    from support.fmu_harness import DISCARD
    target = targets(glueprobe()["target"])
    proxy, ref = open_fmu(glueprobe()[2]), open_fmu(glueprobe()["ref2"], instance_name="ref")
    connect(proxy, target)
    statuses = {}
    for f in (proxy, ref):
        f.set("discard_after", 0.05)
        assert f.enter_init() == OK and f.exit_init() == OK
        statuses[f] = [f.do_step(k * H, H) for k in range(5)]
    assert statuses[proxy] == statuses[ref] == [OK, OK, OK, OK, DISCARD]
    assert "passes discard_after = 0.05" in proxy.messages()[-1]
