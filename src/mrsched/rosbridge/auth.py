"""The operator token: writes (study admin, supervisor overrides) need it; any service or action can require it."""

from __future__ import annotations

import functools
import inspect
import logging
import re
import secrets
from typing import Any

from mrsched.rosbridge.hub import CallContext, JsonDict, ServiceError, ServiceHandler

log = logging.getLogger(__name__)


def new_token() -> str:
    """A fresh random operator token (URL-safe, 128 bits)."""
    return secrets.token_urlsafe(16)


class TokenGuard:
    """Checks the ``token`` field of a service call against the operator token (constant-time)."""

    def __init__(self, token: str) -> None:
        if not token:
            raise ValueError("the operator token must be non-empty")
        self.token = token

    def ok(self, candidate: Any) -> bool:
        return isinstance(candidate, str) and secrets.compare_digest(candidate.encode(), self.token.encode())

    def check(self, args: JsonDict) -> None:
        """Raise :class:`ServiceError` unless ``args["token"]`` is the operator token."""
        if "token" not in args:
            raise ServiceError("operator token required (field 'token')")
        if not self.ok(args["token"]):
            raise ServiceError("invalid operator token")

    def require(self, handler: ServiceHandler) -> ServiceHandler:
        """Wrap a (sync or async) service handler so it runs only for calls carrying the token."""
        def checked(args: JsonDict, ctx: CallContext) -> None:
            try:
                self.check(args)
            except ServiceError as e:
                log.warning("refused %s from client %s: %s", ctx.service, ctx.client, e)
                raise

        if inspect.iscoroutinefunction(handler):

            @functools.wraps(handler)
            async def guarded_async(args: JsonDict, ctx: CallContext) -> Any:
                checked(args, ctx)
                return await handler(args, ctx)

            return guarded_async

        @functools.wraps(handler)
        def guarded(args: JsonDict, ctx: CallContext) -> Any:
            checked(args, ctx)
            return handler(args, ctx)

        return guarded


_TOKEN_IN_URL = re.compile(r"(?i)([?&#;]token=)[^&#\s\"']*")
#: Loggers that print request URLs: uvicorn's access log (path with query) and its WebSocket lines.
URL_LOGGERS = ("uvicorn.access", "uvicorn.error")


def redact_token(text: str) -> str:
    """``/supervisor.html?token=abc&ws=…`` → ``/supervisor.html?token=***&ws=…``."""
    return _TOKEN_IN_URL.sub(r"\1***", text)


class RedactTokenFilter(logging.Filter):
    """Blanks a ``token=`` in every logged URL, so an operator token put in a page's query never reaches a log.

    The pages take the token from the URL fragment (``#token=``), which browsers never send; this covers a
    ``?token=`` typed by hand or kept in an old bookmark.
    """

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.args, tuple) and record.args:
            record.args = tuple(redact_token(a) if isinstance(a, str) else a for a in record.args)
        if isinstance(record.msg, str):
            record.msg = redact_token(record.msg)
        return True


def redact_tokens_in_logs() -> None:
    """Install :class:`RedactTokenFilter` on the loggers that print request URLs (idempotent)."""
    for name in URL_LOGGERS:
        logger = logging.getLogger(name)
        if not any(isinstance(f, RedactTokenFilter) for f in logger.filters):
            logger.addFilter(RedactTokenFilter())
