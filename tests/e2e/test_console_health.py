"""The health view in a real browser: one row for the gateway and one per dependency of its
/readyz (Redis and every service of the registry), each as ready as the API says, with
every service's requests in flight read through the key."""

from __future__ import annotations

import re

import httpx
import pytest
from playwright.sync_api import expect

from shared.registry import SERVICES
from tests.e2e.console_page import ConsolePage

pytestmark = pytest.mark.e2e


def test_every_service_has_a_row_as_ready_as_readyz(
    console: ConsolePage, api: httpx.Client
) -> None:
    readiness = api.get("/readyz").json()
    assert readiness["status"] == "ready", readiness
    console.open("health")
    console.by("health-refresh").click()
    rows = console.by("health-table").get_by_test_id("health-row")
    expect(rows).to_have_count(1 + len(readiness["checks"]))
    expect(console.by("health-updated")).to_have_attribute("data-status", "ready")
    services = [row.get_attribute("data-service") for row in rows.all()]
    assert set(services) == {"gateway", "redis", *SERVICES}
    for row in rows.all():
        expect(row).to_have_attribute("data-ready", "true")
    for name in SERVICES:
        row = console.page.locator(f'[data-testid="health-row"][data-service="{name}"]')
        # In flight: the service's own /metrics, read through the gateway with the key.
        expect(row.locator("td").nth(3)).to_have_text(re.compile(r"^\d+"))
    console.shoot("health")
    console.assert_clean()
