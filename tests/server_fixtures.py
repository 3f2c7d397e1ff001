"""Fixtures of the human-on-the-loop suite: a live study server on a free port, and tool discovery."""

from __future__ import annotations

import logging
from types import SimpleNamespace

import pytest

from mrsched.rosbridge.server import ServerThread
from mrsched.study.config import StudyConfig
from mrsched.study.server import build_study_server
from servertools import TOKEN, LogCapture, RawClient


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


