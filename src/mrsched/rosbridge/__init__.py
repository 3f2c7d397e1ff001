"""The rosbridge v2 protocol, apart from any app: an in-process hub, rosapi, an operator token, a server, a client.

Modules: ``hub`` (the shared state and the server-side API), ``wire`` (names, JSON/CBOR, fragments),
``connection`` (a client's bounded queue and throttling), ``ops`` and ``actions`` (the client ops), ``rosapi``
(the introspection services), ``msgdefs`` (message definitions for rosapi), ``auth`` (the operator token),
``server`` (starlette/uvicorn: HTTP pages + the WebSocket), ``client`` (a small synchronous client). Apps
(``mrsched.study``, ``mrsched.live``) register topics, services and actions on a hub; this package imports
nothing of mrsched beyond ``mrsched.errors`` and ``mrsched.types``.
"""

from mrsched.rosbridge.actions import GoalHandle
from mrsched.rosbridge.auth import TokenGuard, new_token
from mrsched.rosbridge.hub import CallContext, Hub, ProtocolError, ServiceError
from mrsched.rosbridge.server import ServerThread, create_app

__all__ = ["CallContext", "GoalHandle", "Hub", "ProtocolError", "ServerThread", "ServiceError", "TokenGuard",
           "create_app", "new_token"]
