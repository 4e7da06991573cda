"""Response helpers for the heavy paths: orjson for metric columns, CSV for exports."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Sequence
from typing import Any

import orjson
from fastapi import Response


class OrjsonResponse(Response):
    """JSON rendered by orjson: long float columns serialize ~10× faster than the default path."""

    media_type = "application/json"

    def render(self, content: Any) -> bytes:
        # Run ids are int keys in the store's dicts; JSON object keys must be strings.
        return orjson.dumps(content, option=orjson.OPT_NON_STR_KEYS)


def csv_response(header: Sequence[str], rows: Iterable[Sequence[Any]], filename: str) -> Response:
    """A downloadable CSV file (RFC 4180 quoting; None becomes an empty cell)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(["" if v is None else v for v in row] for row in rows)
    return Response(
        buf.getvalue(),
        media_type="text/csv; charset=utf-8",
        headers={"Content-Disposition": f'attachment; filename="{filename}"'},
    )
