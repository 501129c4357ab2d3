"""A machine without network for a test: every socket connection is recorded and refused.

``no_network(monkeypatch, refuse=SocketOpened)`` replaces ``socket.create_connection``
and ``socket.socket.connect`` (and ``connect_ex``); a test that must open no socket at all
checks that the returned list stays empty (and :class:`SocketOpened` is not an OSError, so
code that treats a failed connection as "offline" cannot swallow it).
"""

from __future__ import annotations

import socket
from typing import Any

import pytest


class SocketOpened(AssertionError):
    """A connection was attempted where none may be."""


def no_network(
    monkeypatch: pytest.MonkeyPatch, refuse: type[BaseException] = SocketOpened
) -> list[Any]:
    """Refuse every connection with ``refuse`` (e.g. OSError for "network unreachable");
    returns the list of addresses that were tried."""
    tried: list[Any] = []

    def create_connection(address: Any, *args: Any, **kwargs: Any) -> socket.socket:
        tried.append(address)
        raise refuse(f"no network in this test: connection to {address}")

    def connect(self: socket.socket, address: Any) -> None:
        tried.append(address)
        raise refuse(f"no network in this test: connection to {address}")

    monkeypatch.setattr(socket, "create_connection", create_connection)
    monkeypatch.setattr(socket.socket, "connect", connect)
    monkeypatch.setattr(socket.socket, "connect_ex", connect)
    return tried
