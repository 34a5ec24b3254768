#!/usr/bin/python3
"""The station page in a real browser: Debian's headless Chromium driven by Selenium
(python3-selenium, chromium-driver) through the DevTools protocol.

run:   the simulated bench in process at --sim-speed: the page shows the bench's identity and
       live reading, the technician confirms the serial, starts the quick recipe (with a
       prompt in front, as a recipe that asks to mount the sensor has), answers the prompt,
       watches the progress, sees PASS and opens the report.
abort: the real drivers against `bench sim` in real time: Abort in the page during the
       sweep, then the simulator itself, read over Modbus, holds zero field, output off.
story: one truthful story at 1280 and at 390 px: the picker opens on a calibration and says
       which recipes are checks; a calibration's result card gives its certificate number;
       a second run shows no verdict of the first, keeps Abort in view, fits a phone's width,
       lists its steps done, current and next with their figures, and logs its power cycles;
       every date is ISO 8601.

Screenshots go to --artifacts. Exit status 77 (skipped) when the browser is not installed.
"""

import argparse
import json
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.request
from pathlib import Path

try:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as EC
    from selenium.webdriver.support.ui import Select, WebDriverWait
except ImportError:  # reported as a skip below
    webdriver = None

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
ARGS = argparse.Namespace()


def spawn(cmd, cwd, name):
    err = open(Path(cwd) / f"{name}.err", "wb")
    return subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=err, stdin=subprocess.DEVNULL)


def first_line(proc, timeout=20.0):
    deadline = time.monotonic() + timeout
    line = b""
    os.set_blocking(proc.stdout.fileno(), False)
    while time.monotonic() < deadline:
        chunk = proc.stdout.read(1)
        if chunk:
            if chunk == b"\n":
                return line.decode()
            line += chunk
        elif proc.poll() is not None:
            break
        else:
            time.sleep(0.01)
    return line.decode()


def stop(proc, sig=signal.SIGTERM, timeout=30):
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            return proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            return proc.wait()
    return proc.returncode


def api(url, path):
    with urllib.request.urlopen(url.rstrip("/") + path, timeout=10) as r:
        return json.load(r)


class Page:
    """One fresh headless Chromium with its own profile."""

    def __init__(self, artifacts, name):
        self.artifacts = Path(artifacts)
        self.artifacts.mkdir(parents=True, exist_ok=True)
        self.name = name
        self.profile = tempfile.mkdtemp(prefix="hb-chromium-")
        options = webdriver.ChromeOptions()
        options.binary_location = CHROMIUM
        # Headless as root; without the background-networking flags Chromium's own connections
        # are refused by a closed network and slow everything down.
        for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                     "--disable-background-networking", "--disable-component-update", "--disable-sync",
                     "--disable-dev-shm-usage", "--window-size=1280,1400",
                     f"--user-data-dir={self.profile}"):
            options.add_argument(flag)
        self.driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
        self.driver.set_page_load_timeout(30)

    def shot(self, label, whole=False):
        path = self.artifacts / f"{self.name}-{label}.png"
        if whole:
            # The whole page, not only the window (resizing takes a moment: not mid-run).
            height = self.driver.execute_script("return document.documentElement.scrollHeight")
            self.driver.set_window_size(1280, max(900, min(height + 40, 4000)))
        self.driver.save_screenshot(str(path))
        return path

    def text(self, element_id):
        return self.driver.find_element(By.ID, element_id).text

    def wait(self, condition, timeout=30, message=""):
        return WebDriverWait(self.driver, timeout, poll_frequency=0.1).until(condition, message)

    def wait_text(self, element_id, pattern, timeout=30):
        regex = re.compile(pattern)
        return self.wait(lambda d: regex.search(d.find_element(By.ID, element_id).text),
                         timeout, f"#{element_id} never matched {pattern!r}")

    def viewport(self, width, height):
        """The page at `width` × `height` CSS pixels, as a phone shows it (None: the window)."""
        if width is None:
            self.driver.execute_cdp_cmd("Emulation.clearDeviceMetricsOverride", {})
        else:
            self.driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                                        {"width": width, "height": height, "deviceScaleFactor": 1,
                                         "mobile": width < 640})

    def in_view(self, element_id):
        """Whether the element is displayed and wholly inside the viewport."""
        return self.driver.execute_script(
            "const e = document.getElementById(arguments[0]);"
            "if (!e || e.offsetParent === null) return false;"
            "const r = e.getBoundingClientRect();"
            "const w = document.documentElement.clientWidth, h = document.documentElement.clientHeight;"
            "return r.width > 0 && r.height > 0 && r.left >= 0 && r.top >= 0 && r.right <= w && r.bottom <= h;",
            element_id)

    def close(self):
        try:
            self.driver.quit()
        finally:
            shutil.rmtree(self.profile, ignore_errors=True)


class StationPage(unittest.TestCase):
    def setUp(self):
        self.dir = Path(tempfile.mkdtemp(prefix="hb-browser-"))
        (self.dir / "recipes").mkdir()
        quick = json.loads((Path(ARGS.source_dir) / "recipes/quick.json").read_text())
        shutil.copy(Path(ARGS.source_dir) / "recipes/quick.json", self.dir / "recipes/quick.json")
        # The quick recipe with the prompt a technician meets first: mount the sensor.
        quick["recipe"] = "quick-mount"
        quick["steps"].insert(0, {"prompt": {"message": "Mount the sensor <b>on the fixture</b> and close the door"}})
        (self.dir / "recipes/quick-mount.json").write_text(json.dumps(quick, indent=2))
        self.procs = []
        self.page = None

    def tearDown(self):
        if self.page:
            self.page.close()
        for p in reversed(self.procs):
            stop(p)
        if not self._outcome.result.failures and not self._outcome.result.errors:
            shutil.rmtree(self.dir, ignore_errors=True)

    def serve(self, *extra):
        cmd = [ARGS.bench, "serve", "--listen", "127.0.0.1:0", "--db", "bench.db", "--recipes", "recipes",
               "--report-dir", "reports", *extra]
        proc = spawn(cmd, self.dir, "serve")
        self.procs.append(proc)
        line = first_line(proc)
        self.assertTrue(line.startswith("serving http://"), line + (self.dir / "serve.err").read_text())
        return line.split(" ", 1)[1]

    def start_run(self, recipe, operator):
        page = self.page
        d = page.driver
        page.wait(EC.visibility_of_element_located((By.ID, "start")))
        page.wait(lambda d: any(o.get_attribute("value") == recipe
                                for o in d.find_elements(By.CSS_SELECTOR, "#recipe option")))
        Select(d.find_element(By.ID, "recipe")).select_by_value(recipe)
        page.wait_text("plan-summary", r"lab time about")
        # The serial is prefilled from the sensor; the technician confirms it.
        page.wait(lambda d: d.find_element(By.ID, "serial").get_attribute("value") == "SIM-0001",
                  message="the serial was not prefilled from the sensor")
        page.wait_text("serial-note", "Matches the serial the sensor reports")
        op = d.find_element(By.ID, "operator")
        op.clear()
        op.send_keys(operator)
        d.find_element(By.ID, "start-button").click()
        page.wait(EC.visibility_of_element_located((By.ID, "confirm-dialog")))
        self.assertEqual(page.text("confirm-serial"), "SIM-0001")
        self.assertEqual(page.text("confirm-operator"), operator)
        d.find_element(By.ID, "confirm-start").click()
        page.wait(EC.visibility_of_element_located((By.ID, "live")))

    def test_run(self):
        url = self.serve("--sim-speed", "4")
        self.page = page = Page(ARGS.artifacts, "run")
        d = page.driver
        d.get(url)
        # The bench: the simulated controller and sensor, and a live reading.
        page.wait_text("coil-identity", r"VMS-12 SIM-VMS12-0001")
        page.wait_text("mag-identity", r"SIM-0001")
        page.wait_text("coil-output", r"^off$")
        page.wait_text("feed", r"^live$")
        page.wait_text("reading-x", r"^-?\d+\.\d$")
        first = (page.text("reading-x"), page.text("reading-y"), page.text("reading-z"))
        page.wait(lambda d: (page.text("reading-x"), page.text("reading-y"), page.text("reading-z")) != first,
                  10, "the sensor's reading did not change")
        page.shot("idle")

        self.start_run("quick-mount", "Ada Lovelace")
        # The prompt: shown as text (the <b> of the recipe is not markup), answered by name.
        page.wait(EC.visibility_of_element_located((By.ID, "prompt-dialog")), 30)
        self.assertEqual(page.text("prompt-message"), "Mount the sensor <b>on the fixture</b> and close the door")
        self.assertEqual(d.find_elements(By.CSS_SELECTOR, "#prompt-message b"), [])
        self.assertEqual(d.find_element(By.ID, "prompt-operator").get_attribute("value"), "Ada Lovelace")
        page.wait_text("state-badge", r"(?i)^prompt$")
        page.shot("prompt")
        d.find_element(By.ID, "prompt-note").send_keys("sensor mounted")
        d.find_element(By.ID, "prompt-continue").click()
        page.wait(EC.invisibility_of_element_located((By.ID, "prompt-dialog")))

        # The progress advances: steps and the bar, step by step.
        seen_steps, widths = set(), []
        deadline = time.monotonic() + 60
        shot_taken = False
        while time.monotonic() < deadline:
            # One round trip for everything the loop looks at.
            now = d.execute_script(
                "const t = (id) => document.getElementById(id).textContent;"
                "return {count: t('live-step-count'), label: t('live-step-label'), phase: t('live-phase'),"
                " samples: t('live-samples'), width: document.getElementById('progress-bar').style.width,"
                " verdict: t('verdict')};")
            if now["verdict"]:
                break
            m = re.match(r"step (\d+)/(\d+)", now["count"])
            if m:
                seen_steps.add(int(m.group(1)))
            w = re.match(r"([\d.]+)%", now["width"] or "")
            if w:
                widths.append(float(w.group(1)))
            # Mid-dwell on the sweep, with readings on the plot.
            n = re.match(r"(\d+) / 20", now["samples"])
            if not shot_taken and now["label"].startswith("x = ") and now["phase"] == "acquiring" and n \
                    and int(n.group(1)) >= 8:
                # The live plot fills with this dwell's readings, spread over its time (they
                # come in batches, each after the progress that counts it).
                plotted = []
                plot_deadline = time.monotonic() + 3
                while time.monotonic() < plot_deadline:
                    plotted = d.execute_script(
                        "return station.plot.samples.map((s) => [s.t_s, s.valid, s.field_nT[0]]);")
                    if len(plotted) >= 3 and plotted[-1][0] > plotted[0][0]:
                        break
                    time.sleep(0.02)
                self.assertGreaterEqual(len(plotted), 3, plotted)
                self.assertGreater(plotted[-1][0], plotted[0][0], plotted)
                page.shot("running")
                shot_taken = True
            time.sleep(0.05)
        self.assertGreaterEqual(len(seen_steps), 6, seen_steps)
        self.assertTrue(widths and max(widths) > min(widths), widths)
        self.assertEqual(widths, sorted(widths), "the progress went back")
        self.assertTrue(shot_taken)

        page.wait_text("verdict", r"^PASS$", 60)
        self.assertIn("DUT SIM-0001", page.text("result-who"))
        rows = d.find_elements(By.CSS_SELECTOR, "#result-validation tbody tr")
        self.assertEqual(len(rows), 2)
        page.wait(lambda d: d.find_elements(By.CSS_SELECTOR, "#history-rows tr[data-run='1']"), 10)
        page.shot("result", whole=True)

        # The report, opened from its link.
        main = d.current_window_handle
        d.find_element(By.ID, "report-html").click()
        page.wait(lambda d: len(d.window_handles) > 1, 10, "the report did not open")
        d.switch_to.window([h for h in d.window_handles if h != main][0])
        page.wait(lambda d: "SIM-0001" in d.find_element(By.TAG_NAME, "body").text, 20)
        page.shot("report", whole=True)
        d.switch_to.window(main)

        # Who answered the prompt, when, is in the run's record.
        run = api(url, "/api/runs/1")
        prompts = [e["message"] for e in run["events"] if e["kind"] == "prompt"]
        self.assertEqual(len(prompts), 1, run["events"])
        self.assertRegex(prompts[0], r"answered by Ada Lovelace at \d{4}-\d\d-\d\dT.*: sensor mounted")
        self.assertEqual(run["operator"], "Ada Lovelace")

    def test_story(self):
        recipes = self.dir / "recipes"
        shutil.copy(Path(ARGS.source_dir) / "recipes/fault-matrix.json", recipes / "fault-matrix.json")
        # The quick recipe as a calibration, which earns a certificate when it completes.
        cal = json.loads((Path(ARGS.source_dir) / "recipes/quick.json").read_text())
        cal["recipe"] = "quick-cal"
        cal["purpose"] = "calibration"
        (recipes / "quick-cal.json").write_text(json.dumps(cal, indent=2))
        url = self.serve("--sim-speed", "3")
        self.page = page = Page(ARGS.artifacts, "story")
        d = page.driver
        d.get(url)
        page.wait_text("mag-identity", r"SIM-0001")

        # The picker opens on the calibration, not on the fault-injection check that sorts first,
        # and says what each recipe is for.
        page.wait(lambda d: d.find_elements(By.CSS_SELECTOR, "#recipe option"))
        self.assertEqual(Select(d.find_element(By.ID, "recipe")).first_selected_option.get_attribute("value"),
                         "quick-cal")
        page.wait_text("plan-purpose", r"^Calibration")
        options = {o.get_attribute("value"): o.text for o in d.find_elements(By.CSS_SELECTOR, "#recipe option")}
        self.assertRegex(options["quick"], r"check")
        self.assertRegex(options["fault-matrix"], r"check")
        Select(d.find_element(By.ID, "recipe")).select_by_value("quick")
        page.wait_text("plan-purpose", r"Check, not a calibration")
        page.shot("picker")

        # A first run, to its end: the result card gives the certificate number as stored.
        self.start_run("quick-cal", "Ada Lovelace")
        page.wait_text("verdict", r"^PASS$", 60)
        first = api(url, "/api/runs/1")
        self.assertTrue(first["certificate"], first)
        page.wait_text("result-certificate", re.escape(first["certificate"]))
        self.assertRegex(page.text("result-who"), r"started \d{4}-\d\d-\d\d \d\d:\d\d:\d\d UTC")
        page.wait(lambda d: d.find_elements(By.CSS_SELECTOR, "#history-rows tr[data-run='1']"), 10)
        date = d.find_element(By.CSS_SELECTOR, "#history-rows tr[data-run='1'] td:nth-child(2)").text
        self.assertRegex(date, r"^\d{4}-\d\d-\d\d \d\d:\d\d:\d\d$")
        page.shot("first-result", whole=True)
        d.set_window_size(1280, 1400)

        # The verdict words of the coming decision model, as the API will give them.
        words = d.execute_script(
            "return ['pass', 'fail', 'conditional_pass', 'conditional_fail', 'not_validated']"
            ".map((w) => { const v = verdictOf({verdict: w, status: 'completed'}); return [v.text, v.tone]; });")
        self.assertEqual(words, [["PASS", "pass"], ["FAIL", "fail"], ["CONDITIONAL PASS", "conditional"],
                                 ["CONDITIONAL FAIL", "conditional"], ["NOT VALIDATED", "none"]])

        # A second run, measuring.
        self.start_run("quick-cal", "Ada Lovelace")
        page.wait(lambda d: d.find_elements(By.CSS_SELECTOR, "#step-list li[data-state='done']")
                  and d.find_elements(By.CSS_SELECTOR, "#step-list li[data-state='current']")
                  and d.find_elements(By.CSS_SELECTOR, "#step-list li[data-state='next']"),
                  40, "the step list never showed done, current and next steps")
        page.wait(lambda d: "power-cycle" in page.text("events"), 20, "no power cycle in the events")
        for width, height in ((1280, 900), (390, 844)):
            page.viewport(width, height)
            for where in ("top", "bottom"):
                d.execute_script("window.scrollTo(0, arguments[0] === 'top' ? 0 : document.documentElement.scrollHeight);",
                                 where)
                time.sleep(0.2)
                state = d.execute_script(
                    "return {scroll: document.documentElement.scrollWidth, client: document.documentElement.clientWidth,"
                    " result: document.getElementById('result').offsetParent !== null,"
                    " verdict: document.getElementById('verdict').textContent,"
                    " live: document.getElementById('live').offsetParent !== null};")
                self.assertTrue(state["live"], state)
                self.assertFalse(state["result"], f"{width} px, {where}: the first run's result is on screen: {state}")
                self.assertNotRegex(state["verdict"], r"PASS|FAIL", state)
                if width == 390:
                    self.assertEqual(state["client"], 390, state)
                    self.assertLessEqual(state["scroll"], 390, f"the page is wider than the phone: {state}")
                self.assertTrue(page.in_view("abort-button"), f"{width} px, {where}: Abort is out of view")
            d.execute_script("window.scrollTo(0, 0);")
            time.sleep(0.2)
            page.shot(f"running-{width}")
            # The steps, scrolled to, for a look at the figures.
            d.execute_script("document.getElementById('step-list').scrollIntoView({block: 'center'});")
            time.sleep(0.2)
            page.shot(f"steps-{width}")
        page.viewport(None, None)

        # Done steps carry what they measured against their limits; the events, ISO times.
        # (Read in one script: the list is drawn again with every progress update.)
        figures = d.execute_script(
            "return [...document.querySelectorAll(\"#step-list li[data-state='done']\")]"
            ".map((li) => li.textContent).join(' | ');")
        self.assertIn("noise σ", figures)
        self.assertRegex(figures, r"readback off by \d+\.\d nT / tolerance 5\.0 nT")
        events = d.execute_script(
            "return [...document.querySelectorAll('#events li')].map((li) => li.textContent);")
        cycles = [e for e in events if "power-cycle" in e]
        self.assertTrue(cycles)
        self.assertRegex(cycles[0], r"^\d\d:\d\d:\d\d power-cycle step 0: DUT power off for 0.5 s")

        # Its own result at the end, with its own certificate and the validation in the steps.
        page.wait_text("verdict", r"^PASS$", 90)
        second = api(url, "/api/runs/2")
        self.assertNotEqual(second["certificate"], first["certificate"])
        page.wait_text("result-certificate", re.escape(second["certificate"]))
        d.find_element(By.CSS_SELECTOR, "#result-steps-box summary").click()
        page.wait_text("result-steps", r"max axis error \d+\.\d nT / limit 50 nT")
        page.shot("second-result", whole=True)
        page.viewport(390, 844)
        time.sleep(0.3)
        self.assertLessEqual(d.execute_script("return document.documentElement.scrollWidth"), 390)
        d.execute_script("document.getElementById('result').scrollIntoView();")
        time.sleep(0.2)
        page.shot("second-result-390")

    def test_abort(self):
        # `bench sim` in its own process: the real Modbus and HMR2300 drivers, in real time.
        link = str(self.dir / "hmr2300.pty")
        sim = spawn([ARGS.bench, "sim", "--coil-listen", "127.0.0.1:0", "--hmr2300-link", link], self.dir, "sim")
        self.procs.append(sim)
        ready = first_line(sim)
        m = re.search(r"coil=(\S+)", ready)
        self.assertTrue(ready.startswith("ready ") and m, ready)
        coil = m.group(1)
        url = self.serve("--coil", coil, "--mag", f"hmr2300://{link}?baud=9600&id=00", "--power", "coil-relay")
        self.page = page = Page(ARGS.artifacts, "abort")
        d = page.driver
        d.get(url)
        page.wait_text("coil-identity", r"VMS-12")
        page.wait_text("mag-identity", r"SIM-0001")
        self.start_run("quick", "Grace Hopper")
        # During the sweep, with the coils driving a field.
        page.wait(lambda d: page.text("live-step-label").startswith("x = ") and page.text("live-phase") == "acquiring",
                  40, "the sweep never started")
        page.wait_text("coil-output", r"^ON$", 5)
        time.sleep(0.5)
        d.find_element(By.ID, "abort-button").click()
        page.wait(EC.visibility_of_element_located((By.ID, "abort-dialog")))
        page.shot("confirm-abort")
        d.find_element(By.ID, "abort-confirm").click()
        page.wait_text("verdict", r"^ABORTED$", 30)
        self.assertIn("Abort by Grace Hopper", page.text("result-reason"))
        page.wait_text("coil-output", r"^off$", 10)
        page.shot("aborted", whole=True)

        # The simulator's own registers, read by a third-party Modbus client.
        from pymodbus.client import ModbusTcpClient
        host, port = re.match(r"modbus-tcp://([^:]+):(\d+)", coil).groups()
        client = ModbusTcpClient(host, port=int(port))
        self.assertTrue(client.connect())

        def registers(kind, address, count):
            read = getattr(client, kind)
            try:
                r = read(address, count, slave=1)
            except TypeError:  # pymodbus before 3.0 named it unit
                r = read(address, count, unit=1)
            self.assertFalse(r.isError(), r)
            return r.registers

        def floats(words):
            return [struct.unpack(">f", struct.pack(">HH", words[i], words[i + 1]))[0] for i in range(0, len(words), 2)]

        setpoint = floats(registers("read_holding_registers", 0, 6))
        field = floats(registers("read_input_registers", 0, 6))
        status = registers("read_input_registers", 18, 1)[0]
        client.close()
        self.assertEqual(setpoint, [0.0, 0.0, 0.0])
        self.assertEqual(status & 1, 0, f"output still on (status {status})")
        for c in field:
            self.assertLess(abs(c), 50.0, field)
        run = api(url, "/api/runs/1")
        self.assertEqual(run["status"], "aborted")
        self.assertEqual(run["events"][-1]["kind"], "safe-state")
        self.assertIn("output off", run["events"][-1]["message"])


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--bench", required=True)
    parser.add_argument("--source-dir", required=True)
    parser.add_argument("--artifacts", required=True)
    parser.add_argument("tests", nargs="*")
    args = parser.parse_args()
    ARGS.__dict__.update(vars(args))
    missing = [p for p in (CHROMIUM, CHROMEDRIVER) if not os.access(p, os.X_OK)]
    if webdriver is None or missing:
        print(f"skipped: needs chromium, chromium-driver and python3-selenium (missing: {missing or 'selenium'})")
        return 77
    names = [f"StationPage.test_{t}" for t in args.tests] or None
    suite = (unittest.defaultTestLoader.loadTestsFromNames(names, sys.modules[__name__]) if names
             else unittest.defaultTestLoader.loadTestsFromTestCase(StationPage))
    result = unittest.TextTestRunner(verbosity=2).run(suite)
    print(f"screenshots in {args.artifacts}")
    return 0 if result.wasSuccessful() else 1


if __name__ == "__main__":
    sys.exit(main())
