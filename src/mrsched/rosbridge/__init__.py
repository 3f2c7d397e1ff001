"""The rosbridge v2 protocol, apart from any app: an in-process hub, rosapi, an operator token, a server, a client.

Modules: ``hub`` (topics, latching, services, bounded per-client queues), ``rosapi`` (the introspection
services), ``auth`` (the operator token), ``server`` (starlette/uvicorn: HTTP pages + the WebSocket), ``client``
(a small synchronous client). Apps (``mrsched.study``, ``mrsched.live``) register topics and services on a hub;
this package imports nothing of mrsched beyond ``mrsched.errors``.
"""

from mrsched.rosbridge.auth import TokenGuard, new_token
from mrsched.rosbridge.hub import CallContext, Hub, ProtocolError, ServiceError
from mrsched.rosbridge.server import ServerThread, create_app

__all__ = ["CallContext", "Hub", "ProtocolError", "ServerThread", "ServiceError", "TokenGuard", "create_app",
           "new_token"]
