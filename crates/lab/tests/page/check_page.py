#!/usr/bin/env python3
"""Open hexafly report pages in headless Chromium and check them.

Usage: check_page.py DIR [DIR ...]   (each DIR holds an index.html written by
`hexafly reproduce` or `hexafly run`)

For every page: it loads with no console error (Chromium's browser log at
level SEVERE, which includes failed loads of images and other resources),
every <img> is loaded and has a size, every local link names a file that
exists, every in-page link names an id on the page, and the page shows a
metrics table and the parameters it was made with. Before the real pages it
checks itself on a copy of the first page with one figure removed and a
script error added, and fails unless it notices both, so that it cannot pass
by checking nothing.

Needs Debian's `chromium`, `chromium-driver` and `python3-selenium`
(`.ci/run` installs them). Exit status 0 when every page passes.
"""

import os
import re
import shutil
import sys
import tempfile
from urllib.parse import unquote, urlparse

from selenium import webdriver
from selenium.webdriver.chrome.service import Service


def browser():
    opts = webdriver.ChromeOptions()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1200,900"):
        opts.add_argument(a)
    opts.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    service = Service(executable_path=shutil.which("chromedriver") or "/usr/bin/chromedriver")
    return webdriver.Chrome(service=service, options=opts)


def problems(driver, folder):
    """Everything wrong with folder/index.html, as a list of strings."""
    out = []
    page = os.path.join(os.path.abspath(folder), "index.html")
    if not os.path.isfile(page):
        return [f"{page}: no such file"]
    driver.get("file://" + page)
    # Wait until every image has finished loading (or failed).
    driver.set_script_timeout(30)
    driver.execute_async_script(
        "const done = arguments[arguments.length - 1];"
        "Promise.all([...document.images].map(i => i.complete ? 0 :"
        " new Promise(r => { i.onload = r; i.onerror = r; }))).then(() => done(0));"
    )
    for entry in driver.get_log("browser"):
        if entry.get("level") == "SEVERE":
            out.append(f"console error: {entry.get('message')}")
    images = driver.execute_script(
        "return [...document.images].map(i => [i.getAttribute('src'), i.complete, i.naturalWidth, i.naturalHeight]);"
    )
    if not images:
        out.append("the page has no figures")
    for src, complete, w, h in images:
        if not complete or w == 0 or h == 0:
            out.append(f"figure {src} did not load")
    ids = set(driver.execute_script("return [...document.querySelectorAll('[id]')].map(e => e.id);"))
    links = driver.execute_script("return [...document.links].map(a => a.getAttribute('href'));")
    for href in links:
        if href.startswith("#"):
            if unquote(href[1:]) not in ids:
                out.append(f"in-page link {href} names no id")
            continue
        u = urlparse(href)
        if u.scheme in ("http", "https"):
            continue
        target = os.path.join(os.path.dirname(page), unquote(u.path))
        if not os.path.isfile(target):
            out.append(f"link {href} names no file")
    if not any(h.endswith(".json") for h in links) or not any(h.endswith(".csv") for h in links):
        out.append("the page links no JSON or no CSV")
    text = driver.execute_script("return document.body.innerText;")
    for needed in ("Metrics", "What the metrics mean", "Parameters", "commit", "Made by"):
        if needed not in text:
            out.append(f"the page does not show `{needed}`")
    if not driver.execute_script("return document.querySelectorAll('td.best').length;"):
        out.append("no best value is highlighted")
    if "g-controller" in text and any(c in text for c in ("pid-paper", "pid-tuned", "px4")) and "Verdict:" not in text:
        out.append("the page compares the G-controller with a baseline but gives no verdict line")
    return out


def legend_colours(folder):
    """{controller: {colour}} from the legends of folder's per-controller figures."""
    found = {}
    for f in sorted(os.listdir(folder)):
        if not f.endswith(("-altitude.svg", "-error.svg", "-collective.svg")):
            continue
        with open(os.path.join(folder, f), encoding="utf-8") as fh:
            svg = fh.read()
        for m in re.finditer(r"<text[^>]*>\s*([a-z0-9][a-z0-9-]*)\s*</text>", svg):
            strokes = re.findall(r'stroke="(#[0-9A-Fa-f]{6})"', svg[max(0, m.start() - 600) : m.start()])
            if strokes and m.group(1) != "reference":
                found.setdefault(m.group(1), set()).add(strokes[-1].upper())
    return found


def one_colour_per_controller(folders):
    """Every controller has one colour in every figure of every page."""
    seen = {}
    for folder in folders:
        for name, cs in legend_colours(folder).items():
            seen.setdefault(name, set()).update(cs)
    return [f"{name} is drawn in {sorted(cs)}" for name, cs in sorted(seen.items()) if len(cs) > 1]


def self_check(driver, folder):
    """The checker must notice a missing figure and a script error."""
    with tempfile.TemporaryDirectory() as tmp:
        broken = os.path.join(tmp, "broken")
        shutil.copytree(folder, broken)
        svgs = sorted(f for f in os.listdir(broken) if f.endswith(".svg"))
        os.remove(os.path.join(broken, svgs[0]))
        page = os.path.join(broken, "index.html")
        with open(page, encoding="utf-8") as f:
            html = f.read()
        with open(page, "w", encoding="utf-8") as f:
            f.write(html.replace("</body>", "<script>undefinedFunction();</script></body>"))
        found = problems(driver, broken)
        missing_seen = any(svgs[0] in p for p in found)
        error_seen = any("undefinedFunction" in p for p in found)
        if not (missing_seen and error_seen):
            sys.exit(f"self-check failed: removed {svgs[0]} and added a script error, but saw only {found}")


def main(folders):
    if not folders:
        sys.exit(__doc__)
    driver = browser()
    failed = False
    try:
        self_check(driver, folders[0])
        for folder in folders:
            found = problems(driver, folder)
            if found:
                failed = True
                print(f"{folder}/index.html:")
                for p in found:
                    print(f"  {p}")
            else:
                print(f"{folder}/index.html: loads with no console error, every figure and link present")
        clash = one_colour_per_controller(folders)
        if clash:
            failed = True
            print("colours across the pages: " + "; ".join(clash))
        else:
            print(f"one colour per controller across {len(folders)} page(s)")
    finally:
        driver.quit()
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main(sys.argv[1:])
