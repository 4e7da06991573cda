"""The app serves every path the tracking client's HTTP sink calls (storage/protocol.py)."""

from __future__ import annotations

from typing import Any

from storage import protocol


def test_every_path_of_the_tracker_protocol_is_served(client: Any) -> None:
    # storage/protocol.py is what the HTTP sink calls: a route moved without it breaks trainers
    served = set(client.app.openapi()["paths"])
    templates = [
        v for k, v in vars(protocol).items()
        if k.isupper() and k != "API_PREFIX" and str(v).startswith("/")
    ]  # fmt: skip
    assert len(templates) >= 8
    for template in templates:
        assert protocol.API_PREFIX + template.replace(":path}", "}") in served, template
