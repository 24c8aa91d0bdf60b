"""Only what a run reads crosses the HIL link: a proxy's parameter read_outputs (set
by the master to the outputs a run connects or records) shortens the replies, the
outputs left out show their safe_* values, and a name that is no output is refused.
A target built before read_outputs (it refuses the longer CONFIG) gets every output, with
a warning. A new value of an input no output depends on (the plant's drive voltages) costs
no exchange before the step; a new disturbance, which moves the link angle at once, does.
Against hil-target-AVSAPlant (the physical model) and the in-process AVSAPlant.fmu."""
import socket
import struct
import threading
import tomllib

import orchestration as co
from orchestration.system.plan import build_plan
from test_hil_support import HIL_FMUS, ROOT, build_hil, connect, frame, parse, targets  # noqa: F401

PLANT = ROOT / "c_src" / "models" / "AVSAPlant"
CONFIGS = ROOT / "orchestration" / "configs"
H = 0.012


def bits(x):
    return struct.pack("<d", x)


def plant_proxy(open_fmu, target, **params):
    proxy = open_fmu(HIL_FMUS / "AVSAPlantProxy.fmu", instance_name="plant")
    connect(proxy, target, deadline=2.0, **params)
    return proxy


def test_the_master_forwards_only_the_outputs_a_run_reads(tmp_path):
    build_hil(PLANT, out=HIL_FMUS)
    cfg = tmp_path / "rig.toml"
    cfg.write_text(f'include = "{CONFIGS / "rig_5_1.toml"}"\n[components.plant]\n'
                   f'fmu = "{HIL_FMUS / "AVSAPlantProxy.fmu"}"\n')
    plan = build_plan(co.load_config(cfg))
    settings = {v.name: x for v, x in plan.components["plant"].settings}
    # connected to the controller (the three encoders) or recorded (theta, stiffness),
    # in the FMU's order
    assert settings["read_outputs"] == "theta,stiffness,theta_measured,motor_encoder1,motor_encoder2"
    assert "read_outputs" not in {v.name for v, _ in plan.components["ctl"].settings}
    cfg.write_text(cfg.read_text() + '[components.plant.parameters]\nread_outputs = ""\n')
    plan = build_plan(co.load_config(cfg))  # the config's own choice stands
    assert {v.name: x for v, x in plan.components["plant"].settings}["read_outputs"] == ""


def step_bytes(proxy, first, steps):
    """Wire bytes of these steps (both directions)."""
    before = proxy.value("wire_bytes_total")
    for k in range(first, first + steps):
        assert proxy.do_step(k * H, H) == 0
        proxy.value("theta")
    return proxy.value("wire_bytes_total") - before


def test_outputs_left_out_show_their_safe_values_and_the_replies_shrink(targets, open_fmu):  # noqa: F811
    t = targets(build_hil(PLANT, out=HIL_FMUS)["target"])
    ref = open_fmu(ROOT / "fmus" / "AVSAPlant.fmu")
    ref.initialize(model="physical", V1=6.0, V2=2.0)
    every = plant_proxy(open_fmu, t, model="physical", V1=6.0, V2=2.0)
    every.initialize()
    step_bytes(every, 0, 30)
    wire_every = step_bytes(every, 30, 30)
    every.free()  # one session at a time: the next proxy gets in after the watchdog
    chosen = plant_proxy(open_fmu, t, model="physical", V1=6.0, V2=2.0, safe_stiffness=7.5,
                         setup_timeout=3.0, read_outputs="theta, motor_encoder1")
    chosen.initialize()
    for k in range(30):
        for name in ("theta", "motor_encoder1"):
            assert bits(chosen.value(name)) == bits(ref.value(name)), (k, name)
        assert chosen.value("stiffness") == 7.5 and chosen.value("theta_measured") == 0.0
        assert ref.do_step(k * H, H) == 0 and chosen.do_step(k * H, H) == 0
    assert ref.value("motor_encoder1") != 0.0  # the encoder moved
    # the same steps: replies of 2 outputs instead of 18
    assert step_bytes(chosen, 30, 30) < 0.6 * wire_every


def test_a_name_that_is_no_output_is_refused_naming_the_outputs(targets, open_fmu):  # noqa: F811
    t = targets(build_hil(PLANT, out=HIL_FMUS)["target"])
    proxy = plant_proxy(open_fmu, t, model="physical", read_outputs="theta,thetta")
    status = proxy.enter_init()
    assert (status if status else proxy.exit_init()) >= 3
    text = "\n".join(proxy.messages())
    assert "read_outputs: 'thetta' is not an output of AVSAPlant; its outputs: theta stiffness" in text, text


def test_only_an_input_an_output_depends_on_costs_an_exchange_before_the_step(targets, open_fmu):  # noqa: F811
    t = targets(build_hil(PLANT, out=HIL_FMUS)["target"])
    ref = open_fmu(ROOT / "fmus" / "AVSAPlant.fmu")
    ref.initialize(model="physical", input_mode="drivers", drive1=3.0)
    proxy = plant_proxy(open_fmu, t, model="physical", input_mode="drivers", drive1=3.0)
    proxy.initialize()
    for k in range(5):
        assert ref.do_step(k * H, H) == 0 and proxy.do_step(k * H, H) == 0
    assert bits(proxy.value("theta")) == bits(ref.value("theta"))
    wire = proxy.value("wire_bytes_total")
    for f in (ref, proxy):  # the drives act through the motors: no output moves before a step
        assert f.set("drive1", -4.0) == 0 and f.set("drive2", 2.0) == 0
    assert bits(proxy.value("theta_measured")) == bits(ref.value("theta_measured"))
    assert proxy.value("wire_bytes_total") == wire
    for f in (ref, proxy):  # a disturbance deflects the link at once (theta depends on F_dist)
        assert f.set("F_dist", 5.0) == 0
    assert bits(proxy.value("theta")) == bits(ref.value("theta"))
    assert proxy.value("wire_bytes_total") > wire
    for k in range(5, 10):
        assert ref.do_step(k * H, H) == 0 and proxy.do_step(k * H, H) == 0
        assert bits(proxy.value("theta")) == bits(ref.value("theta")), k


class OldTarget:
    """A version 1 target as they were before read_outputs, over UDP in Python: it takes a
    CONFIG of exactly the parameters and the safe outputs, and answers every other request
    with outputs of 0."""

    def __init__(self, n_params, n_outputs):
        self.n_params, self.n_outputs, self.configs = n_params, n_outputs, []
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port, self.running = self.sock.getsockname()[1], True
        self.thread = threading.Thread(target=self.serve, daemon=True)
        self.thread.start()

    def serve(self):
        while self.running:
            try:
                data, peer = self.sock.recvfrom(65536)
            except socket.timeout:
                continue
            f = parse(data)
            if f["type"] == 1:  # HELLO: a version 1 session
                out = frame(2, f["seq"], 0x51ED, arg=f["arg"], text=b"AVSAPlant")
            elif f["type"] == 3:
                self.configs.append(len(f["values"]))
                ok = len(f["values"]) == self.n_params + self.n_outputs
                out = frame(7, f["seq"], 0x51ED, status=0 if ok else 3,
                            text=b"" if ok else b"CONFIG has the wrong number of values")
            else:
                out = frame(7, f["seq"], 0x51ED, flags=4, values=(0.0,) * self.n_outputs)
            self.sock.sendto(out, peer)

    def stop(self):
        self.running = False
        self.thread.join()
        self.sock.close()


def test_a_target_older_than_read_outputs_gets_every_output(open_fmu):
    build_hil(PLANT, out=HIL_FMUS)
    d = tomllib.loads((PLANT / "model.toml").read_text())
    live = [v for v in d["var"] if v.get("variability") != "constant"]
    n_params = sum(v["causality"] == "parameter" and v["type"] != "String" for v in live)
    n_outputs = sum(v["causality"] == "output" for v in live)
    old = OldTarget(n_params, n_outputs)
    try:
        proxy = open_fmu(HIL_FMUS / "AVSAPlantProxy.fmu", instance_name="plant")
        for name, value in (("port", old.port), ("protocol", 1), ("read_outputs", "theta")):
            assert proxy.set(name, value) == 0
        proxy.initialize()
        assert old.configs == [n_params + 2 * n_outputs, n_params + n_outputs]
        assert any("takes no choice of outputs" in m for m in proxy.messages()), proxy.messages()
        assert proxy.value("theta") == 0.0 and proxy.do_step(0.0, H) == 0
    finally:
        old.stop()
