"""The hub's parameter server (what rosapi's ``*_param`` services read and write), bounded in count and size."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from mrsched.rosbridge.limits import Limits
from mrsched.rosbridge.wire import ServiceError


class Params:
    """Param name -> JSON value; at most ``max_params`` of them, each at most ``max_param_bytes`` of JSON."""

    def __init__(self, limits: Limits) -> None:
        self.limits = limits
        self._values: dict[str, Any] = {}

    def __contains__(self, name: object) -> bool:
        return name in self._values

    def __getitem__(self, name: str) -> Any:
        return self._values[name]

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._values))

    def __len__(self) -> int:
        return len(self._values)

    def check_size(self, name: str, text: str) -> None:
        """Refuse (ServiceError) a value of more than ``max_param_bytes`` characters of JSON."""
        if len(text) > self.limits.max_param_bytes:
            raise ServiceError(f"param {name}: value of {len(text)} characters exceeds the "
                               f"{self.limits.max_param_bytes} limit")

    def set(self, name: str, value: Any) -> None:
        if name not in self._values and len(self._values) >= self.limits.max_params:
            raise ServiceError(f"param {name}: the server holds {len(self._values)} params, the limit")
        self._values[name] = value

    def delete(self, name: str) -> None:
        self._values.pop(name, None)
