#!/usr/bin/python3
"""The HTML report in a real browser: headless Chromium (Debian's) opens a certificate's HTML
report made by a real `bench run` and must report no console error, load every figure, show
the verdict, and lay out for print without splitting a figure. Leaves a screenshot and a
print-to-PDF of the page beside the build for a person to look at."""

import argparse
import base64
import os
import subprocess
import sys
import tempfile

try:
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
except ImportError as missing:
    print(f"missing Python module ({missing}): install the Debian packages python3-selenium "
          "chromium chromium-driver (scripts/setup.sh does)")
    sys.exit(1)

CHROMIUM = "/usr/bin/chromium"
DRIVER = "/usr/bin/chromedriver"


def fail(message):
    print("html report:", message)
    sys.exit(1)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--bench", required=True)
    parser.add_argument("--source-dir", required=True)
    parser.add_argument("--artifacts", required=True)
    args = parser.parse_args()
    for path, package in ((CHROMIUM, "chromium"), (DRIVER, "chromium-driver")):
        if not os.path.exists(path):
            fail(f"{path} is missing: install the Debian package {package}")
    os.makedirs(args.artifacts, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="hb-html-") as tmp:
        recipe = open(os.path.join(args.source_dir, "recipes/quick.json")).read()
        recipe = recipe.replace('"purpose": "check"', '"purpose": "calibration"')
        open(os.path.join(tmp, "quick-cal.json"), "w").write(recipe)
        for seed in ("1", "2"):
            run = subprocess.run([args.bench, "run", "quick-cal.json", "--quiet", "--seed", seed,
                                  "--serial", "<b>DUT & 7</b>"],
                                 cwd=tmp, capture_output=True, text=True)
            if run.returncode != 0:
                fail(f"bench run exited {run.returncode}: {run.stderr}")
        html = [os.path.join(d, f) for d, _, files in os.walk(os.path.join(tmp, "reports"))
                for f in files if f.endswith(".html")]
        html.sort()
        if len(html) != 2:
            fail(f"expected 2 HTML reports, found {html}")

        options = Options()
        options.binary_location = CHROMIUM
        for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                     "--no-first-run", "--disable-background-networking",
                     "--disable-component-update", "--disable-sync", "--window-size=900,1400",
                     f"--user-data-dir={os.path.join(tmp, 'chromium')}"):
            options.add_argument(flag)
        options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
        driver = webdriver.Chrome(service=Service(DRIVER), options=options)
        try:
            driver.get("file://" + html[-1])
            errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
            if errors:
                fail(f"console errors: {errors}")
            images = driver.find_elements(By.CSS_SELECTOR, "figure img")
            if len(images) < 10:
                fail(f"only {len(images)} figures")
            broken = [i.get_attribute("alt") for i in images
                      if driver.execute_script("return arguments[0].naturalWidth", i) == 0]
            if broken:
                fail(f"figures that did not load: {broken}")
            banner = driver.find_element(By.CSS_SELECTOR, ".banner").text
            if banner not in ("PASS", "FAIL"):
                fail(f"banner says {banner!r}")
            title = driver.find_element(By.TAG_NAME, "h1").text
            if "<b>DUT & 7</b>" not in title:
                fail(f"the serial is not shown as text: {title!r}")
            if driver.find_elements(By.CSS_SELECTOR, "h1 b"):
                fail("the serial became markup")
            # A run of the simulated bench says so before anything else on the page.
            first = driver.execute_script(
                "return document.body.querySelector('p, h1, header, .banner').innerText")
            if not first.startswith("SIMULATED"):
                fail(f"the page of a simulated run starts with {first[:60]!r}")
            # On a wide screen the page uses the width: every vector of a table on one line
            # (a cell no taller than the table's lowest header cell, one line), and three figures to a
            # row, each at least a third of the width less the gaps between them.
            driver.set_window_size(1280, 2000)
            width = driver.execute_script("return document.documentElement.clientWidth")
            tall = driver.execute_script("""
                const out = [];
                for (const table of document.querySelectorAll('table:not(.facts)')) {
                  const line = Math.min(...[...table.querySelectorAll('th')].map(
                      th => th.getBoundingClientRect().height));
                  for (const td of table.querySelectorAll('td'))
                    if (td.getBoundingClientRect().height > 1.5 * line) out.push(td.innerText);
                }
                return out;""")
            if tall:
                fail(f"cells that wrap at {width} px: {tall[:5]}")
            narrow = [i.get_attribute("alt") for i in images
                      if i.get_attribute("alt") and i.size["width"] < (width - 3 * 64) / 3
                      and not i.find_element(By.XPATH, "..").get_attribute("class")]
            if narrow:
                fail(f"figures narrower than a third of {width} px: {narrow[:3]}")
            driver.set_window_size(900, 1400)
            # Print layout: a figure never straddles a page (Chromium's own PDF of the page).
            style = driver.execute_script(
                "return getComputedStyle(document.querySelector('figure')).breakInside")
            if style != "avoid":
                fail(f"figures have break-inside {style!r}")
            pdf = driver.execute_cdp_cmd("Page.printToPDF", {"printBackground": True})
            open(os.path.join(args.artifacts, "report-print.pdf"), "wb").write(
                base64.b64decode(pdf["data"]))
            driver.save_screenshot(os.path.join(args.artifacts, "report.png"))
        finally:
            driver.quit()
    print(f"html report: no console error, {len(images)} figures, banner {banner}; artifacts in "
          f"{args.artifacts}")


if __name__ == "__main__":
    main()
