"""The user study (the paper's §III-C) as an app on the rosbridge hub: protocol, storage, analysis, bots.

Modules: ``config`` (the study's parameters), ``design`` (case orders, station permutations, reward draws,
the protocol's steps), ``questionnaires`` (NASA-TLX, trust, SUS, demographics), ``app`` (topics and services
of a session), ``storage`` (SQLite), ``server`` (a hub with the study installed), ``data`` (the database as
tables and the derived measures), ``inference`` (tests, effect sizes, power), ``figures``, ``analysis``,
``export`` (tidy CSVs + codebook) and ``bots`` (scripted participants). Heavier modules are imported on use.
"""
