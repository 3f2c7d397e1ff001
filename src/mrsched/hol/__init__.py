"""Human on the loop: the rosbridge v2 hub and server, the user study, its storage, analysis and bots.

Modules: ``hub`` (the in-process rosbridge core), ``server`` (starlette/uvicorn), ``rosapi``, ``auth``
(operator token), ``study`` + ``study_config`` + ``storage`` (the study app), ``analysis``, ``bots``,
``client`` (a small synchronous rosbridge client), ``assemble`` (wires it all for ``mrsched serve``).
Heavier modules (analysis, bots) are imported on use, not here.
"""

from mrsched.hol.auth import TokenGuard, new_token
from mrsched.hol.hub import CallContext, Hub, ProtocolError, ServiceError
from mrsched.hol.server import ServerThread, create_app

__all__ = ["CallContext", "Hub", "ProtocolError", "ServerThread", "ServiceError", "TokenGuard", "create_app",
           "new_token"]
