"""The user study (the paper's §III-C) as an app on the rosbridge hub: cases, storage, analysis, scripted participants.

Modules: ``config`` (the study's parameters), ``app`` (topics and services of a session), ``storage`` (SQLite),
``server`` (a hub with the study installed, for ``mrsched serve`` and the scripted participants), ``analysis``
and ``bots``. Heavier modules (analysis, bots) are imported on use, not here.
"""
