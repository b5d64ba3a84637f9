import pytest
from pydantic import ValidationError

from gateway.auth import ApiKeyAuth, bearer_token
from gateway.openapi_aggregate import merge_openapi
from gateway.ws_proxy import sendable
from shared.settings.gateway import DEV_API_KEY, GatewaySettings


def test_api_keys_verify_in_constant_time_shape() -> None:
    auth = ApiKeyAuth(["alpha-key-123", "beta-key-4567"])
    assert auth.verify("beta-key-4567") is not None
    assert auth.verify("beta-key-4567") == auth.verify("beta-key-4567")
    assert auth.verify("alpha-key-123") != auth.verify("beta-key-4567")
    assert auth.verify("beta-key-456") is None
    assert auth.verify("") is None and auth.verify(None) is None


@pytest.mark.parametrize(
    ("header", "token"),
    [
        ("Bearer abc", "abc"),
        ("bearer  abc ", "abc"),
        ("Basic abc", None),
        ("Bearer ", None),
        (None, None),
        ("abc", None),
    ],
)
def test_bearer_parsing(header: str | None, token: str | None) -> None:
    assert bearer_token(header) == token


def test_settings_split_keys_and_refuse_dev_key_in_production(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("HRI_API_KEYS", "first-key-1, second-key-2")
    assert GatewaySettings().api_keys == ["first-key-1", "second-key-2"]
    monkeypatch.delenv("HRI_API_KEYS")
    assert GatewaySettings().accepted_keys() == [DEV_API_KEY]
    monkeypatch.setenv("HRI_ENV", "production")
    with pytest.raises(ValidationError, match="HRI_API_KEYS must be set"):
        GatewaySettings()
    monkeypatch.setenv("HRI_API_KEYS", "short")
    with pytest.raises(ValidationError, match="at least 8"):
        GatewaySettings()


def test_upstreams_default_from_registry_and_env(monkeypatch: pytest.MonkeyPatch) -> None:
    assert GatewaySettings().upstreams["llm"] == "http://127.0.0.1:8101"
    monkeypatch.setenv("HRI_LLM_URL", "http://llm:9000/")
    assert GatewaySettings().upstreams["llm"] == "http://llm:9000"


def test_close_codes_that_cannot_be_sent_are_mapped() -> None:
    assert sendable(4001) == 4001
    assert sendable(1005) == 1000
    assert sendable(1006) == 1011
    assert sendable(None) == 1000


def _doc(schema: dict[str, object]) -> dict[str, object]:
    return {
        "info": {"description": "svc"},
        "paths": {
            "/things": {
                "get": {
                    "operationId": "things-list",
                    "responses": {
                        "200": {
                            "content": {
                                "application/json": {
                                    "schema": {"$ref": "#/components/schemas/Thing"}
                                }
                            }
                        }
                    },
                }
            }
        },
        "components": {"schemas": {"Thing": schema, "Problem": {"type": "object"}}},
    }


def test_merge_prefixes_paths_and_renames_only_conflicting_schemas() -> None:
    own = {
        "paths": {"/healthz": {"get": {"operationId": "health-healthz"}}},
        "components": {"schemas": {"Problem": {"type": "object"}}},
    }
    merged = merge_openapi(
        own, {"a": _doc({"type": "string"}), "b": _doc({"type": "integer"})}, unavailable=["c"]
    )
    assert set(merged["paths"]) == {"/healthz", "/v1/a/things", "/v1/b/things"}
    schemas = merged["components"]["schemas"]
    assert schemas["Thing"] == {"type": "string"} and schemas["Thing_b"] == {"type": "integer"}
    assert "Problem_a" not in schemas  # identical definitions are shared
    b_get = merged["paths"]["/v1/b/things"]["get"]
    assert b_get["operationId"] == "b-things-list"
    assert b_get["responses"]["200"]["content"]["application/json"]["schema"]["$ref"].endswith(
        "Thing_b"
    )
    assert {"401", "429", "503", "504"} <= set(b_get["responses"])
    assert b_get["security"] == [{"bearerAuth": []}]
    assert merged["x-unavailable-services"] == ["c"]


def test_the_access_token_never_goes_upstream() -> None:
    from gateway.upstream_path import upstream_query

    scope = {"query_string": b"encoding=json&access_token=hri-dev-key&a=%20b&access%5Ftoken=x"}
    assert upstream_query(scope) == b"encoding=json&a=%20b"
    assert upstream_query({"query_string": b""}) == b""


def test_log_lines_never_hold_a_key() -> None:
    import logging

    from shared.structured_logging import JsonFormatter

    record = logging.makeLogRecord(
        {
            "name": "uvicorn.error",
            "msg": '%s - "WebSocket %s" [accepted]',
            "args": ("127.0.0.1:5", "/v1/sim/sessions/x/stream?access_token=hri-dev-key"),
            "levelno": logging.INFO,
            "levelname": "INFO",
            "headers": "Authorization: Bearer hri-dev-key",
        }
    )
    line = JsonFormatter("gateway").format(record)
    assert "hri-dev-key" not in line and "access_token=***" in line and "Bearer ***" in line
