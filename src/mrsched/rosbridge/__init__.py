"""The rosbridge v2 protocol, apart from any app: an in-process hub, rosapi, an operator token, a server, a client.

Modules: ``hub`` (composes the handlers, reads frames, the server-side API), ``clients`` (connections, admission,
status messages), ``topics``, ``services``, ``actions`` and ``params`` (the handlers, each with its own state),
``fragments`` (a client's incoming fragments), ``connection`` (a client's bounded queue and throttling),
``limits`` (what one client may cost, the ``Origin`` rule), ``ops`` (fields every op reads), ``wire`` (names,
JSON/CBOR, outgoing fragments), ``rosapi``
(the introspection services), ``msgdefs`` (message definitions for rosapi), ``auth`` (the operator token),
``server`` (starlette/uvicorn: HTTP pages + the WebSocket), ``client`` (a small synchronous client). Apps
(``mrsched.study``, ``mrsched.live``) register topics, services and actions on a hub; this package imports
nothing of mrsched beyond ``mrsched.errors`` and ``mrsched.types``.
"""

from mrsched.rosbridge.actions import GoalHandle
from mrsched.rosbridge.auth import TokenGuard, new_token
from mrsched.rosbridge.hub import CallContext, Hub, Limits, ProtocolError, Refused, ServiceError
from mrsched.rosbridge.server import ServerThread, create_app

__all__ = ["CallContext", "GoalHandle", "Hub", "Limits", "ProtocolError", "Refused", "ServerThread",
           "ServiceError", "TokenGuard", "create_app", "new_token"]
