"""Fixtures of the human-on-the-loop suite: a live study server or a served live run on a free port, and tool
discovery."""

from __future__ import annotations

import logging
from types import SimpleNamespace

import pytest

from mrsched.live.app import LiveRun
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.hub import Hub
from mrsched.rosbridge.server import ServerThread, create_app
from mrsched.sim import SimConfig
from mrsched.study.config import StudyConfig
from mrsched.study.server import build_study_server
from servertools import TOKEN, LogCapture, RawClient


@pytest.fixture
def live_run(tmp_path):
    """Factory: a LiveRun (operator token ``TOKEN``, saved under tmp_path/run<n>) on a served hub, stopped at
    teardown; returns (run, server thread)."""
    made = []

    def make(cfg: SimConfig, **kw):
        hub = Hub()
        kw.setdefault("run_out", tmp_path / f"run{len(made)}")
        run = LiveRun(hub, cfg, TokenGuard(TOKEN), **kw)
        srv = ServerThread(create_app(hub, on_startup=[lambda: run.install().start()]), hub).start()
        made.append((srv, run))
        return run, srv

    yield make
    for srv, run in made:
        run.stop()
        srv.stop()


@pytest.fixture
def make_server(tmp_path):
    """Factory: start a study server (pace 200 cells/s unless told) and stop it at teardown."""
    started = []

    def make(config: StudyConfig | None = None, **kw):
        db = kw.pop("db", tmp_path / f"study{len(started)}.sqlite")
        built = build_study_server(db, config or StudyConfig(pace=200.0, seed=7), TOKEN, **kw)
        thread = ServerThread(built.app, built.hub).start()
        started.append((thread, built))
        return SimpleNamespace(url=thread.url, http=thread.http_url, port=thread.port, hub=built.hub,
                               store=built.store, study=built.study, token=TOKEN, db=db, thread=thread)

    yield make
    for thread, built in started:
        thread.stop()
        built.store.close()


@pytest.fixture
def server(make_server):
    return make_server()


@pytest.fixture
def raw(server):
    clients = []

    def make():
        c = RawClient(server.url)
        clients.append(c)
        return c

    yield make
    for c in clients:
        c.close()


@pytest.fixture
def hub_log():
    """Records of the ``mrsched.rosbridge`` loggers (the server thread logs there)."""
    h = LogCapture()
    lg = logging.getLogger("mrsched")
    old = lg.level
    lg.setLevel(logging.DEBUG)
    lg.addHandler(h)
    yield h
    lg.removeHandler(h)
    lg.setLevel(old)


