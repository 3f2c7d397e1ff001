"""mrsched: human-on-the-loop, demand-aware multi-robot task scheduling."""

__version__ = "0.1.0"
