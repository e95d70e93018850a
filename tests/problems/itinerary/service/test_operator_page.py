"""The operator page in a real headless browser (Debian's chromium through selenium).

A real uvicorn server on a free loopback port serves the page; the browser loads it,
sets start, destination and one mandatory node by clicking their circles on the SVG,
presses Solve, and must draw the itinerary the API answers for the same mission.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import socket
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("fastapi", reason="the serve extra is not installed: pip install "
                                      "'maneuver[serve]'")
pytest.importorskip("uvicorn", reason="the serve extra is not installed: pip install "
                                      "'maneuver[serve]'")
pytest.importorskip("selenium", reason="selenium not installed: pip install selenium")

import httpx
import uvicorn
from selenium import webdriver
from selenium.webdriver.chrome.service import Service as ChromeService
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import WebDriverWait

from maneuver.problems.itinerary.maps.examples import example_map
from maneuver.problems.itinerary.service.app import create_app
from maneuver.problems.itinerary.service.settings import Settings

WAIT_SECONDS = 20


def _browser_paths() -> tuple[str, str]:
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    if chromium is None:
        pytest.skip("chromium not installed: apt-get install chromium chromium-driver")
    if driver is None:
        pytest.skip("chromedriver not installed: apt-get install chromium-driver")
    return chromium, driver


@contextlib.contextmanager
def _serving(path: Path) -> Iterator[str]:
    """uvicorn in a thread on a free port, serving ``path``; the base URL."""
    app = create_app(Settings(graphs=(path,), pool="thread", workers=1))
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    config = uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning",
                            lifespan="on")
    instance = uvicorn.Server(config)
    thread = threading.Thread(target=instance.run, daemon=True)
    thread.start()
    waited = 0.0
    while not instance.started and waited < WAIT_SECONDS:
        time.sleep(0.05)
        waited += 0.05
    assert instance.started, "uvicorn did not start"
    yield f"http://127.0.0.1:{port}"
    instance.should_exit = True
    thread.join(WAIT_SECONDS)




@pytest.fixture(scope="module")
def server(graph_file: Path) -> Iterator[str]:
    """The 40-node graph served; the base URL."""
    with _serving(graph_file) as url:
        yield url


@pytest.fixture(scope="module")
def browser() -> Iterator[webdriver.Chrome]:
    chromium, driver = _browser_paths()
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    profile = tempfile.TemporaryDirectory(prefix="maneuver-chromium-")
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run", "--window-size=1200,900",
                 f"--user-data-dir={profile.name}"):
        options.add_argument(flag)
    chrome = webdriver.Chrome(service=ChromeService(executable_path=driver), options=options)
    chrome.set_page_load_timeout(WAIT_SECONDS)
    try:
        yield chrome
    finally:
        chrome.quit()
        profile.cleanup()


def _click_node(chrome: webdriver.Chrome, node: int) -> None:
    circle = chrome.find_element(By.CSS_SELECTOR, f'circle.node[data-id="{node}"]')
    ActionChains(chrome).move_to_element(circle).click().perform()


def test_a_mission_set_by_clicks_is_solved_and_drawn(server: str,
                                                     browser: webdriver.Chrome) -> None:
    start, dest, mandatory = 0, 1, 5
    expected = httpx.post(f"{server}/v1/itinerary",
                          json={"start": start, "dest": dest, "mandatory": [mandatory]},
                          timeout=WAIT_SECONDS).json()
    browser.get(server + "/")
    WebDriverWait(browser, WAIT_SECONDS).until(
        lambda b: b.find_element(By.TAG_NAME, "body").get_attribute("data-ready") == "true")
    circles = browser.find_elements(By.CSS_SELECTOR, "circle.node")
    assert len(circles) == 40
    # the order of clicks sets start, then destination, then mandatory nodes
    for node in (start, dest, mandatory):
        _click_node(browser, node)
    assert browser.find_element(By.ID, "start_id").text == str(start)
    assert browser.find_element(By.ID, "dest_id").text == str(dest)
    assert browser.find_element(By.ID, "mandatory_ids").text == str(mandatory)
    marked = browser.find_element(By.CSS_SELECTOR, f'circle.node[data-id="{mandatory}"]')
    assert "mandatory" in marked.get_attribute("class")
    browser.find_element(By.ID, "solve").click()
    line = WebDriverWait(browser, WAIT_SECONDS).until(
        lambda b: b.find_element(By.ID, "itinerary")
        if b.find_element(By.ID, "itinerary").get_attribute("data-path") else False)
    assert json.loads(line.get_attribute("data-path")) == expected["solution"]["path"]
    points = line.get_attribute("points").split()
    assert len(points) == len(expected["solution"]["path"])
    assert browser.find_element(By.ID, "status").text == "optimal"
    assert float(browser.find_element(By.ID, "cost").text) == pytest.approx(
        expected["objective"])
    assert browser.find_element(By.ID, "time").text.endswith("ms")


def test_a_node_excluded_by_click_is_avoided(server: str, browser: webdriver.Chrome) -> None:
    """The operator forbids a node on the best walk: the page sends it as an excluded
    node and draws the API's answer for that constrained mission."""
    start, dest, mandatory = 0, 1, 5
    free = httpx.post(f"{server}/v1/itinerary", timeout=WAIT_SECONDS,
                      json={"start": start, "dest": dest, "mandatory": [mandatory]}).json()
    inner = [v for v in free["solution"]["path"][1:-1] if v != mandatory]
    assert inner, "the free walk passes through another node"
    banned = inner[0]
    expected = httpx.post(f"{server}/v1/itinerary", timeout=WAIT_SECONDS,
                          json={"start": start, "dest": dest, "mandatory": [mandatory],
                                "excluded_nodes": [banned]}).json()
    assert banned not in expected["solution"]["path"]
    browser.get(server + "/")
    WebDriverWait(browser, WAIT_SECONDS).until(
        lambda b: b.find_element(By.TAG_NAME, "body").get_attribute("data-ready") == "true")
    for node in (start, dest, mandatory):
        _click_node(browser, node)
    browser.find_element(By.CSS_SELECTOR, 'input[name=mode][value="excluded"]').click()
    _click_node(browser, banned)
    assert browser.find_element(By.ID, "excluded_ids").text == str(banned)
    browser.find_element(By.ID, "solve").click()
    line = WebDriverWait(browser, WAIT_SECONDS).until(
        lambda b: b.find_element(By.ID, "itinerary")
        if b.find_element(By.ID, "itinerary").get_attribute("data-path") else False)
    assert json.loads(line.get_attribute("data-path")) == expected["solution"]["path"]


DEM = example_map("fort-worth-dem.tif")  # shipped with the package


def test_a_terrain_graph_shows_its_relief_and_the_walks_slopes(
        browser: webdriver.Chrome, tmp_path: Path) -> None:
    pytest.importorskip("rasterio", reason="elevation models need the terrain extra")
    from maneuver.cli.main import main

    graph = tmp_path / "hills.json"
    assert main(["import", str(DEM), str(graph), "--step", "30"]) == 0
    with _serving(graph) as url:
        nodes = httpx.get(f"{url}/v1/graphs/hills", timeout=WAIT_SECONDS).json()["nodes"]
        start, dest = nodes[0]["id"], nodes[-1]["id"]
        expected = httpx.post(f"{url}/v1/itinerary", timeout=WAIT_SECONDS,
                              json={"start": start, "dest": dest}).json()
        browser.get(url + "/")
        WebDriverWait(browser, WAIT_SECONDS).until(
            lambda b: b.find_element(By.TAG_NAME, "body").get_attribute("data-ready") == "true")
        image = browser.find_element(By.CSS_SELECTOR, "#relief image")
        assert image.get_attribute("href").endswith("/v1/graphs/hills/relief.png")
        assert float(image.get_attribute("width")) > 0
        for node in (start, dest):
            _click_node(browser, node)
        browser.find_element(By.ID, "solve").click()
        WebDriverWait(browser, WAIT_SECONDS).until(
            lambda b: b.find_element(By.ID, "slope").text.startswith("max"))
        steps = browser.find_elements(By.CSS_SELECTOR, "#slopes line")
        assert len(steps) == len(expected["solution"]["path"]) - 1
        assert all(step.get_attribute("data-slope") for step in steps)
        assert "gain" in browser.find_element(By.ID, "slope").text
