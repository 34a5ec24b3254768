#!/usr/bin/python3
"""The simulated supply cage of `bench sim` to a third-party SCPI client: PyVISA with the
pyvisa-py backend, over raw TCP sockets, as a laboratory script would talk to the supplies.

Default: PyVISA identifies the three supplies (x, y, z on PORT, PORT+1, PORT+2) and the
reference magnetometer from the ready line, drives one supply's current, reads it back
through the coil's lag, and reads the error queue.

--kill: a run on the cage over TCP (the DUT on the simulator's pty) is killed with SIGKILL
while the supplies carry current; the current is left flowing (a supply has no watchdog),
and `bench safe` then brings every supply to 0 A with its output off.

--calibrate-serial: `bench calibrate-coils` measures the cage's K and ambient field with the
supplies over TCP and the reference over a serial line (socat bridges a pseudo-terminal to the
reference's port), and finds the simulator's truth within the uncertainties it states.

--run: the quick recipe (without its power cycles: a cage has no DUT relay) runs to its
verdict on the cage over TCP, in real time, and leaves every supply at 0 A and off.
"""

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

import pyvisa

# The cage's truth and the calibration the bench is given: the same, as after a perfect
# coil-system calibration.
K = [[90000.0, 420.0, -310.0], [250.0, 88500.0, 380.0], [-180.0, 520.0, 91200.0]]
AMBIENT = [18500.0, -2400.0, 43800.0]
TAU_S = 0.05


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def start_sim(bench, tmp, config_path):
    link = os.path.join(tmp, "hmr2300.pty")
    proc = subprocess.Popen(
        [bench, "sim", "--coil-listen", "127.0.0.1:0", "--supplies-listen", "127.0.0.1:0",
         "--refmag-listen", "127.0.0.1:0", "--hmr2300-link", link, "--config", config_path],
        stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    if not line.startswith("ready "):
        proc.kill()
        fail(f"bench sim did not get ready: {line!r}")
    supplies = re.search(r"supplies=scpi-supplies://(\S+)", line).group(1).split(",")
    refmag = re.search(r"refmag=scpi://(\S+)", line).group(1)
    return proc, line, supplies, refmag, link


def resource(rm, host_port):
    host, port = host_port.rsplit(":", 1)
    r = rm.open_resource(f"TCPIP0::{host}::{port}::SOCKET", read_termination="\n",
                         write_termination="\n", timeout=2000)
    return r


def identify(rm, supplies, refmag):
    serials = []
    for hp in supplies + [refmag]:
        idn = resource(rm, hp).query("*IDN?").strip().split(",")
        if len(idn) != 4 or not all(idn[:2]):
            fail(f"*IDN? of {hp}: {idn}")
        serials.append(idn[2])
    if len(set(serials)) != 4:
        fail(f"serials are not distinct: {serials}")
    print("identified:", serials)


def drive(rm, supplies):
    y = resource(rm, supplies[1])
    y.write("*RST")
    y.write("OUTP ON")
    y.write("SOUR:CURR 0.8")
    if y.query("SYST:ERR?").strip() != '0,"No error"':
        fail("error after OUTP ON; CURR")
    if abs(float(y.query("CURR?")) - 0.8) > 1e-12:
        fail("CURR? is not what was set")
    time.sleep(20 * TAU_S)
    measured = float(y.query("MEAS:CURR?"))
    if abs(measured - 0.8) > 0.008:
        fail(f"MEAS:CURR? {measured} not within 1 % of 0.8 A after 20 τ")
    y.write("CURR 10")
    err = y.query("SYST:ERR?").strip()
    if not err.startswith("-222,"):
        fail(f"CURR 10 gave {err}")
    y.write("OUTP OFF")
    if y.query("OUTP?").strip() != "0":
        fail("OUTP? after OUTP OFF")
    print("drove supply y: MEAS:CURR?", measured)


def state(rm, supplies):
    out = []
    for hp in supplies:
        r = resource(rm, hp)
        out.append((r.query("OUTP?").strip(), float(r.query("CURR?")), float(r.query("MEAS:CURR?"))))
        r.close()
    return out


def write_run_files(args, tmp, supplies, link, config, zero_field_s):
    cfg = dict(config)
    cfg.update({"coil": "scpi-supplies://" + ",".join(supplies),
                "magnetometer": f"hmr2300://{link}?baud=9600&id=00", "power": "none",
                "cage": {"coil_matrix_nT_per_A": K, "ambient_nT": AMBIENT},
                # One zero-field session (no power cycles): the sensor's repeatability is
                # the station's, as the page on configuration says.
                "station": {"uncertainty": {"sensor_repeatability_nT": 3.0}}})
    cfg_path = os.path.join(tmp, "bench.json")
    with open(cfg_path, "w") as f:
        json.dump(cfg, f)
    with open(os.path.join(args.source_dir, "recipes", "quick.json")) as f:
        recipe = json.load(f)
    # No DUT relay on a cage: the zero-field sessions without power cycles.
    recipe["steps"][0] = {"zero_field": {"sessions": 1, "duration_s": zero_field_s}}
    recipe_path = os.path.join(tmp, "cage.json")
    with open(recipe_path, "w") as f:
        json.dump(recipe, f)
    db = os.path.join(tmp, "bench.db")
    command = [args.bench, "run", recipe_path, "--config", cfg_path, "--db", db, "--yes",
               "--quiet", "--report-dir", os.path.join(tmp, "reports")]
    return cfg_path, db, command


def assert_safe(rm, supplies):
    time.sleep(20 * TAU_S)
    after = state(rm, supplies)
    print("supplies:", after)
    for axis, (o, c, m) in zip("xyz", after):
        if o != "0" or c != 0.0 or abs(m) > 1e-3:
            fail(f"supply {axis} not safe: OUTP? {o}, CURR? {c}, MEAS:CURR? {m}")


def full_run(args, rm, tmp, supplies, link, config):
    _, _, command = write_run_files(args, tmp, supplies, link, config, 3)
    run = subprocess.run(command, cwd=tmp, capture_output=True, text=True, timeout=150)
    print(run.stdout[-600:])
    if run.returncode != 0 or "RESULT: PASS" not in run.stdout:
        fail(f"the run on the cage ended {run.returncode}: {run.stdout[-2000:]} {run.stderr}")
    assert_safe(rm, supplies)


def kill_run(args, rm, tmp, supplies, link, config):
    # A long first dwell, so the run is at zero field, energised, when it is killed.
    cfg_path, db, command = write_run_files(args, tmp, supplies, link, config, 30)
    run = subprocess.Popen(command, cwd=tmp, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True)
    # Zero field is not zero current: the cage cancels the ambient field.
    deadline = time.time() + 20
    while time.time() < deadline:
        s = state(rm, supplies)
        if all(o == "1" for o, _, _ in s) and max(abs(m) for _, _, m in s) > 0.1:
            break
        if run.poll() is not None:
            fail("the run ended before the supplies were energised: " + run.stdout.read())
        time.sleep(0.2)
    else:
        run.kill()
        fail(f"the supplies were never energised: {state(rm, supplies)}")
    run.send_signal(signal.SIGKILL)
    run.wait()
    time.sleep(0.3)
    left = state(rm, supplies)
    print("after SIGKILL:", left)
    if not all(o == "1" for o, _, _ in left) or max(abs(c) for _, c, _ in left) < 0.1:
        fail("SIGKILL was expected to leave the current flowing (the supplies have no watchdog)")
    safe = subprocess.run([args.bench, "safe", "--config", cfg_path, "--db", db], cwd=tmp,
                          capture_output=True, text=True, timeout=30)
    if safe.returncode != 0:
        fail(f"bench safe: {safe.returncode} {safe.stdout} {safe.stderr}")
    assert_safe(rm, supplies)


def calibrate_serial(args, rm, tmp, supplies, refmag, link, config):
    tty = os.path.join(tmp, "refmag.tty")
    bridge = subprocess.Popen(["socat", f"pty,link={tty},raw,echo=0", f"tcp:{refmag}"])
    try:
        deadline = time.time() + 5
        while not os.path.exists(tty) and time.time() < deadline:
            time.sleep(0.05)
        cfg = dict(config)
        cfg.update({"coil": "scpi-supplies://" + ",".join(supplies),
                    "magnetometer": f"hmr2300://{link}?baud=9600&id=00", "power": "none",
                    "reference_magnetometer": f"scpi-serial://{tty}?baud=115200"})
        cfg_path = os.path.join(tmp, "bench.json")
        with open(cfg_path, "w") as f:
            json.dump(cfg, f)
        r = subprocess.run([args.bench, "calibrate-coils", "--config", cfg_path, "--db",
                            os.path.join(tmp, "bench.db"), "--settle", "0.1", "--samples", "2"],
                           cwd=tmp, capture_output=True, text=True, timeout=100)
        if r.returncode != 0:
            fail(f"calibrate-coils: {r.returncode} {r.stdout} {r.stderr}")
        out = json.loads(r.stdout)
        if out["reference"]["serial"] != "SIM-REF-0001":
            fail(f"the reference read over the serial line is {out['reference']}")
        k, sk = out["cage"]["coil_matrix_nT_per_A"], out["sigma"]["coil_matrix_nT_per_A"]
        a, sa = out["cage"]["ambient_nT"], out["sigma"]["ambient_nT"]
        for i in range(3):
            if abs(a[i] - AMBIENT[i]) > 5 * sa[i]:
                fail(f"ambient {i}: {a[i]} ± {sa[i]}, truth {AMBIENT[i]}")
            for j in range(3):
                if abs(k[i][j] - K[i][j]) > 5 * sk[i][j]:
                    fail(f"K[{i}][{j}]: {k[i][j]} ± {sk[i][j]}, truth {K[i][j]}")
        print("K:", k)
        assert_safe(rm, supplies)
    finally:
        bridge.terminate()
        bridge.wait()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bench", required=True)
    ap.add_argument("--source-dir")
    ap.add_argument("--kill", action="store_true")
    ap.add_argument("--run", action="store_true")
    ap.add_argument("--calibrate-serial", action="store_true")
    args = ap.parse_args()
    args.bench = os.path.abspath(args.bench)
    config = {"sim": {"cage": {"coil_matrix_nT_per_A": K, "ambient_nT": AMBIENT, "tau_s": TAU_S}}}
    with tempfile.TemporaryDirectory(prefix="hb-scpi-") as tmp:
        config_path = os.path.join(tmp, "sim.json")
        with open(config_path, "w") as f:
            json.dump(config, f)
        proc, line, supplies, refmag, link = start_sim(args.bench, tmp, config_path)
        try:
            rm = pyvisa.ResourceManager("@py")
            if args.kill:
                kill_run(args, rm, tmp, supplies, link, config)
            elif args.calibrate_serial:
                calibrate_serial(args, rm, tmp, supplies, refmag, link, config)
            elif args.run:
                full_run(args, rm, tmp, supplies, link, config)
            else:
                identify(rm, supplies, refmag)
                drive(rm, supplies)
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=10)
    print("ok")


if __name__ == "__main__":
    main()
