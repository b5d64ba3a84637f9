"""The operator console as the gateway serves it (a real gateway process): the redirect, the
files with their media types and headers, refusals as problem+json, no key needed, nothing
in the OpenAPI document; and the page itself: every module it loads exists, and every
data-testid the end-to-end tests rely on is in its markup."""

from __future__ import annotations

import http.client
import json
import re
from collections.abc import Iterator
from html.parser import HTMLParser
from pathlib import Path

import httpx
import pytest

from gateway.console_files import CONSOLE_DIR
from tests.conftest import TEST_KEY
from tests.support.processes import start_app

pytestmark = pytest.mark.integration

# The DOM contract shared with the end-to-end tests (docs/console.md).
VIEWS = ("sim", "talk", "plan", "persona", "motion", "health")
CONTRACT_TESTIDS = {
    "key-input", "key-save", "key-status", "error-banner",
    *(f"tab-{v}" for v in VIEWS), *(f"view-{v}" for v in VIEWS),
    "sim-task", "sim-config", "sim-fps", "sim-start", "sim-reset", "sim-close", "sim-session-id",
    "sim-status", "sim-frame", "sim-instruction", "sim-scene-graph",
    "talk-robot", "talk-task", "talk-config", "talk-samples-n", "talk-command", "talk-send",
    "talk-decision", "talk-sigma", "talk-samples", "talk-question", "talk-answer",
    "talk-answer-send", "talk-dialogue", "talk-execute", "talk-interaction-status",
    "plan-task", "plan-config", "plan-variant", "plan-instruction", "plan-start", "plan-id",
    "plan-load", "plan-tree", "plan-show-rejected", "plan-replan", "plan-execute",
    "plan-status", "plan-path", "plan-node-detail",
    "persona-select", "persona-drive-sim", "persona-start", "persona-stop", "persona-status",
    "persona-stage", "persona-face", "persona-robot", "persona-people",
    "motion-model", "motion-prompt", "motion-duration", "motion-generate", "motion-progress",
    "motion-progress-text", "motion-id", "motion-load", "motion-play", "motion-pause",
    "motion-canvas", "motion-caption",
    "health-refresh", "health-updated", "health-table",
}  # fmt: skip
# Attributes the contract names on elements of the markup (the rest are made by the views).
CONTRACT_ATTRIBUTES = {
    "sim-frame": ("data-frames",),
    "sim-scene-graph": ("data-nodes",),
    "talk-decision": ("data-decision",),
    "talk-interaction-status": ("data-status",),
    "plan-tree": ("data-nodes", "data-progress"),
    "persona-stage": ("data-frames",),
    "motion-canvas": ("data-frames", "data-playing"),
}
IMPORT = re.compile(r"""^\s*(?:import|export)\b[^'"]*?\bfrom\s+["'](\.[^"']+)["']""", re.M)


class _Markup(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.elements: list[tuple[str, dict[str, str | None]]] = []
        self.inline_scripts = 0
        self._in_script = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.elements.append((tag, dict(attrs)))
        self._in_script = tag == "script"

    def handle_endtag(self, tag: str) -> None:
        self._in_script = False

    def handle_data(self, data: str) -> None:
        if self._in_script and data.strip():
            self.inline_scripts += 1


def _markup() -> _Markup:
    parser = _Markup()
    parser.feed((CONSOLE_DIR / "index.html").read_text())
    return parser


@pytest.fixture(scope="module")
def console_gateway(log_dir: Path, redis_url: str) -> Iterator[str]:
    """A gateway with no upstream reachable: the console's files need none."""
    env = {
        "REDIS_URL": redis_url,
        "HRI_API_KEYS": TEST_KEY,
        "HRI_GATEWAY_UPSTREAMS": json.dumps({"sim": "http://127.0.0.1:9"}),
    }
    process, url = start_app("gateway-console", "gateway.app:create_app", log_dir, env)
    yield url
    process.stop()


def test_console_redirects_to_its_folder(console_gateway: str) -> None:
    response = httpx.get(f"{console_gateway}/console")
    assert response.status_code == 308
    assert response.headers["location"] == "/console/"


@pytest.mark.parametrize(
    ("path", "media_type"),
    [
        ("/console/", "text/html; charset=utf-8"),
        ("/console/index.html", "text/html; charset=utf-8"),
        ("/console/console.css", "text/css; charset=utf-8"),
        ("/console/favicon.svg", "image/svg+xml"),
        ("/console/js/app.js", "text/javascript; charset=utf-8"),
        ("/console/js/api.js", "text/javascript; charset=utf-8"),
    ],
)
def test_files_are_served_with_their_type_and_the_console_headers(
    console_gateway: str, path: str, media_type: str
) -> None:
    response = httpx.get(f"{console_gateway}{path}")  # no key: the page holds no data
    assert response.status_code == 200
    assert response.headers["content-type"] == media_type
    csp = response.headers["content-security-policy"]
    assert "script-src 'self'" in csp and "style-src 'self'" in csp
    assert "unsafe-inline" not in csp and "default-src 'self'" in csp
    assert response.headers["cache-control"] == "no-cache"
    assert response.headers["x-content-type-options"] == "nosniff"
    relative = path.removeprefix("/console/") or "index.html"
    assert response.content == (CONSOLE_DIR / relative).read_bytes()


def test_head_answers_like_get(console_gateway: str) -> None:
    response = httpx.head(f"{console_gateway}/console/js/app.js")
    assert response.status_code == 200
    assert response.headers["content-type"] == "text/javascript; charset=utf-8"


def _raw_get(base: str, path: str) -> tuple[int, str, bytes]:
    """GET with the path sent exactly as written (httpx would resolve the dot segments)."""
    url = httpx.URL(base)
    connection = http.client.HTTPConnection(url.host, url.port, timeout=10)
    try:
        connection.request("GET", path)
        response = connection.getresponse()
        return response.status, response.getheader("content-type") or "", response.read()
    finally:
        connection.close()


@pytest.mark.parametrize(
    "path",
    [
        # a real file of a served suffix outside the folder, reached several ways
        "/console/../../docs/clara-eval/roc.png",
        "/console/%2e%2e/%2e%2e/docs/clara-eval/roc.png",
        "/console/js/..%2f..%2f..%2fdocs/clara-eval/roc.png",
        "/console/%2Fetc%2Fpasswd",
        "/console/..%2fconsole_files.py",
        "/console/js",
        "/console/nothing-here.js",
        "/console/index.html.bak",
        "/console/README.md",
    ],
)
def test_traversal_folders_and_unknown_files_are_404_problems(
    console_gateway: str, path: str
) -> None:
    assert (CONSOLE_DIR.parents[1] / "docs" / "clara-eval" / "roc.png").is_file()
    status, media_type, body = _raw_get(console_gateway, path)
    assert status == 404
    assert media_type == "application/problem+json"
    problem = json.loads(body)
    assert problem["status"] == 404 and problem["detail"].startswith("no console file")


def test_the_api_still_needs_a_key_beside_the_open_console(console_gateway: str) -> None:
    assert httpx.get(f"{console_gateway}/v1/sim/tasks").status_code == 401


def test_the_openapi_document_does_not_list_the_console(console_gateway: str) -> None:
    paths = httpx.get(f"{console_gateway}/openapi.json").json()["paths"]
    assert not [p for p in paths if p.startswith("/console")]
    committed = json.loads((Path(__file__).parents[2] / "openapi" / "gateway.json").read_text())
    assert not [p for p in committed["paths"] if p.startswith("/console")]


def _module_graph() -> set[Path]:
    """Every module the page loads: its module scripts, then their static imports."""
    scripts = [
        a["src"] for tag, a in _markup().elements if tag == "script" and a.get("src") is not None
    ]
    pending = [(CONSOLE_DIR / str(src)).resolve() for src in scripts]
    seen: set[Path] = set()
    while pending:
        module = pending.pop()
        if module in seen:
            continue
        assert module.is_file(), f"{module.relative_to(CONSOLE_DIR)} is imported but missing"
        seen.add(module)
        for target in IMPORT.findall(module.read_text()):
            pending.append((module.parent / target).resolve())
    return seen


def test_every_module_the_page_imports_exists_and_is_served(console_gateway: str) -> None:
    modules = _module_graph()
    views = {CONSOLE_DIR / "js" / f"{v}.js" for v in VIEWS}
    assert views <= modules, "a view module is not reached from index.html"
    for module in modules:
        relative = module.relative_to(CONSOLE_DIR.resolve()).as_posix()
        response = httpx.get(f"{console_gateway}/console/{relative}")
        assert response.status_code == 200, relative
        assert response.headers["content-type"].startswith("text/javascript")


def test_every_contract_testid_is_in_the_markup_with_its_attributes() -> None:
    elements = {a["data-testid"]: a for _, a in _markup().elements if a.get("data-testid")}
    missing = CONTRACT_TESTIDS - set(elements)
    assert not missing, f"index.html lacks {sorted(missing)}"
    for testid, attributes in CONTRACT_ATTRIBUTES.items():
        for attribute in attributes:
            assert attribute in elements[testid], f"{testid} lacks {attribute}"
    assert elements["sim-frame"]["data-frames"] == "0"
    for view in VIEWS:
        assert "hidden" in elements[f"view-{view}"], f"view-{view} is shown before it is picked"
    assert "hidden" in elements["error-banner"]


def test_the_markup_keeps_to_the_content_security_policy() -> None:
    markup = _markup()
    assert markup.inline_scripts == 0
    for tag, attributes in markup.elements:
        assert "style" not in attributes, f"<{tag}> has an inline style"
        assert not [a for a in attributes if a.startswith("on")], f"<{tag}> has an inline handler"
        for link in ("src", "href"):
            value = attributes.get(link) or ""
            assert "//" not in value, f"<{tag} {link}={value}> reaches another origin"
