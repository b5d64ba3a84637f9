"""docker-compose.yml must agree with the launcher's registry: same services, commands,
ports and connection settings, with healthchecks gating start order."""

from pathlib import Path

import pytest
import yaml

from shared.registry import GATEWAY, SERVICES

COMPOSE = yaml.safe_load((Path(__file__).resolve().parents[2] / "docker-compose.yml").read_text())
PROCESSES = {**SERVICES, GATEWAY.name: GATEWAY}


def test_every_registered_process_is_a_compose_service_and_nothing_else() -> None:
    assert set(COMPOSE["services"]) == set(PROCESSES) | {"redis"}


@pytest.mark.parametrize("name", sorted(PROCESSES))
def test_command_port_and_health_match_the_registry(name: str) -> None:
    spec = PROCESSES[name]
    service = COMPOSE["services"][name]
    assert service["command"] == spec.command("0.0.0.0")
    assert str(spec.port) in " ".join(service["healthcheck"]["test"])
    env = service["environment"]
    assert env["REDIS_URL"] == "redis://redis:6379/0"
    for other in SERVICES.values():
        assert env[other.url_env] == f"http://{other.name}:{other.port}"
    for dependency, condition in service["depends_on"].items():
        assert condition == {"condition": "service_healthy"}
        assert "healthcheck" in COMPOSE["services"][dependency]


def test_gateway_depends_on_every_service_and_publishes_its_port() -> None:
    gateway = COMPOSE["services"]["gateway"]
    assert set(gateway["depends_on"]) == set(SERVICES) | {"redis"}
    assert gateway["ports"] == [f"{GATEWAY.port}:{GATEWAY.port}"]


def test_redis_is_7_with_append_only_file() -> None:
    redis = COMPOSE["services"]["redis"]
    assert redis["image"] == "redis:7"
    assert "--appendonly" in redis["command"] and "yes" in redis["command"]
