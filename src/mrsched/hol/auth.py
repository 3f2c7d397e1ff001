"""The operator token: writes (study admin, later supervisor overrides) need it; any service can require it."""

from __future__ import annotations

import functools
import inspect
import secrets
from typing import Any

from mrsched.hol.hub import CallContext, JsonDict, ServiceError, ServiceHandler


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
        if inspect.iscoroutinefunction(handler):

            @functools.wraps(handler)
            async def guarded_async(args: JsonDict, ctx: CallContext) -> Any:
                self.check(args)
                return await handler(args, ctx)

            return guarded_async

        @functools.wraps(handler)
        def guarded(args: JsonDict, ctx: CallContext) -> Any:
            self.check(args)
            return handler(args, ctx)

        return guarded
