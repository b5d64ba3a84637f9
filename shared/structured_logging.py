"""JSON-lines logging: one object per line with the service name and the request id, so the
logs of every process under `.run/logs/` can be merged and grepped by request.

Secrets never reach a log line: an API key sent as a WebSocket's `?access_token=` (the one
way a browser can authenticate a WebSocket) appears in the request target that uvicorn
logs, so every line is redacted (`redact`) before it is written, whoever logged it."""

from __future__ import annotations

import json
import logging
import re
import sys
import time
from typing import Any

from shared.request_context import current_request_id

_STANDARD_ATTRS = set(vars(logging.makeLogRecord({}))) | {"message", "asctime", "taskName"}
# Query parameters and headers that carry credentials, in a URL or a header dump.
_SECRET = re.compile(
    r"(?i)((?:access_token|api_key|apikey|token)=)[^&\s\"']+|(bearer\s+)[A-Za-z0-9._~+/=-]+"
)


def redact(text: str) -> str:
    """`text` with every credential replaced by `***`."""
    return _SECRET.sub(lambda m: (m.group(1) or m.group(2)) + "***", text)


class JsonFormatter(logging.Formatter):
    def __init__(self, service: str) -> None:
        super().__init__()
        self.service = service

    def format(self, record: logging.LogRecord) -> str:
        entry: dict[str, Any] = {
            "ts": time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(record.created))
            + f".{int(record.msecs):03d}Z",
            "level": record.levelname.lower(),
            "service": self.service,
            "logger": record.name,
            "msg": record.getMessage(),
        }
        request_id = current_request_id()
        if request_id:
            entry["request_id"] = request_id
        for key, value in vars(record).items():
            if key not in _STANDARD_ATTRS and not key.startswith("_"):
                entry[key] = value
        if record.exc_info:
            entry["exc"] = self.formatException(record.exc_info)
        return redact(json.dumps(entry, default=str))


def configure_logging(service: str, level: str = "info") -> None:
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(JsonFormatter(service))
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(level.upper())
    for name in ("uvicorn", "uvicorn.error"):
        logging.getLogger(name).handlers[:] = []
        logging.getLogger(name).propagate = True
    # Access lines come from our own middleware, with the request id and route template.
    logging.getLogger("uvicorn.access").disabled = True
