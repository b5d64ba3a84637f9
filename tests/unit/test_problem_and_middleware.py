"""The service template's error model and middleware, on a tiny inline app."""

from fastapi import APIRouter, Query
from fastapi.testclient import TestClient
from pydantic import BaseModel, Field

from shared.domain_errors import InvalidInput, LimitReached, NotFound
from shared.problem import ProblemError
from shared.service_app import create_service_app
from shared.settings.base import ServiceSettings


class Item(BaseModel):
    name: str = Field(min_length=1)
    count: int = Field(ge=0)


router = APIRouter(tags=["items"])


@router.post("/items")
async def create(item: Item, limit: int = Query(default=1, le=5)) -> Item:
    if item.name == "forbidden":
        raise ProblemError.invalid_field("body.name", "that name is reserved")
    return item


class ShelfGone(NotFound):
    pass


@router.get("/shelves/{name}")
async def shelf(name: str) -> None:
    # An engine's refusals, raised with no HTTP in them; the app's one handler maps them.
    if name == "full":
        raise LimitReached("every shelf is taken", retry_after=2.4)
    if name == "bad":
        raise InvalidInput("no such kind of shelf", field="path.name")
    raise ShelfGone(f"no shelf {name!r}")


@router.get("/store")
async def store_down() -> None:
    import redis.exceptions

    raise redis.exceptions.ConnectionError("Error 111 connecting to 127.0.0.1:6390")


@router.delete("/items")
async def clear_items() -> None:
    return None


@router.get("/boom")
async def boom() -> None:
    raise RuntimeError("secret internals")


def _client() -> TestClient:
    app = create_service_app(
        name="t",
        title="t",
        description="t",
        settings=ServiceSettings(max_body_bytes=2048),
        routers=[router],
    )
    return TestClient(app, raise_server_exceptions=False)


def test_validation_error_names_every_field() -> None:
    response = _client().post("/items?limit=9", json={"name": "", "count": -1})
    assert response.status_code == 422
    assert response.headers["content-type"] == "application/problem+json"
    body = response.json()
    assert {e["field"] for e in body["errors"]} == {"body.name", "body.count", "query.limit"}
    assert body["status"] == 422 and body["instance"] == "/items"
    assert body["request_id"] == response.headers["x-request-id"]


def test_malformed_json_is_422_not_500() -> None:
    response = _client().post(
        "/items", content=b"{not json", headers={"content-type": "application/json"}
    )
    assert response.status_code == 422
    assert response.json()["errors"][0]["field"].startswith("body")


def test_domain_check_raises_problem_naming_field() -> None:
    response = _client().post("/items", json={"name": "forbidden", "count": 1})
    assert response.status_code == 422
    assert response.json()["errors"] == [{"field": "body.name", "message": "that name is reserved"}]


def test_unknown_route_and_method_are_problem_json() -> None:
    client = _client()
    assert client.get("/nowhere").json()["status"] == 404
    response = client.get("/items")
    assert response.status_code == 405
    assert response.headers["content-type"] == "application/problem+json"


def test_unexpected_error_hides_internals() -> None:
    response = _client().get("/boom")
    assert response.status_code == 500
    assert "secret" not in response.text
    assert response.json()["request_id"]


def test_body_limit_by_declared_length_and_by_stream() -> None:
    client = _client()
    assert client.post("/items", content=b"x" * 4096).status_code == 413

    def chunks():  # no Content-Length: the limit must hold while streaming
        for _ in range(10):
            yield b"x" * 512

    response = client.post("/items", content=chunks())
    assert response.status_code == 413
    assert response.json()["detail"].startswith("request body exceeds")


def test_request_id_is_kept_when_safe_and_replaced_when_not() -> None:
    client = _client()
    assert (
        client.get("/healthz", headers={"x-request-id": "abc-123"}).headers["x-request-id"]
        == "abc-123"
    )
    hostile = client.get("/healthz", headers={"x-request-id": "a b\x7f" + "z" * 300})
    assert hostile.headers["x-request-id"] != "a b"
    assert len(hostile.headers["x-request-id"]) == 32


def test_health_readiness_and_metrics() -> None:
    client = _client()
    assert client.get("/healthz").json()["status"] == "ok"
    assert client.get("/readyz").json() == {"status": "ready", "service": "t", "checks": []}
    client.post("/items", json={"name": "a", "count": 1})
    metrics = client.get("/metrics").text
    assert 'http_requests_total{method="POST",route="/items",service="t",status="200"}' in metrics


def test_union_members_are_not_part_of_the_field_path() -> None:
    from shared.problem import field_path

    assert field_path(("body", "prompt", "list[constrained-str]", 3)) == "body.prompt.3"
    assert field_path(("body", "stop", "str")) == "body.stop"


def test_domain_errors_become_problems_at_the_edge() -> None:
    client = _client()
    gone = client.get("/shelves/attic")
    assert gone.status_code == 404 and gone.json()["detail"] == "no shelf 'attic'"
    assert gone.headers["content-type"] == "application/problem+json"
    full = client.get("/shelves/full")
    assert full.status_code == 429 and full.headers["retry-after"] == "2"
    bad = client.get("/shelves/bad")
    assert bad.status_code == 422
    assert bad.json()["errors"] == [{"field": "path.name", "message": "no such kind of shelf"}]


def test_a_store_outage_is_a_503_with_retry_after() -> None:
    response = _client().get("/store")
    assert response.status_code == 503 and response.headers["retry-after"] == "5"
    assert "Redis" in response.json()["detail"]


def test_a_405_allows_every_method_of_the_path() -> None:
    # /items has a POST route and a DELETE route: Starlette alone would name only one.
    response = _client().put("/items")
    assert response.status_code == 405
    assert response.headers["allow"] == "DELETE, POST"
