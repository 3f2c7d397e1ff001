"""The operator token stays out of logs: the pages take it from the URL fragment (never sent to the server) and
clear it from the address bar; a ``?token=`` query is blanked in ``mrsched serve``'s access log."""

from __future__ import annotations

import logging
import subprocess
import sys
import threading
import time
import urllib.request

import pytest

from mrsched.rosbridge.auth import RedactTokenFilter, redact_token
from mrsched.rosbridge.hub import Hub
from mrsched.rosbridge.server import ServerThread, create_app
from servertools import require_tool

SECRET = "s3cret-operator-token"


def test_redact_token():
    assert redact_token(f"/supervisor.html?token={SECRET}&ws=ws://x/") == "/supervisor.html?token=***&ws=ws://x/"
    assert redact_token(f"/a?ws=1&TOKEN={SECRET}") == "/a?ws=1&TOKEN=***"
    assert redact_token("/tokens.html?x=token=1") == "/tokens.html?x=token=1"  # only a token= parameter


def test_filter_blanks_the_token_in_uvicorns_access_line():
    rec = logging.LogRecord("uvicorn.access", logging.INFO, __file__, 1, '%s - "%s %s HTTP/%s" %d',
                            ("127.0.0.1:5", "GET", f"/supervisor.html?token={SECRET}", "1.1", 200), None)
    assert RedactTokenFilter().filter(rec)
    assert SECRET not in rec.getMessage() and "token=***" in rec.getMessage()


def test_serve_access_log_has_no_token(tmp_path):
    err_path = tmp_path / "stderr.txt"
    with err_path.open("w") as err_file:
        proc = subprocess.Popen([sys.executable, "-m", "mrsched", "serve", "--port", "0", "--db",
                                 str(tmp_path / "s.sqlite"), "--token", SECRET], stdout=subprocess.PIPE,
                                stderr=err_file, text=True)
        seen: list[str] = []  # every stdout line, read by one thread until EOF (no line lost in a buffer)
        reader = threading.Thread(target=lambda: seen.extend(iter(proc.stdout.readline, "")), daemon=True)
        reader.start()
        try:
            deadline = time.monotonic() + 60
            while not any("operator token" in x for x in seen) and time.monotonic() < deadline:
                time.sleep(0.05)  # the token line is the last one printed before the server is up
            url = next((x.split("pages at ", 1)[1].strip() for x in list(seen) if "pages at " in x), None)
            assert url, f"serve did not start: {seen}"
            with urllib.request.urlopen(f"{url}supervisor.html?token={SECRET}", timeout=10) as r:
                assert r.status == 200
            while "GET /supervisor.html" not in err_path.read_text() and time.monotonic() < deadline:
                time.sleep(0.05)  # the access-log line is written after the response
        finally:
            proc.terminate()
            proc.wait(timeout=20)
            reader.join(timeout=5)
    err = err_path.read_text()
    assert "GET /supervisor.html?token=***" in err  # the access log did log the request ...
    assert SECRET not in err  # ... without the token
    assert SECRET in "".join(seen)  # the operator is told the token on stdout, as before


@pytest.mark.browser
def test_pages_take_the_token_from_the_fragment_and_clear_the_address_bar():
    chromium = "/usr/bin/chromium"
    require_tool(chromium, "Debian chromium")
    from playwright.sync_api import sync_playwright

    hub = Hub()
    srv = ServerThread(create_app(hub), hub).start()
    try:
        with sync_playwright() as pw:
            b = pw.chromium.launch(executable_path=chromium, args=["--headless", "--no-sandbox", "--disable-gpu"])
            page = b.new_page()
            requested: list[str] = []
            page.on("request", lambda r: requested.append(r.url))
            for name in ("supervisor.html", "admin.html"):
                page.goto(f"{srv.http_url}/{name}#token={SECRET}")
                page.wait_for_function(f"document.getElementById('token').value === {SECRET!r}", timeout=10_000)
                assert SECRET not in page.url, page.url
            assert requested and not any(SECRET in u for u in requested)  # the fragment never left the browser
            page.goto(f"{srv.http_url}/supervisor.html?token={SECRET}&ws=ws://127.0.0.1:1/")
            page.wait_for_function(f"document.getElementById('token').value === {SECRET!r}", timeout=10_000)
            assert SECRET not in page.url and "ws=" in page.url, page.url
            b.close()
    finally:
        srv.stop()
