"""The web page in a real browser (headless Chromium driven by Selenium) against a live
`slimloc serve`: upload lund_door with its model (and four Sacré-Cœur photos, so the place is a
real answer), run a greedy reduction, open the version, localize DSC_0006.JPG and read the place
and see its camera on the place's top view.

Screenshots of every section at 1280x800 and of two at phone size are written to
``$SLIMLOC_SCREENSHOTS`` (default: the test's tmp_path) as the test's artifacts. The browser
comes from Debian (`chromium`, `chromium-driver`; `.ci/run` installs them): Selenium is pointed
at /usr/bin/chromedriver and never downloads one.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
import zipfile
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from PIL import Image

from app.config import Settings
from tests.backends import REPO_ROOT, service_absent, settings_env
from tests.sfm_cache import colmap_model, dataset_images

pytestmark = pytest.mark.slow

WAIT_S = 300
DESKTOP = (1280, 800)
PHONE = (390, 844)
SACRE_COEUR_IMAGES = 4


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture(scope="module")
def web_settings(tmp_path_factory) -> Settings:
    root = tmp_path_factory.mktemp("web")
    return Settings(data_dir=root / "data", workers=2, heartbeat_interval_s=0.5)


@pytest.fixture(scope="module")
def api_key(web_settings: Settings) -> str:
    """A write key in the server's database: the server keeps AUTH=required, its default."""
    from app.db import get_engine, migrate, session_factory
    from app.services.keys import create_key

    migrate(web_settings.database_url)
    with session_factory(get_engine(web_settings.database_url))() as session:
        return create_key(session=session, scope="write", name="web-test")[1]


@pytest.fixture(scope="module")
def live_server(web_settings: Settings, api_key: str) -> Iterator[str]:
    """`slimloc serve` on a free port with its embedded workers; yields its base URL."""
    settings = web_settings
    root = settings.data_dir.parent
    port = _free_port()
    log = root / "serve.log"
    process = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--workers", "2"],
        cwd=REPO_ROOT,
        env=settings_env(settings),
        stdout=open(log, "ab"),  # noqa: SIM115 -- owned by the child
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            assert process.poll() is None, log.read_text()
            try:
                if httpx.get(f"{base}/healthz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert time.monotonic() < deadline, log.read_text()
            time.sleep(0.2)
        yield base
    finally:
        os.killpg(process.pid, 15)
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, 9)
            process.wait()


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    """Headless Chromium from Debian; skipped without it (.ci/run installs it where a package
    mirror is reachable, and says so when none is)."""
    chromium, chromedriver = shutil.which("chromium"), shutil.which("chromedriver")
    if chromium is None or chromedriver is None:
        pytest.skip(
            "chromium and chromedriver are not installed (apt-get install chromium chromium-driver)"
        )
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        service_absent("selenium is not installed (pip install -e '.[test]')")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for argument in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu"):
        options.add_argument(argument)
    options.add_argument(f"--window-size={DESKTOP[0]},{DESKTOP[1]}")
    # The requests' headers, to see the API key go out (DevTools network events).
    options.set_capability("goog:loggingPrefs", {"performance": "ALL"})
    # Both paths given: Selenium Manager has nothing to look up or download.
    driver = webdriver.Chrome(service=Service(executable_path=chromedriver), options=options)
    driver.set_page_load_timeout(60)
    try:
        yield driver
    finally:
        driver.quit()


@pytest.fixture(scope="module")
def screenshots(tmp_path_factory) -> Path:
    folder = os.environ.get("SLIMLOC_SCREENSHOTS")
    path = Path(folder) if folder else tmp_path_factory.mktemp("screenshots")
    path.mkdir(parents=True, exist_ok=True)
    return path


@pytest.fixture(scope="module")
def landmarks_zip(shared_datasets: Path, test_cache: Path, tmp_path_factory) -> Path:
    """lund_door's 12 photos with their COLMAP model (pycolmap, cached) and 4 downscaled
    Sacré-Cœur photos, one folder per place: what the README's walk-through uploads."""
    model = colmap_model(shared_datasets, test_cache, "lund_door")
    path = tmp_path_factory.mktemp("upload") / "landmarks.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as archive:
        for item in sorted(model.iterdir()):
            if item.suffix in (".bin", ".db"):
                archive.write(item, f"model/{item.name}", zipfile.ZIP_DEFLATED)
        lund = shared_datasets / "lund_door" / "images"
        for name in dataset_images(shared_datasets, "lund_door"):
            archive.write(lund / name, f"lund_door/{name}")
        sacre = shared_datasets / "sacre_coeur" / "images"
        for name in dataset_images(shared_datasets, "sacre_coeur")[:SACRE_COEUR_IMAGES]:
            with Image.open(sacre / name) as image:
                image.thumbnail((640, 640))
                small = path.parent / name
                image.convert("RGB").save(small, quality=90)
            archive.write(small, f"sacre_coeur/{name}")
    return path


@pytest.fixture(scope="module")
def queries_zip(shared_datasets: Path, tmp_path_factory) -> Path:
    """Two lund_door photos as evaluation queries (their folder is their expected place)."""
    path = tmp_path_factory.mktemp("queries") / "queries.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as archive:
        for name in ("DSC_0006.JPG", "DSC_0009.JPG"):
            archive.write(shared_datasets / "lund_door" / "images" / name, f"lund_door/{name}")
    return path


def _wait(driver, condition, message: str, timeout: float = WAIT_S):
    from selenium.common.exceptions import StaleElementReferenceException
    from selenium.webdriver.support.ui import WebDriverWait

    # The page re-renders its job tables while it polls: an element read meanwhile is stale.
    wait = WebDriverWait(
        driver, timeout, poll_frequency=0.3, ignored_exceptions=(StaleElementReferenceException,)
    )
    return wait.until(condition, message)


def _text(driver, selector: str) -> str:
    from selenium.webdriver.common.by import By

    elements = driver.find_elements(By.CSS_SELECTOR, selector)
    return elements[0].text if elements else ""


def _shoot(driver, screenshots: Path, name: str, size: tuple[int, int] = DESKTOP) -> Path:
    driver.set_window_size(*size)
    time.sleep(0.3)
    path = screenshots / f"{name}-{size[0]}x{size[1]}.png"
    assert driver.save_screenshot(str(path)), path
    driver.set_window_size(*DESKTOP)
    return path


def _open(driver, base: str, section: str) -> None:
    from selenium.webdriver.common.by import By

    driver.find_element(By.CSS_SELECTOR, f'nav a[href="#{section}"]').click()
    _wait(driver, lambda d: d.find_element(By.ID, section).is_displayed(), section, 10)


def _api_request_headers(driver) -> list[tuple[str, dict[str, str]]]:
    """(path, headers) of the API requests the page sent since the last call."""
    import json
    from urllib.parse import urlsplit

    sent = []
    for entry in driver.get_log("performance"):
        message = json.loads(entry["message"])["message"]
        if message["method"] != "Network.requestWillBeSent":
            continue
        request = message["params"]["request"]
        if not request["url"].startswith("http"):
            continue  # blob: URLs of images already fetched, local to the page
        path = urlsplit(request["url"]).path
        if not path.startswith("/web/") and path != "/":
            sent.append((path, {k.lower(): v for k, v in request["headers"].items()}))
    return sent


UNLABELLED_CONTROLS = """
return [...document.querySelectorAll('input, select, textarea, button')]
  .filter((c) => !(c.labels && c.labels.length) && !c.getAttribute('aria-label')
                 && !(c.tagName === 'BUTTON' && c.textContent.trim()))
  .map((c) => c.outerHTML.slice(0, 120));
"""


def test_upload_reduce_and_localize_in_the_browser(
    live_server: str,
    api_key: str,
    browser,
    landmarks_zip: Path,
    queries_zip: Path,
    shared_datasets: Path,
    screenshots: Path,
) -> None:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support.ui import Select

    driver = browser
    driver.get(f"{live_server}/")
    assert driver.title == "slimloc"
    _wait(driver, lambda d: d.find_element(By.ID, "datasets").is_displayed(), "page", 20)
    assert driver.execute_script(UNLABELLED_CONTROLS) == []
    # No key typed yet: the requests go out bare (and the service answers 401).
    sent = _api_request_headers(driver)
    assert sent and all("authorization" not in headers for _, headers in sent)

    # Keyboard: the sections are reachable by Tab and Enter alone.
    body = driver.find_element(By.TAG_NAME, "body")
    body.send_keys(Keys.TAB)  # the first link of the navigation
    for _ in range(3):
        driver.switch_to.active_element.send_keys(Keys.TAB)
    focused = driver.switch_to.active_element
    assert focused.get_attribute("href").endswith("#localize")
    focused.send_keys(Keys.ENTER)
    _wait(driver, lambda d: d.find_element(By.ID, "localize").is_displayed(), "keyboard", 10)
    assert not driver.find_element(By.ID, "datasets").is_displayed()

    # The key typed once: every API request of the tab carries it from now on (checked at the
    # end), kept in sessionStorage only.
    driver.find_element(By.ID, "api-key").send_keys(api_key, Keys.TAB)
    _wait(
        driver,
        lambda d: any(path == "/datasets" for path, _ in _api_request_headers(d)),
        "requests with the key",
        20,
    )

    # Datasets: upload with the progress bar, then the index job's live status.
    _open(driver, live_server, "datasets")
    driver.find_element(By.ID, "upload-archive").send_keys(str(landmarks_zip))
    driver.find_element(By.ID, "upload-name").send_keys("landmarks")
    driver.find_element(By.ID, "upload-vocab").send_keys("256")
    driver.find_element(By.CSS_SELECTOR, "#upload-form button[type=submit]").click()
    _wait(driver, lambda d: "uploaded" in _text(d, "#upload-status"), "upload", 60)
    assert driver.find_element(By.ID, "upload-progress").get_attribute("value") == "1"
    _shoot(driver, screenshots, "1-datasets-indexing")
    _wait(
        driver,
        lambda d: _text(d, "#dataset-table tbody tr td.status") == "succeeded",
        "indexing",
    )
    row = _text(driver, "#dataset-table tbody tr")
    assert "lund_door (12)" in row and f"sacre_coeur ({SACRE_COEUR_IMAGES})" in row
    _shoot(driver, screenshots, "1-datasets")
    _shoot(driver, screenshots, "1-datasets", PHONE)

    # Reductions: the API's own validation message next to its field, then a greedy run.
    _open(driver, live_server, "reductions")
    _wait(driver, lambda d: d.find_element(By.ID, "reduction-dataset").get_attribute("value"), "ds")
    driver.find_element(By.ID, "reduction-database").send_keys("landmarks")
    Select(driver.find_element(By.ID, "reduction-kind")).select_by_value("keyframes")
    Select(driver.find_element(By.ID, "reduction-method")).select_by_value("greedy")
    threshold = driver.find_element(By.ID, "param-threshold")
    threshold.send_keys("2")
    driver.find_element(By.CSS_SELECTOR, "#reduction-form button[type=submit]").click()
    field_error = '[data-field="params.threshold"] .error'
    _wait(driver, lambda d: "tf-idf similarity is in [0, 1]" in _text(d, field_error), "422", 20)
    assert threshold.get_attribute("aria-invalid") == "true"
    _shoot(driver, screenshots, "2-reductions-invalid")
    threshold.clear()
    driver.find_element(By.CSS_SELECTOR, "#reduction-form button[type=submit]").click()
    _wait(driver, lambda d: _text(d, field_error) == "", "error cleared", 20)
    _wait(
        driver,
        lambda d: _text(d, "#reduction-table tbody tr td.status") == "succeeded",
        "reduction",
    )
    assert "landmarks v1" in _text(driver, "#reduction-table tbody tr")
    # A second version to compare with: points by greedy K-cover, b = 50.
    Select(driver.find_element(By.ID, "reduction-kind")).select_by_value("points")
    driver.find_element(By.ID, "param-min-points").send_keys("50")
    driver.find_element(By.CSS_SELECTOR, "#reduction-form button[type=submit]").click()
    _wait(
        driver,
        lambda d: (
            [c.text for c in d.find_elements(By.CSS_SELECTOR, "#reduction-table td.status")]
            == ["succeeded", "succeeded"]
        ),
        "second reduction",
    )
    _shoot(driver, screenshots, "2-reductions")

    # Cancel: three slow point ILPs (Eq. (4), co-occurrence) for two workers, so one waits
    # queued while two run; each row's Cancel button stops its job, queued or running.
    database_field = driver.find_element(By.ID, "reduction-database")
    database_field.clear()
    database_field.send_keys("scratch")
    Select(driver.find_element(By.ID, "reduction-method")).select_by_value("ilp")
    for field_id, value in (("param-min-points", "300"), ("param-cooccurrence", "1")):
        driver.find_element(By.ID, field_id).clear()
        driver.find_element(By.ID, field_id).send_keys(value)
    driver.find_element(By.ID, "param-time").send_keys("300")
    for _ in range(3):
        driver.find_element(By.CSS_SELECTOR, "#reduction-form button[type=submit]").click()
        time.sleep(0.3)
    scratch_statuses = (
        "return [...document.querySelectorAll('#reduction-table tbody tr')]"
        ".filter(r => r.cells[0].textContent === 'scratch')"
        ".map(r => r.querySelector('td.status').textContent)"
    )
    _wait(driver, lambda d: len(d.execute_script(scratch_statuses)) == 3, "three jobs", 30)
    assert "queued" in driver.execute_script(scratch_statuses) or "running" in (
        driver.execute_script(scratch_statuses)
    )
    _shoot(driver, screenshots, "2-reductions-to-cancel")
    scratch_ids = driver.execute_script(
        "return [...document.querySelectorAll('#reduction-table tbody tr')]"
        ".filter(r => r.cells[0].textContent === 'scratch').map(r => r.dataset.id)"
    )
    for job_id in scratch_ids:
        # Clicked from the page itself: the table is re-rendered while it polls.
        driver.execute_script(
            "document.querySelector(`#reduction-table tr[data-id='${arguments[0]}'] button`)"
            ".click()",
            job_id,
        )
        time.sleep(0.5)
    # A running ILP stops at its next poll of the cancel flag (within seconds).
    _wait(
        driver,
        lambda d: d.execute_script(scratch_statuses) == ["cancelled"] * 3,
        "cancelled",
        90,
    )
    _shoot(driver, screenshots, "2-reductions-cancelled")

    # Databases: the version's row with its statistics, its preview loaded.
    _open(driver, live_server, "databases")
    _wait(
        driver, lambda d: d.find_elements(By.CSS_SELECTOR, "#version-table tr[data-version]"), "v"
    )
    _wait(
        driver,
        lambda d: d.find_elements(By.CSS_SELECTOR, '#version-table tr[data-version="2"]'),
        "v2",
    )
    version_row = _text(driver, '#version-table tr[data-version="1"]')
    first = httpx.get(
        f"{live_server}/databases/landmarks/versions/1",
        headers={"Authorization": f"Bearer {api_key}"},
        timeout=10,
    ).json()["statistics"]
    kept = f"{first['before']['images']} → {first['after']['images']}"
    assert "keyframes, greedy" in version_row and kept in version_row
    assert "points, greedy" in _text(driver, '#version-table tr[data-version="2"]')
    Select(driver.find_element(By.ID, "compare-b")).select_by_value("2")
    _wait(driver, lambda d: "v2: points by greedy" in _text(d, "#compare"), "compare", 30)
    _wait(
        driver,
        lambda d: d.execute_script(
            "const i = document.querySelector('#version-table img');"
            "return i && i.complete && i.naturalWidth > 0;"
        ),
        "preview",
        120,
    )
    _shoot(driver, screenshots, "3-databases")
    driver.execute_script("document.getElementById('compare').scrollIntoView()")
    _shoot(driver, screenshots, "3-databases-side-by-side")

    # Localize: the place, the matched photo with the inliers drawn.
    _open(driver, live_server, "localize")
    Select(driver.find_element(By.ID, "localize-version")).select_by_value("1")
    query = shared_datasets / "lund_door" / "images" / "DSC_0006.JPG"
    driver.find_element(By.ID, "localize-photo").send_keys(str(query))
    _wait(driver, lambda d: _text(d, "#localize-place") not in ("",), "localize", 120)
    assert _text(driver, "#localize-place") == "lund_door"
    _wait(driver, lambda d: d.find_element(By.ID, "match-figure").is_displayed(), "figure", 60)
    caption = _text(driver, "#match-caption")
    assert "inlier matches drawn" in caption and "lund_door/" in caption
    # The keyframes' submodel registers the photo: its camera is drawn on the place's top view.
    assert "camera at (" in _text(driver, "#localize-answer")
    _wait(driver, lambda d: d.find_element(By.ID, "topview-figure").is_displayed(), "top", 60)
    assert "this photo's camera at (" in _text(driver, "#topview-caption")
    assert "lund_door from above" in _text(driver, "#topview-caption")
    _shoot(driver, screenshots, "4-localize")
    _shoot(driver, screenshots, "4-localize", PHONE)
    driver.execute_script("document.getElementById('match-figure').scrollIntoView()")
    _shoot(driver, screenshots, "4-localize-matches")
    driver.execute_script("document.getElementById('topview-figure').scrollIntoView()")
    _shoot(driver, screenshots, "4-localize-top-view")

    # No answer: a photo of a place the database does not hold shows the API's reason.
    elsewhere = shared_datasets / "sceaux_castle" / "images"
    driver.find_element(By.ID, "localize-photo").send_keys(str(sorted(elsewhere.iterdir())[0]))
    _wait(driver, lambda d: d.find_elements(By.ID, "localize-reason"), "no answer", 120)
    reason = _text(driver, "#localize-reason")
    assert reason.startswith("Why: ") and "inliers" in reason, reason
    assert _text(driver, "#localize-place") == "not recognized", reason
    _shoot(driver, screenshots, "4-localize-no-answer")

    # Evaluations: two lund_door photos as queries against v1, the report with its charts.
    _open(driver, live_server, "evaluations")
    _wait(driver, lambda d: d.find_elements(By.CSS_SELECTOR, "#evaluation-versions input"), "ev")
    driver.find_element(By.ID, "evaluation-archive").send_keys(str(queries_zip))
    driver.find_element(By.CSS_SELECTOR, '#evaluation-versions input[value="landmarks:1"]').click()
    driver.find_element(By.CSS_SELECTOR, "#evaluation-form button[type=submit]").click()
    _wait(
        driver,
        lambda d: _text(d, "#evaluation-table tbody tr td.status") == "succeeded",
        "evaluation",
    )
    # Clicked from the page itself: the row may be re-rendered between a find and a click.
    driver.execute_script("document.querySelector('#evaluation-table tbody button').click()")
    _wait(driver, lambda d: d.find_elements(By.CSS_SELECTOR, "#evaluation-report svg"), "report")
    report_row = _text(driver, "#evaluation-report tbody tr")
    # landmarks v1, its images and points (the reconstruction's count varies by a few between
    # machines: read from the API), its size, then 2 correct, 0 wrong, 0 not localized.
    images, points = first["after"]["images"], first["after"]["points"]
    assert report_row.startswith(f"landmarks v1 {images} {points} ") and " 2 0 0 " in report_row
    _shoot(driver, screenshots, "5-evaluations")
    assert driver.execute_script(UNLABELLED_CONTROLS) == []

    # API keys: since the key was typed, every API request carried it; it lives in this tab's
    # sessionStorage only.
    driver.find_element(By.CSS_SELECTOR, 'nav a[href="#databases"]').click()
    time.sleep(1.5)
    sent = _api_request_headers(driver)
    bare = [(path, h) for path, h in sent if h.get("authorization") != f"Bearer {api_key}"]
    assert sent and not bare, bare
    assert driver.execute_script("return sessionStorage.getItem('slimloc.apiKey')") == api_key
    assert driver.execute_script("return localStorage.length + document.cookie.length") == 0
    assert _text(driver, '#version-table tr[data-version="2"]')
