"""Assemble the study server: hub + rosapi + operator token + study app + starlette app, in one call."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from starlette.applications import Starlette

from mrsched.rosbridge.auth import TokenGuard, new_token
from mrsched.rosbridge.hub import Hub
from mrsched.rosbridge.rosapi import install_rosapi
from mrsched.rosbridge.server import create_app
from mrsched.study.app import StudyApp
from mrsched.study.config import StudyConfig
from mrsched.study.storage import StudyStore


@dataclass
class StudyServer:
    app: Starlette
    hub: Hub
    store: StudyStore
    study: StudyApp
    guard: TokenGuard

    @property
    def token(self) -> str:
        return self.guard.token


def build_study_server(
    db: str | Path, config: StudyConfig | None = None, token: str | None = None, *,
    max_queue: int = 256, max_message_bytes: int = 4 * 1024 * 1024,
) -> StudyServer:
    """Everything ``mrsched serve`` runs for the study; ``cli/serve.py`` plugs the live supervisor into ``hub``."""
    hub = Hub(max_queue=max_queue, max_message_bytes=max_message_bytes)
    guard = TokenGuard(token or new_token())
    install_rosapi(hub, guard)  # params writes need the operator token
    store = StudyStore(db)
    study = StudyApp(hub, store, config or StudyConfig(), guard).install()
    return StudyServer(create_app(hub), hub, store, study, guard)
