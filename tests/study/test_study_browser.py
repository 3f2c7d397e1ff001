"""The participant page in Debian chromium (Playwright): a case-3 session of 15 clicks, then case 1."""

from __future__ import annotations

import pytest

from mrsched.rosbridge.client import RosbridgeClient
from servertools import ARTIFACTS, require_tool

pytestmark = pytest.mark.browser

CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def play_session(page, n: int, stations: list[int]) -> None:
    page.click("#start")
    page.wait_for_selector("#station-0")
    for i in range(n):
        btn = f"#station-{stations[i % len(stations)]}"
        page.wait_for_selector(f"{btn}:not([disabled])", timeout=10_000)
        page.click(btn)
        page.wait_for_function(f"document.getElementById('status').dataset.trialsDone === '{i + 1}'",
                               timeout=10_000)


def test_participant_page_case3_then_case1(server):
    exe = require_tool("/usr/bin/chromium", "Debian chromium (/usr/bin/chromium)")
    from playwright import sync_api
    with RosbridgeClient(server.url) as c:
        p = c.call("/study/admin/create_participant", {"token": server.token, "label": "web", "order": [3, 1, 2]})
    ARTIFACTS.mkdir(exist_ok=True)
    console_errors: list[str] = []
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS, headless=True, timeout=30_000)
        try:
            page = browser.new_page(viewport={"width": 900, "height": 800})
            page.on("console", lambda m: console_errors.append(m.text) if m.type == "error" else None)
            requests: list[tuple[str, str]] = []
            sockets: list[str] = []
            page.on("request", lambda r: requests.append((r.method, r.url)))
            page.on("websocket", lambda ws: sockets.append(ws.url))
            page.set_default_timeout(15_000)
            page.goto(f"{server.http}/study.html?key={p['key']}")
            page.wait_for_selector("#start")
            assert "case 3" in page.inner_text("#sessions")
            play_session(page, 15, [0, 1, 2, 3, 4, 2])
            assert "session complete" in page.inner_text("#status")
            page.screenshot(path=str(ARTIFACTS / "study-case3.png"))
            page.click("#next")
            page.wait_for_selector("#start")
            assert "case 1" in page.inner_text("#sessions")
            play_session(page, 15, [0, 4, 4, 2])
            assert "session complete" in page.inner_text("#status")
            page.screenshot(path=str(ARTIFACTS / "study-case1.png"))
            # the agent's legend shows only in case 2; a few case-2 trials show both robots' rewards
            assert not page.is_visible("#agent-legend")
            page.click("#next")
            page.wait_for_selector("#start")
            assert "case 2" in page.inner_text("#sessions")
            play_session(page, 3, [2])
            assert page.is_visible("#agent-legend")
            page.screenshot(path=str(ARTIFACTS / "study-case2.png"))
        finally:
            browser.close()
    # the page talks to the server only through rosbridge: static GETs, then one WebSocket
    assert sockets == [server.url]
    assert all(m == "GET" and u.split("?")[0].endswith((".html", ".js", ".css")) for m, u in requests), requests
    s3, s1 = p["sessions"][0]["session"], p["sessions"][1]["session"]
    t3, t1 = server.store.session_trials(s3), server.store.session_trials(s1)
    assert len(t3) == 15 and len(t1) == 15
    assert [t.station for t in t3] == [[0, 1, 2, 3, 4, 2][i % 6] for i in range(15)]
    assert [t.station for t in t1] == [[0, 4, 4, 2][i % 4] for i in range(15)]
    assert all(t.distance == 0 for t in t3) and all(t.distance > 0 for t in t1)
    assert server.store.session(s1)["status"] == "complete"
    t2 = server.store.session_trials(p["sessions"][2]["session"])
    assert len(t2) == 3 and all(t.agent_station is not None for t in t2)
    assert (ARTIFACTS / "study-case1.png").stat().st_size > 10_000
    assert not console_errors, console_errors


def test_admin_page_needs_the_token_creates_and_exports(server):
    exe = require_tool("/usr/bin/chromium", "Debian chromium (/usr/bin/chromium)")
    from playwright import sync_api
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS, headless=True, timeout=30_000)
        try:
            page = browser.new_page(accept_downloads=True)
            page.set_default_timeout(15_000)
            page.goto(f"{server.http}/admin.html")
            page.fill("#label", "nope")
            page.click("#create")
            page.wait_for_function("document.getElementById('msg').textContent.includes('token')")
            assert "error" in page.get_attribute("#msg", "class")
            assert server.store.participants() == []
            page.fill("#token", server.token)
            page.fill("#label", "zed")
            page.select_option("#order", "latin")
            page.click("#create")
            page.wait_for_selector("#list tbody tr")
            assert "created zed" in page.inner_text("#msg")
            row = page.inner_text("#list tbody tr")
            assert "zed" in row and "1, 2, 3" in row and "study.html?key=" in row
            with page.expect_download() as dl:
                page.click("#export")
            text = open(dl.value.path()).read()
            assert text.startswith("participant_id,participant,case_no,trial")
            page.screenshot(path=str(ARTIFACTS / "study-admin.png"))
        finally:
            browser.close()
    (p,) = server.store.participants()
    assert p["label"] == "zed" and p["case_order"] == [1, 2, 3]
