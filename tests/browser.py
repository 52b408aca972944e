"""The system's headless Chromium, driven by Selenium, looking at a report page.

Debian's ``chromium`` and ``chromium-driver`` packages (``.ci/run`` installs them);
the browser is never downloaded. Where either is missing the test is skipped,
naming what is missing."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest

CHROMIUM = ("/usr/bin/chromium", "chromium", "chromium-browser")
DRIVER = ("/usr/bin/chromedriver", "chromedriver")

# The checks run in the page: what loaded, what the tables hold.
PAGE_FIGURES = """
return {
  images: Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, i.naturalWidth]),
  tables: Array.from(document.querySelectorAll('table')).map(t => t.tBodies[0] ? t.tBodies[0].rows.length : 0),
  title: document.title,
};
"""


def _which(names) -> str | None:
    for n in names:
        p = shutil.which(n)
        if p:
            return p
    return None


def look(page: Path) -> dict:
    """Open ``page`` (a file) in headless Chromium once it has loaded; returns
    ``images`` ([src, complete, naturalWidth px]), ``tables`` (body rows each) and ``title``."""
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        pytest.skip("selenium is not installed")
    browser, driver_path = _which(CHROMIUM), _which(DRIVER)
    if browser is None or driver_path is None:
        pytest.skip("no system Chromium/ChromeDriver (apt-get install chromium chromium-driver)")
    opts = webdriver.ChromeOptions()
    opts.binary_location = browser
    profile = tempfile.mkdtemp(prefix="chromium-")
    # The machine's network is closed: no background connections, no first-run work.
    for a in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        f"--user-data-dir={profile}",
    ):
        opts.add_argument(a)
    drv = webdriver.Chrome(service=Service(executable_path=driver_path), options=opts)
    try:
        drv.set_page_load_timeout(60)
        drv.get(Path(page).resolve().as_uri())  # returns after the load event: images done
        return drv.execute_script(PAGE_FIGURES)
    finally:
        drv.quit()
        shutil.rmtree(profile, ignore_errors=True)


def assert_page_complete(page: Path, min_images: int, min_tables: int) -> dict:
    """Every image on ``page`` loaded with a width, and at least ``min_tables`` tables have rows."""
    seen = look(page)
    imgs = seen["images"]
    assert len(imgs) >= min_images, seen
    broken = [src for src, complete, width in imgs if not complete or not width]
    assert not broken, f"images that did not load: {broken}"
    assert sum(1 for n in seen["tables"] if n > 0) >= min_tables, seen
    return seen
